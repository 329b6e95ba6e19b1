// The experiment by cell: curves per (algorithm, grid cell) with their spread over seeds, the
// sortable table of final errors (best per column marked), its parallel coordinates (brushing
// an axis filters the table), and the settings-vs-error view.

import { announce as announceCells } from "./cell-selection.js";
import { empty, lineChart } from "./charts.js";
import { colour as algorithmColour, PALETTE } from "./colours.js";
import { api, cellText, el, fmt, poll, spaceLabel } from "./common.js";
import { hook } from "./hooks.js";
import { parallelCoordinates } from "./parallel.js";

const root = document.getElementById("experiment");
const id = Number(root.dataset.experimentId);
const table = document.getElementById("cell-table");
const spaceSelect = document.getElementById("cell-space");
const chartNode = document.getElementById("chart-cells");
const factorSection = document.getElementById("factors-section");
const factorGrid = document.getElementById("factor-grid");
const shown = new Set();
let chosen = false; // the reader picked cells: keep the choice across refreshes
let data = null; // {table, curves}
let sort = { key: null, down: false };
let brushed = null; // the rows inside every range brushed on the parallel coordinates, or null
const brushState = { ranges: {} }; // kept across redraws: the reader's ranges stay

const label = (row) =>
  `${row.algorithm}${Object.keys(row.cell).length ? ` · ${cellText(row.cell)}` : ""}`;
const colours = new Map();
const colourOf = (key) => {
  if (!colours.has(key)) colours.set(key, PALETTE[colours.size % PALETTE.length]);
  return colours.get(key);
};

function defaultSelection(rows) {
  shown.clear();
  const best = new Map();
  for (const r of rows) {
    const m = r.final.global.mean;
    if (m === null) continue;
    const b = best.get(r.algorithm);
    if (!b || m < b.final.global.mean) best.set(r.algorithm, r);
  }
  const picks = best.size ? [...best.values()] : rows.slice(0, 6);
  for (const r of picks) shown.add(r.key);
}

// The experiment page's other figures (experiment.js) follow the cells shown here: a grid's
// settings are never pooled under one algorithm's curve.
function announce() {
  const keys = data.table.rows.map((r) => r.key).filter((k) => shown.has(k));
  announceCells({ keys, rows: data.table.rows, curves: data.curves, label, colourOf });
}

function drawChart() {
  drawCellChart();
  announce(); // after: the chart by cell is drawn first, the other figures follow
}

function drawCellChart() {
  const groups = data.curves.groups;
  const space = spaceSelect.value;
  const keys = data.table.rows.map((r) => r.key).filter((k) => shown.has(k) && groups[k]);
  if (!keys.length) {
    empty(
      "cells",
      chartNode,
      Object.keys(groups).length
        ? "No cell chosen: tick rows of the table."
        : "No finished run yet.",
    );
    return;
  }
  const x = [...new Set(keys.flatMap((k) => groups[k].iterations))].sort((a, b) => a - b);
  const lines = keys.map((k) => {
    const g = groups[k];
    const ms = space === "global" ? g.global : g.spaces[space];
    const at = new Map(g.iterations.map((it, i) => [it, i]));
    const pick = (arr) => x.map((it) => (at.has(it) ? arr[at.get(it)] : null));
    const mean = pick(ms.mean),
      std = pick(ms.std);
    const row = data.table.rows.find((r) => r.key === k);
    return {
      label: `${label(row)} (${g.runs})`,
      colour: colourOf(k),
      values: mean,
      stats: {
        std,
        count: ms.count ? pick(ms.count) : null,
        min: ms.min ? pick(ms.min) : null,
        max: ms.max ? pick(ms.max) : null,
      },
    };
  });
  lineChart("cells", chartNode, {
    x,
    lines,
    xLabel: "iteration (episodes)",
    height: 340,
    yLabel:
      space === "global"
        ? "mean error over spaces (world units)"
        : `${spaceLabel(space)} error (world units)`,
  });
}

function columns() {
  const t = data.table;
  return [
    { key: "show", title: "Show", sortable: false },
    { key: "algorithm", title: "Algorithm", value: (r) => r.algorithm },
    ...t.factors.map((f) => ({
      key: `f:${f}`,
      title: f,
      factor: f,
      value: (r) => (f in r.cell ? r.cell[f] : null),
    })),
    { key: "done", title: "runs done", num: true, value: (r) => r.done },
    // The global column first, so that it stays in view beside the cell at a laptop's width.
    ...[...t.columns.filter((c) => c === "global"), ...t.columns.filter((c) => c !== "global")].map(
      (c) => ({
        key: `c:${c}`,
        title: c === "global" ? c : spaceLabel(c),
        hint: c === "global" ? "mean over spaces" : c,
        num: true,
        column: c,
        value: (r) => r.final[c].mean,
      }),
    ),
  ];
}

function compare(a, b) {
  if (a === null || a === undefined) return b === null || b === undefined ? 0 : 1;
  if (b === null || b === undefined) return -1;
  if (typeof a === "number" && typeof b === "number") return a - b;
  return JSON.stringify(a) < JSON.stringify(b) ? -1 : JSON.stringify(a) > JSON.stringify(b) ? 1 : 0;
}

function drawTable() {
  const t = data.table;
  const cols = columns();
  const head = el(
    "tr",
    {},
    ...cols.map((c) => {
      if (c.sortable === false) return el("th", { scope: "col" }, c.title);
      const th = el(
        "th",
        {
          scope: "col",
          class: `sortable${c.num ? " num" : ""}`,
          title: c.hint,
          dataset: { key: c.key },
        },
        el("button", { type: "button", class: "sort" }, c.title),
      );
      if (sort.key === c.key) th.setAttribute("aria-sort", sort.down ? "descending" : "ascending");
      th.querySelector("button").addEventListener("click", () => {
        sort = { key: c.key, down: sort.key === c.key ? !sort.down : false };
        drawTable();
      });
      return th;
    }),
  );
  table.tHead.replaceChildren(head);
  const rows = t.rows.filter((r) => !brushed || brushed.has(r.key));
  if (sort.key) {
    const col = cols.find((c) => c.key === sort.key);
    rows.sort((a, b) => {
      const va = col.value(a),
        vb = col.value(b);
      if (va === null || va === undefined) return 1; // unknown values last either way
      if (vb === null || vb === undefined) return -1;
      return sort.down ? -compare(va, vb) : compare(va, vb);
    });
  }
  if (!rows.length) {
    const text = t.rows.length ? "No row in the ranges brushed." : "No run yet.";
    table.tBodies[0].replaceChildren(
      el("tr", {}, el("td", { colspan: String(cols.length) }, text)),
    );
    return;
  }
  table.tBodies[0].replaceChildren(
    ...rows.map((r) => {
      const box = el("input", { type: "checkbox", "aria-label": `Show ${label(r)}` });
      box.checked = shown.has(r.key);
      box.addEventListener("change", () => {
        chosen = true;
        if (box.checked) shown.add(r.key);
        else shown.delete(r.key);
        drawChart();
      });
      const cells = cols.slice(1).map((c) => {
        if (c.factor)
          return el(
            "td",
            { class: c.factor in r.cell ? "" : "muted" },
            c.factor in r.cell ? String(r.cell[c.factor]) : "not read",
          );
        if (c.key === "algorithm")
          return el(
            "th",
            { scope: "row" },
            shown.has(r.key)
              ? el("span", { class: "swatch", style: null, dataset: { colour: colourOf(r.key) } })
              : "",
            r.algorithm,
          );
        if (c.key === "done") return el("td", { class: "num" }, `${r.done} / ${r.runs}`);
        const ms = r.final[c.column];
        const best = (t.best[c.column] || []).includes(r.key);
        return el(
          "td",
          { class: `num${best ? " best" : ""}`, "aria-label": best ? `best ${c.column}` : null },
          ms.mean === null ? "–" : `${fmt(ms.mean)} ± ${fmt(ms.std, 2)}`,
        );
      });
      return el(
        "tr",
        { dataset: { key: r.key, algorithm: r.algorithm } },
        el("td", {}, box),
        ...cells,
      );
    }),
  );
  for (const sw of table.querySelectorAll(".swatch")) sw.style.background = sw.dataset.colour;
}

// The grid's varied settings (categories in the grid's order, numbers sorted) and the final
// errors, one axis each; a row that does not read a setting sits in its axis's "not read" slot.
function drawParallel() {
  const t = data.table;
  const grid = t.grid || {};
  const factors = t.factors.filter((f) => (grid[f] || []).length > 1);
  const figure = document.getElementById("parallel-figure");
  figure.hidden = !factors.length || !t.rows.length;
  if (figure.hidden) {
    brushed = null;
    drawTable();
    return;
  }
  const ordered = (values) =>
    values.every((v) => typeof v === "number") ? values.slice().sort((a, b) => a - b) : values;
  const axes = [
    ...factors.map((f) => ({
      key: `f:${f}`,
      title: f.split(".").pop(),
      full: f,
      values: ordered(grid[f]),
      noneText: "not read",
      value: (r) => (f in r.cell ? r.cell[f] : null),
    })),
    ...t.columns.map((c) => ({
      key: `c:${c}`,
      title: spaceLabel(c),
      full: `final ${spaceLabel(c)} error (${c}; mean over seeds)`,
      noneText: "not finished",
      value: (r) => r.final[c].mean,
    })),
  ];
  const algorithms = [...new Set(t.rows.map((r) => r.algorithm))];
  const rows = t.rows.map((r) => ({
    key: r.key,
    colour: algorithmColour(r.algorithm, algorithms.indexOf(r.algorithm)),
    label: label(r),
  }));
  const byKey = new Map(t.rows.map((r) => [r.key, r]));
  const wrapped = axes.map((a) => ({ ...a, value: (row) => a.value(byKey.get(row.key)) }));
  const status = document.getElementById("parallel-status");
  const clear = document.getElementById("parallel-clear");
  const chart = parallelCoordinates(document.getElementById("parallel"), {
    axes: wrapped,
    rows,
    fmt,
    state: brushState,
    onBrush: (keys, ranges) => {
      brushed = keys ? new Set(keys) : null;
      status.textContent = keys
        ? `${keys.length} of ${t.rows.length} rows in the ranges brushed: the table shows those.`
        : "";
      clear.hidden = !keys;
      hook.parallel = { axes: axes.map((a) => a.key), ranges, keys };
      drawTable();
    },
  });
  clear.onclick = () => chart.clear();
}

function drawFactors() {
  const t = data.table;
  const grid = t.grid || {};
  const factors = t.factors.filter((f) => (grid[f] || []).length > 1);
  factorSection.hidden = !factors.length;
  if (!factors.length) return;
  if (factorGrid.dataset.factors !== factors.join("|")) {
    factorGrid.dataset.factors = factors.join("|");
    factorGrid.replaceChildren(
      ...factors.map((f, i) =>
        el(
          "figure",
          {},
          el("figcaption", {}, f),
          el("div", {
            class: "chart",
            id: `factor-${i}`,
            role: "img",
            "aria-label": `final global error against ${f}`,
          }),
        ),
      ),
    );
  }
  factors.forEach((f, i) => {
    const values = grid[f];
    const numeric = values.every((v) => typeof v === "number");
    const x = numeric ? values.slice().sort((a, b) => a - b) : values.map((_, j) => j);
    const position = (v) =>
      numeric ? x.indexOf(v) : values.findIndex((w) => JSON.stringify(w) === JSON.stringify(v));
    const lines = new Map();
    for (const r of t.rows) {
      if (!(f in r.cell)) continue; // the algorithm does not read f
      const rest = Object.fromEntries(Object.entries(r.cell).filter(([k]) => k !== f));
      const key = `${r.algorithm} ${JSON.stringify(rest)}`;
      if (!lines.has(key))
        lines.set(key, {
          label: `${r.algorithm}${Object.keys(rest).length ? ` · ${cellText(rest)}` : ""}`,
          values: x.map(() => null),
        });
      lines.get(key).values[position(r.cell[f])] = r.final.global.mean;
    }
    const node = document.getElementById(`factor-${i}`);
    if (!lines.size) {
      empty(`factor-${i}`, node, "No algorithm of this experiment reads this setting.");
      return;
    }
    lineChart(`factor-${i}`, node, {
      x,
      lines: [...lines.values()].map((l, j) => ({ ...l, colour: PALETTE[j % PALETTE.length] })),
      xLabel: numeric ? f : `${f} (value number)`,
      yLabel: "final global error (world units)",
      height: 240,
    });
  });
}

let signature = null;
async function refresh() {
  const [cellTable, curves] = await Promise.all([
    api(`/api/experiments/${id}/cells`),
    api(`/api/experiments/${id}/cell-curves`),
  ]);
  const sig = JSON.stringify([
    cellTable.rows.map((r) => [r.key, r.done, r.runs]),
    Object.keys(curves.groups).length,
  ]);
  if (sig !== signature) {
    signature = sig;
    data = { table: cellTable, curves };
    if (!chosen) defaultSelection(cellTable.rows);
    drawParallel(); // draws the table too, filtered by the ranges brushed
    drawChart();
    drawFactors();
    hook.cells = data;
  }
  root.dataset.cellsLoaded = "true";
  return cellTable.rows.some(
    (r) => (r.status_counts.queued || 0) + (r.status_counts.running || 0) > 0,
  );
}

spaceSelect.addEventListener("change", () => data && drawChart());
document.getElementById("cells-best").addEventListener("click", () => {
  chosen = true;
  defaultSelection(data.table.rows);
  drawTable();
  drawChart();
});
document.getElementById("cells-all").addEventListener("click", () => {
  chosen = true;
  for (const r of data.table.rows) shown.add(r.key);
  drawTable();
  drawChart();
});
document.getElementById("cells-none").addEventListener("click", () => {
  chosen = true;
  shown.clear();
  drawTable();
  drawChart();
});

// Polling stops once no run is queued or running; runs added from the page (extend) or
// re-queued start it again.
let poller = poll(refresh, 3000);
document.addEventListener("impb:experiment-changed", () => {
  poller.stop();
  poller = poll(refresh, 3000);
});
