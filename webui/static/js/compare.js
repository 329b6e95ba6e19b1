// Comparison: runs, experiments and their grid cells side by side. One line per run and per
// (experiment, algorithm, cell), never pooling a grid's cells; a chart per space and global, all
// at once; the table of final errors with each line's difference from a reference line and
// Welch's p; the settings side by side with the differing ones highlighted. The address
// (/compare?runs=3,8&experiments=1&reference=...) is the shareable link.

import { empty, lineChart } from "./charts.js";
import { PALETTE } from "./colours.js";
import { api, context, el, fmt, plural } from "./common.js";
import { hook } from "./hooks.js";

const GLOBAL = "global";
const MOST_SHOWN = 12; // more lines than this: the best cell per (experiment, algorithm) at first
const root = document.getElementById("compare");
const params = new URLSearchParams(location.search);
const status = document.getElementById("cmp-status");
const onlyDiff = document.getElementById("only-diff");
const refSelect = document.getElementById("cmp-reference");
const finalTable = document.getElementById("cmp-final");
const spaceLabel = Object.fromEntries((context.spaces || []).map((s) => [s.name, s.label]));
const shown = new Set();
let data = null;

const colours = new Map();
const colourOf = (key) => {
  if (!colours.has(key)) colours.set(key, PALETTE[colours.size % PALETTE.length]);
  return colours.get(key);
};
const columnTitle = (c) => (c === GLOBAL ? "global" : c);
const chartKey = (c) => (c === GLOBAL ? "compare" : `compare-${c}`);

function defaultSelection() {
  shown.clear();
  const lines = data.lines;
  if (lines.length <= MOST_SHOWN) {
    for (const ln of lines) shown.add(ln.key);
    return;
  }
  const best = new Map();
  for (const ln of lines) {
    const group = `${ln.kind === "run" ? ln.key : ln.experiment_id} ${ln.algorithm}`;
    const m = ln.final[GLOBAL].mean;
    const b = best.get(group);
    if (!b || (m !== null && (b.final[GLOBAL].mean === null || m < b.final[GLOBAL].mean)))
      best.set(group, ln);
  }
  for (const ln of best.values()) shown.add(ln.key);
  shown.add(data.reference);
}

// The chart figures: global first (kept in the page), then one per space of the lines.
function chartNodes() {
  const holder = document.getElementById("cmp-charts");
  const spaces = data.columns.filter((c) => c !== GLOBAL);
  if (holder.dataset.spaces !== spaces.join("|")) {
    holder.dataset.spaces = spaces.join("|");
    const first = holder.firstElementChild;
    holder.replaceChildren(
      first,
      ...spaces.map((s) =>
        el(
          "figure",
          {},
          el("figcaption", {}, spaceLabel[s] ? `${s}: ${spaceLabel[s]}` : s),
          el("div", {
            class: "chart",
            id: `chart-compare-${s}`,
            role: "img",
            "aria-label": `the compared lines' ${s} errors against iterations`,
          }),
        ),
      ),
    );
  }
}

function drawCurves() {
  chartNodes();
  const lines = data.lines.filter((ln) => shown.has(ln.key));
  const x = [...new Set(lines.flatMap((ln) => ln.iterations))].sort((a, b) => a - b);
  for (const c of data.columns) {
    const node = document.getElementById(c === GLOBAL ? "chart-compare" : `chart-compare-${c}`);
    if (!lines.length || !x.length) {
      empty(
        chartKey(c),
        node,
        data.lines.length
          ? "No line chosen: tick lines of the table."
          : "None of these has finished yet.",
      );
      continue;
    }
    const drawn = lines.map((ln) => {
      const at = new Map(ln.iterations.map((it, j) => [it, j]));
      const pick = (arr) => x.map((it) => (arr && at.has(it) ? arr[at.get(it)] : null));
      const ms = c === GLOBAL ? ln.global : ln.spaces[c] || {};
      const line = {
        label: ln.kind === "run" ? ln.label : `${ln.label} (${ln.runs})`,
        colour: colourOf(ln.key),
        values: pick(ms.mean),
      };
      if (ms.std)
        line.stats = {
          std: pick(ms.std),
          count: ms.count ? pick(ms.count) : null,
          min: ms.min ? pick(ms.min) : null,
          max: ms.max ? pick(ms.max) : null,
        };
      return line;
    });
    lineChart(chartKey(c), node, {
      x,
      lines: drawn,
      group: "compare",
      xLabel: "iteration (episodes)",
      height: c === GLOBAL ? 340 : 260,
      compact: c !== GLOBAL,
      yLabel: c === GLOBAL ? "mean error over spaces (world units)" : `${c} error (world units)`,
    });
  }
}

const signed = (v) => (v === null || v === undefined ? "–" : `${v > 0 ? "+" : ""}${fmt(v)}`);

function versus(d) {
  if (!d) return null;
  const p = d.test === "exact" ? "exact" : d.p === null ? "p n/a" : `p = ${fmt(d.p, 2)}`;
  return el("span", { class: `vs ${d.verdict}` }, `Δ ${signed(d.difference)} · ${p}`);
}

function drawFinal() {
  const cols = data.columns;
  finalTable.tHead.replaceChildren(
    el(
      "tr",
      {},
      el("th", { scope: "col" }, "Show"),
      el("th", { scope: "col" }, "line"),
      el("th", { scope: "col", class: "num" }, "runs"),
      ...cols.map((c) => el("th", { scope: "col", class: "num" }, columnTitle(c))),
    ),
  );
  if (!data.lines.length) {
    finalTable.tBodies[0].replaceChildren(
      el("tr", {}, el("td", { colspan: String(cols.length + 3) }, "No finished run yet.")),
    );
    return;
  }
  finalTable.tBodies[0].replaceChildren(
    ...data.lines.map((ln) => {
      const box = el("input", { type: "checkbox", "aria-label": `Show ${ln.label}` });
      box.checked = shown.has(ln.key);
      box.addEventListener("change", () => {
        if (box.checked) shown.add(ln.key);
        else shown.delete(ln.key);
        drawCurves();
        drawFinal();
      });
      const isRef = ln.key === data.reference;
      const diffs = data.differences[ln.key] || {};
      const swatch = shown.has(ln.key) ? el("span", { class: "swatch" }) : "";
      if (swatch) swatch.style.background = colourOf(ln.key);
      return el(
        "tr",
        { dataset: { key: ln.key }, class: isRef ? "reference" : null },
        el("td", {}, box),
        el("th", { scope: "row" }, swatch, ln.label),
        el("td", { class: "num" }, String(ln.final[GLOBAL].n)),
        ...cols.map((c) => {
          const ms = ln.final[c];
          return el(
            "td",
            { class: "num", dataset: { column: c } },
            el(
              "span",
              { class: "ms" },
              ms.mean === null ? "–" : `${fmt(ms.mean)} ± ${fmt(ms.std, 2)}`,
            ),
            isRef ? null : versus(diffs[c]),
          );
        }),
      );
    }),
  );
}

function drawReference() {
  refSelect.replaceChildren(...data.lines.map((ln) => el("option", { value: ln.key }, ln.label)));
  refSelect.value = data.reference || "";
  refSelect.disabled = data.lines.length < 2;
}

function show(v) {
  if (v === null || v === undefined) return "–";
  if (Array.isArray(v))
    return v.map((x) => (typeof x === "number" ? fmt(x, 6) : String(x))).join(", ");
  if (typeof v === "object") return JSON.stringify(v);
  return typeof v === "number" ? fmt(v, 6) : String(v);
}

function items() {
  return [...data.runs, ...data.experiments];
}

function drawSettings() {
  const t = document.getElementById("cmp-settings");
  t.tHead.replaceChildren(
    el(
      "tr",
      {},
      el("th", { scope: "col" }, "setting"),
      ...items().map((x) => el("th", { scope: "col" }, x.label)),
    ),
  );
  const rows = data.settings.filter((r) => r.differs || !onlyDiff.checked);
  t.tBodies[0].replaceChildren(
    ...rows.map((r) =>
      el(
        "tr",
        { class: r.differs ? "differs" : null, dataset: { path: r.path } },
        el("th", { scope: "row" }, r.path),
        ...r.values.map((v) => el("td", {}, show(v))),
      ),
    ),
  );
  const n = data.settings.filter((r) => r.differs).length;
  document.getElementById("diff-count").textContent =
    `${n} of ${data.settings.length} settings differ (highlighted).`;
}

function query() {
  const q = new URLSearchParams();
  for (const k of ["runs", "experiments", "reference"]) if (params.get(k)) q.set(k, params.get(k));
  return q.toString();
}

async function load() {
  if (!params.get("runs") && !params.get("experiments")) {
    status.textContent =
      "Nothing to compare: tick runs on the Runs page (or experiments on Experiments) " +
      "and press Compare.";
    return;
  }
  try {
    data = await api(`/api/compare?${query()}`);
  } catch (e) {
    status.textContent = `Cannot compare: ${e.message}`;
    return;
  }
  const what = [];
  if (data.runs.length) what.push(`${data.runs.length} runs`);
  if (data.experiments.length) what.push(`${data.experiments.length} experiments`);
  document.getElementById("cmp-what").textContent = what.join(" and ");
  document
    .getElementById("cmp-items")
    .replaceChildren(
      ...data.runs.map((x) =>
        el(
          "li",
          {},
          el("a", { href: `/runs/${x.id}` }, x.label),
          ` — ${x.status}${x.experiment_name ? `, experiment ${x.experiment_name}` : ""}`,
        ),
      ),
      ...data.experiments.map((x) =>
        el("li", {}, el("a", { href: `/experiments/${x.id}` }, x.label)),
      ),
    );
  status.textContent = `${plural(data.lines.length, "line")} compared.`;
  if (!shown.size || ![...shown].every((k) => data.lines.some((ln) => ln.key === k)))
    defaultSelection();
  drawReference();
  drawFinal();
  drawCurves();
  drawSettings();
  hook.compare = data;
  root.dataset.loaded = "true";
}

refSelect.addEventListener("change", async () => {
  params.set("reference", refSelect.value);
  history.replaceState(null, "", `${location.pathname}?${query()}`);
  root.dataset.loaded = "false";
  await load();
});
document.getElementById("lines-all").addEventListener("click", () => {
  for (const ln of data.lines) shown.add(ln.key);
  drawFinal();
  drawCurves();
});
document.getElementById("lines-none").addEventListener("click", () => {
  shown.clear();
  drawFinal();
  drawCurves();
});
onlyDiff.addEventListener("change", () => data && drawSettings());
document.getElementById("copy-link").addEventListener("click", async () => {
  const out = document.getElementById("copy-status");
  try {
    await navigator.clipboard.writeText(location.href);
    out.textContent = "Link copied.";
  } catch {
    out.textContent = location.href;
  }
});
load();
