// Experiment page: the paper's figures for one sweep (mean and a chosen spread per algorithm over
// its finished runs), the running runs' curves as they grow (dashed), histograms, final errors.
// An experiment with a grid draws the same figures per (algorithm, cell), for the cells ticked in
// the table By cell (experiment-cells.js), never pooling different settings under one curve.
// Refreshes while runs are still queued or running.

import { CELLS_SHOWN, cellsShown } from "./cell-selection.js";
import { barChart, empty, lineChart } from "./charts.js";
import { colour as algorithmColour } from "./colours.js";
import { api, cellText, context, el, fillSettings, plural, poll, valueText } from "./common.js";
import { hook } from "./hooks.js";
import { count, fmt } from "./numbers.js";

const root = document.getElementById("experiment");
const id = Number(root.dataset.experimentId);
const spaceLabel = Object.fromEntries(context.spaces.map((s) => [s.name, s.label]));

// Values of `its` mapped onto the sorted union `x` (null where a series has no point).
function onto(x, its, values) {
  const at = new Map(its.map((it, i) => [it, values[i]]));
  return x.map((v) => (at.has(v) ? at.get(v) : null));
}

function drawCurves(curves, live, cap) {
  const algos = Object.keys(curves.algorithms);
  const xs = new Set(curves.iterations);
  for (const r of live) for (const it of r.curves.iterations) xs.add(it);
  const x = [...xs].sort((a, b) => a - b);
  const targets = [["global", null], ...context.spaces.map((s) => [s.name, s.name])];
  for (const [key, space] of targets) {
    const node = document.getElementById(`chart-${key}`);
    if (!x.length || (!algos.length && !live.length)) {
      empty(
        `curve-${key}`,
        node,
        curves.emptyText ||
          "No curve yet: the lines appear as the runs evaluate (the first at iteration 0).",
      );
      continue;
    }
    const lines = algos.map((a) => {
      const ms = space ? curves.algorithms[a].spaces[space] : curves.algorithms[a].global;
      const colour = curves.algorithms[a].colour || algorithmColour(a, algos.indexOf(a));
      const label = `${a} (${curves.algorithms[a].runs})`;
      if (!ms) return { label, colour, values: x.map(() => null) };
      const m = (v) => onto(x, curves.iterations, v);
      return {
        label,
        colour,
        values: m(ms.mean),
        stats: {
          std: m(ms.std),
          count: ms.count ? m(ms.count) : null,
          min: ms.min ? m(ms.min) : null,
          max: ms.max ? m(ms.max) : null,
        },
      };
    });
    for (const r of live) {
      const values = space ? r.curves.spaces[space] : r.curves.global;
      if (!values) continue;
      const cell = Object.keys(r.cell || {}).length ? ` · ${cellText(r.cell)}` : "";
      lines.push({
        label: `${r.algorithm}${cell} seed ${r.seed} #${r.id}`,
        colour: algorithmColour(r.algorithm, 0),
        values: onto(x, r.curves.iterations, values),
        running: true,
      });
    }
    lineChart(`curve-${key}`, node, {
      x,
      lines,
      xLabel: "iteration (episodes)",
      group: "curves",
      logX: true,
      clip: cap !== undefined ? [0, cap] : undefined,
      yLabel: space ? "error (raw units)" : "mean error over spaces (raw units)",
      height: key === "global" ? 320 : 240,
      compact: key !== "global",
    });
  }
}

// The spaces the policy-size analysis read (the world's analysis_spaces), in the world's order;
// before any run is analysed, the world's first three.
function histSpaces(hists) {
  const algos = Object.values(hists.algorithms);
  const names = context.spaces.map((s) => s.name);
  const analysed = names.filter((n) => algos.some((a) => a.spaces[n]));
  return analysed.length ? analysed : names.slice(0, 3);
}

function drawHistograms(hists) {
  const grid = document.getElementById("hist-grid");
  const spaces = histSpaces(hists);
  if (grid.dataset.spaces !== spaces.join("\n")) {
    grid.replaceChildren();
    grid.dataset.spaces = spaces.join("\n");
    for (const s of spaces) {
      grid.append(
        el(
          "figure",
          {},
          el("figcaption", {}, `${s}: ${spaceLabel[s] || ""}`),
          el("div", {
            class: "chart",
            id: `hist-${s}`,
            role: "img",
            "aria-label": `policy sizes for ${s}`,
          }),
        ),
      );
    }
  }
  const algos = Object.keys(hists.algorithms);
  for (const s of spaces) {
    const node = document.getElementById(`hist-${s}`);
    const withData = algos.filter((a) => hists.algorithms[a].spaces[s]);
    if (!withData.length) {
      empty(
        `hist-${s}`,
        node,
        hists.emptyText || "No analysis yet: it is made at the end of each run.",
      );
      continue;
    }
    const maxSize = Math.max(
      ...withData.map((a) => Math.max(0, ...hists.algorithms[a].spaces[s].sizes)),
    );
    const cats = Array.from({ length: maxSize }, (_, i) => i + 1);
    const groups = withData.map((a) => {
      const h = hists.algorithms[a].spaces[s];
      const bySize = Object.fromEntries(h.sizes.map((k, i) => [k, h.fraction[i]]));
      return {
        label: a,
        colour: hists.algorithms[a].colour || algorithmColour(a, algos.indexOf(a)),
        values: cats.map((k) => bySize[k] || 0),
      };
    });
    barChart(`hist-${s}`, node, {
      cats,
      groups,
      xLabel: "policy size (primitives)",
      yLabel: "fraction of goals",
    });
  }
}

// One number format for the whole table (3 decimals, raw units), the lowest mean of each
// column marked as the best.
function drawFinal(curves) {
  const table = document.getElementById("final-table");
  const algos = Object.keys(curves.algorithms);
  const names = context.spaces.map((s) => s.name);
  table.tHead.replaceChildren(
    el(
      "tr",
      {},
      el("th", { scope: "col" }, "Algorithm"),
      el("th", { scope: "col", class: "num" }, "runs"),
      ...names.map((n) => el("th", { scope: "col", class: "num", title: n }, spaceLabel[n] || n)),
      el("th", { scope: "col", class: "num" }, "global"),
    ),
  );
  const last = curves.iterations.length - 1;
  const pick = (a, n) =>
    n === "global" ? curves.algorithms[a].global : curves.algorithms[a].spaces[n];
  const best = {};
  for (const n of [...names, "global"]) {
    const means = algos.map((a) => {
      const ms = pick(a, n);
      return ms && last >= 0 ? ms.mean[last] : null;
    });
    const ok = means.filter((v) => v !== null && v !== undefined);
    best[n] = algos.length > 1 && ok.length ? Math.min(...ok) : null;
  }
  const cell = (a, n) => {
    const ms = pick(a, n);
    if (!ms || last < 0 || ms.mean[last] === null) return el("td", { class: "num" }, "–");
    const text = `${fmt(ms.mean[last])} ± ${fmt(ms.std[last])}`;
    const isBest = best[n] !== null && ms.mean[last] === best[n];
    return el(
      "td",
      { class: isBest ? "num best" : "num", title: isBest ? "lowest final error" : null },
      isBest ? el("strong", {}, text) : text,
      isBest ? el("span", { class: "sr-only" }, " (best)") : null,
    );
  };
  table.tBodies[0].replaceChildren(
    ...algos.map((a) => {
      const c = curves.algorithms[a];
      return el(
        "tr",
        { dataset: { algorithm: a } },
        el("th", { scope: "row" }, a),
        el("td", { class: "num" }, c.runs),
        ...names.map((n) => cell(a, n)),
        cell(a, "global"),
      );
    }),
  );
  if (!algos.length)
    table.tBodies[0].replaceChildren(
      el(
        "tr",
        {},
        el(
          "td",
          { colspan: names.length + 3 },
          "No finished run yet: the table fills in as runs finish.",
        ),
      ),
    );
  table.caption?.remove();
  if (last >= 0)
    table.prepend(
      el(
        "caption",
        { class: "muted" },
        `at iteration ${count(curves.iterations[last])}; ` +
          "mean ± std over seeds (raw units); bold: the lowest",
      ),
    );
}

async function liveRuns() {
  const page = await api(`/api/runs?experiment_id=${id}&status=running&limit=100`);
  const out = await Promise.all(
    page.items.map(async (r) => {
      try {
        return { ...r, curves: await api(`/api/runs/${r.id}/curves`) };
      } catch (e) {
        if (e.status === 404) return null;
        throw e;
      }
    }),
  );
  return out.filter(Boolean);
}

// The cells ticked in the table By cell, shaped as /curves' algorithms: one entry per
// (algorithm, cell), labelled with its settings and coloured as in the cells' chart.
const NO_CELL =
  "No cell chosen: tick rows of the table By cell above (one line per algorithm and cell).";
function shownCurves() {
  const sel = cellsShown();
  if (!sel) return { iterations: [], algorithms: {}, emptyText: "Loading the cells…" };
  const groups = sel.curves.groups;
  const keys = sel.keys.filter((k) => groups[k]);
  const x = [...new Set(keys.flatMap((k) => groups[k].iterations))].sort((a, b) => a - b);
  const algorithms = {};
  for (const k of keys) {
    const g = groups[k];
    const m = (v) => (v ? onto(x, g.iterations, v) : null);
    const ms = (st) =>
      st && {
        mean: m(st.mean),
        std: m(st.std),
        count: m(st.count),
        min: m(st.min),
        max: m(st.max),
      };
    const row = sel.rows.find((r) => r.key === k);
    algorithms[sel.label(row)] = {
      runs: g.runs,
      colour: sel.colourOf(k),
      global: ms(g.global),
      spaces: Object.fromEntries(Object.entries(g.spaces).map(([n, st]) => [n, ms(st)])),
    };
  }
  return {
    iterations: x,
    algorithms,
    emptyText: sel.keys.length ? "No finished run in the cells chosen yet." : NO_CELL,
  };
}

function shownHistograms(cellHists) {
  const sel = cellsShown();
  const algorithms = {};
  for (const k of sel ? sel.keys : []) {
    const g = cellHists.groups[k];
    const row = sel.rows.find((r) => r.key === k);
    if (g && row)
      algorithms[sel.label(row)] = { runs: g.runs, spaces: g.spaces, colour: sel.colourOf(k) };
  }
  return { algorithms, emptyText: sel && !sel.keys.length ? NO_CELL : undefined };
}

// Which cells a grid's design has, in words (docs/grids.md).
const DESIGNS = {
  grid: "every combination of the values",
  "one-at-a-time": "one at a time from the first values",
};

// Algorithms, seeds, iterations, the grid's design and every setting it varies, with its values.
function drawKeySettings(exp) {
  const fact = (k, v) => el("div", { dataset: { path: k } }, el("dt", {}, k), el("dd", {}, v));
  const grid = exp.grid || {};
  const its = grid.iterations
    ? grid.iterations.map(count).join(", ")
    : count(exp.settings?.iterations);
  const worldName = exp.settings?.world_name || "arm";
  const world = (context.worlds || []).find((w) => w.name === worldName);
  document.getElementById("exp-key-settings").replaceChildren(
    fact("algorithms", exp.algorithms.join(", ")),
    fact("world", world ? `${world.label} (${worldName})` : worldName),
    fact(
      "seeds",
      exp.seeds.length > 6
        ? `${exp.seeds.length} (${exp.seeds[0]}…${exp.seeds[exp.seeds.length - 1]})`
        : exp.seeds.join(", "),
    ),
    fact("iterations", its),
    ...(Object.keys(grid).length ? [fact("design", DESIGNS[exp.design] || exp.design)] : []),
    ...Object.entries(grid)
      .filter(([k]) => k !== "iterations")
      .map(([k, values]) => fact(k, values.map(valueText).join(" | "))),
  );
}

// A grid's experiment: each figure's explanation for figures by (algorithm, cell) replaces the
// one for figures by algorithm (both in the template), and the table By cell replaces the
// final-error table.
function labelForGrid() {
  for (const p of root.querySelectorAll("p[data-figures]")) {
    const byCell = p.dataset.figures === "by-cell";
    p.hidden = !byCell;
    if (byCell) p.closest("section").dataset.byCell = "true";
  }
  document.getElementById("final-table").hidden = true;
  document.getElementById("final-note").hidden = false;
}

let shownDone = -1;
let shownLive = "";
let data = null;
let gridded = false;
let lastLive = [];
let lastCap;
let shownState = {}; // what the page drew last (the test hook's experiment)
function drawShown() {
  if (!gridded || !data) return;
  const curves = shownCurves();
  drawCurves(curves, lastLive, lastCap);
  if (data.cellHists) drawHistograms(shownHistograms(data.cellHists));
  shownState = { ...shownState, curves, byCell: true };
  hook.experiment = shownState;
}
// Drawn in the next task, so the chart by cell and its table paint before these seven charts.
let pending = null;
document.addEventListener(CELLS_SHOWN, () => {
  if (pending === null)
    pending = setTimeout(() => {
      pending = null;
      drawShown();
    }, 0);
});

async function refresh() {
  const exp = await api(`/api/experiments/${id}`);
  document.getElementById("exp-name").textContent = exp.name;
  document.title = `${exp.name} · impb-lab`;
  document.getElementById("exp-description").textContent = exp.description;
  const c = exp.status_counts || {};
  const total = Object.values(c).reduce((a, b) => a + b, 0);
  const done = c.succeeded || 0;
  document.getElementById("exp-status").textContent =
    `${exp.algorithms.join(", ")} × ${plural(exp.seeds.length, "seed")}: ` +
    `${done} of ${total} runs finished` +
    ["running", "queued", "failed", "cancelled"]
      .filter((s) => c[s])
      .map((s) => `, ${c[s]} ${s}`)
      .join("");
  fillSettings(document.querySelector("#settings-table tbody"), exp.settings);
  drawKeySettings(exp);
  if (!gridded && Object.keys(exp.grid || {}).length) {
    gridded = true;
    labelForGrid();
  }
  const live = c.running ? await liveRuns() : [];
  const liveKey = live.map((r) => `${r.id}:${r.curves.iterations.length}`).join(",");
  const cap = exp.settings?.evaluation?.unreached_error ?? context.unreached_error;
  lastLive = live;
  lastCap = cap;
  if (done !== shownDone) {
    if (gridded) {
      data = { cellHists: await api(`/api/experiments/${id}/cell-histograms`) };
    } else {
      const [curves, hists] = await Promise.all([
        api(`/api/experiments/${id}/curves`),
        api(`/api/experiments/${id}/histograms`),
      ]);
      data = { curves, hists };
      drawHistograms(hists);
      drawFinal(curves);
    }
    shownDone = done;
    shownLive = null;
  }
  if (liveKey !== shownLive) {
    if (gridded) drawShown();
    else drawCurves(data.curves, live, cap);
    shownLive = liveKey;
  }
  if (!gridded) shownState = { curves: data.curves, hists: data.hists, experiment: exp, live };
  else
    shownState = { ...shownState, cellHists: data.cellHists, experiment: exp, live, byCell: true };
  hook.experiment = shownState;
  root.dataset.loaded = "true";
  root.dataset.live = String(live.length);
  return Boolean(c.queued || c.running);
}

// Polling stops once no run is queued or running; runs added from the page (extend) or
// re-queued start it again.
let poller = poll(refresh, 3000);
document.addEventListener("impb:experiment-changed", () => {
  poller.stop();
  poller = poll(refresh, 3000);
});
