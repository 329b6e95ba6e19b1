// Chart builders over uPlot. Every chart is kept on the test hook's charts[key] (hooks.js: the
// tests read its series and data), has axis labels with units, and follows its container's width.
import { colour, GLOBAL_COLOUR, ink, PALETTE } from "./colours.js";
import { el } from "./common.js";
import { hook } from "./hooks.js";
import { count, fmt, percent } from "./numbers.js";

// The vendored uPlot is a classic script that base.html runs before the modules: its global.
const { uPlot } = window;

const charts = hook.charts;

// The theme's ink, read at each draw (uPlot takes functions), so a switch only redraws.
const axisInk = {
  stroke: () => ink().axis,
  grid: { stroke: () => ink().grid },
  ticks: { stroke: () => ink().grid },
};
// The global error's line follows the theme; an algorithm's colour is the same in both.
const strokeOf = (c) => (c === GLOBAL_COLOUR ? () => ink().global : c);
// Tick labels in the one number format (numbers.js): counts on an iteration axis, else values.
const countTicks = (_u, splits) => splits.map((v) => (Number.isInteger(v) ? count(v) : fmt(v)));
const valueTicks = (_u, splits) => splits.map((v) => fmt(v));
window.addEventListener("impb-theme", () => {
  for (const u of Object.values(charts)) u.redraw(false);
});

export function alpha(hex, a) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255},${(n >> 8) & 255},${n & 255},${a})`;
}

function widthOf(node) {
  return Math.max(280, Math.floor(node.getBoundingClientRect().width || node.clientWidth || 600));
}

const resizers = new Map();
let resizeTimer = null;
window.addEventListener("resize", () => {
  clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {
    for (const [u, node] of resizers) {
      if (!document.body.contains(node)) {
        resizers.delete(u);
        continue;
      }
      u.setSize({ width: widthOf(node), height: u.height });
    }
  }, 150);
});

function place(key, node, opts, data) {
  const old = charts[key];
  if (old) {
    resizers.delete(old);
    old.destroy();
  }
  node.replaceChildren();
  const u = new uPlot(opts, data, node);
  charts[key] = u;
  resizers.set(u, node);
  return u;
}

export function empty(key, node, text) {
  delete lastArgs[key];
  const old = charts[key];
  if (old) {
    resizers.delete(old);
    old.destroy();
    delete charts[key];
  }
  node.replaceChildren(el("p", { class: "empty" }, text));
}

function axes(xLabel, yLabel, extraY) {
  return [
    { ...axisInk, label: xLabel, labelSize: 20, size: 40, values: countTicks },
    Object.assign(
      { ...axisInk, label: yLabel, labelSize: 20, size: 56, values: valueTicks },
      extraY || {},
    ),
  ];
}

// Per-chart choices that survive a redraw (a live chart is redrawn as its data grows); charts
// of one `group` share them (the experiment's seven curve charts switch log-x together).
const prefs = {};
const lastArgs = {};
const groups = {};
const SPREADS = { std: "± std", se: "± standard error", minmax: "min–max" };

function prefOf(opts, key) {
  const g = opts.group || key;
  if (!prefs[g]) prefs[g] = { logX: opts.logX !== undefined ? !!opts.logX : false, spread: "std" };
  return prefs[g];
}

function redrawGroup(g) {
  for (const k of groups[g] || []) {
    const a = lastArgs[k];
    if (a && document.body.contains(a.node)) lineChart(k, a.node, a.opts);
  }
}

// Log-x without losing iteration 0 (the empty memory): positions are log10(iteration), and 0
// sits a little left of the first positive point, at the axis' left edge, labelled as such.
function logAxis(x, plotWidth) {
  const pos = x.filter((v) => v > 0);
  const first = pos.length ? Math.min(...pos) : 1;
  const last = pos.length ? Math.max(...pos) : 10;
  // Iteration 0 about 50 px left of the first point, whatever the chart's width.
  const p = Math.min(0.2, 50 / Math.max(100, plotWidth));
  const span = Math.max(0.5, Math.log10(last) - Math.log10(first));
  const zero = Math.log10(first) - Math.max(0.15, (span * p) / (1 - p));
  const zeroLabel = plotWidth > 500 ? "0 (empty)" : "0";
  const fwd = (v) => (v > 0 ? Math.log10(v) : zero);
  const ticks = [];
  if (x.some((v) => v <= 0)) ticks.push(zero);
  for (let d = Math.floor(Math.log10(first)); d <= Math.ceil(Math.log10(last)); d++) {
    for (const m of plotWidth > 500 ? [1, 2, 5] : [1]) {
      // ticks that fit the width
      const v = m * 10 ** d;
      if (v >= first * 0.999 && v <= last * 1.001) ticks.push(Math.log10(v));
    }
  }
  const label = (t) => (t === zero ? zeroLabel : count(Math.round(10 ** t)));
  return { fwd, zero, ticks, label };
}

function clip(values, range) {
  if (!range) return values;
  return values.map((v) =>
    v === null || v === undefined ? null : Math.min(range[1], Math.max(range[0], v)),
  );
}

// The band of a line from its statistics ({std, count, min, max}) for the chosen spread.
function bandOf(ln, spread) {
  const st = ln.stats;
  const m = ln.values;
  if (!st) return ln.lo && ln.hi ? { lo: ln.lo, hi: ln.hi, text: null } : null;
  const ok = (i) => m[i] !== null && m[i] !== undefined;
  if (spread === "minmax" && st.min && st.max) {
    return {
      lo: st.min.slice(),
      hi: st.max.slice(),
      text: (i) => (ok(i) && st.min[i] !== null ? `${fmt(st.min[i])}–${fmt(st.max[i])}` : ""),
    };
  }
  const w = m.map((_v, i) => {
    if (!ok(i) || st.std[i] === null) return null;
    if (spread === "se")
      return st.count && st.count[i] > 0 ? st.std[i] / Math.sqrt(st.count[i]) : null;
    return st.std[i];
  });
  return {
    lo: m.map((v, i) => (w[i] === null ? null : v - w[i])),
    hi: m.map((v, i) => (w[i] === null ? null : v + w[i])),
    text: (i) => (w[i] === null ? "" : `± ${fmt(w[i], 2)}`),
  };
}

function tools(key, _node, opts, pref, hasStats) {
  const g = opts.group || key;
  const box = el("div", { class: "chart-tools" });
  const logx = el("input", {
    type: "checkbox",
    class: "logx",
    "aria-label": "logarithmic iteration axis",
  });
  logx.checked = pref.logX;
  logx.addEventListener("change", () => {
    pref.logX = logx.checked;
    redrawGroup(g);
  });
  box.append(el("label", {}, logx, " log x"));
  if (hasStats) {
    const sel = el(
      "select",
      {
        class: opts.compact ? "spread compact" : "spread",
        "aria-label": "spread shaded around each line",
      },
      ...Object.entries(SPREADS).map(([v, t]) => el("option", { value: v }, t)),
    );
    sel.value = pref.spread;
    sel.addEventListener("change", () => {
      pref.spread = sel.value;
      redrawGroup(g);
    });
    box.append(el("label", {}, "band ", sel));
  }
  const reset = el(
    "button",
    { type: "button", class: "small secondary reset-zoom", title: "or double-click the chart" },
    "Reset zoom",
  );
  box.append(reset);
  if (!opts.compact) box.append(el("span", { class: "hint" }, "drag across the chart to zoom"));
  return { box, reset };
}

// lines: [{label, values, colour?, running?, stats?: {std, count, min, max}, lo?, hi?}] over x.
// stats give the band (spread chosen in the chart's tools), clipped to `clip` ([lo, hi], the
// possible range); a running line is dashed. logX (default for learning curves) is a toggle.
export function lineChart(key, node, opts) {
  const { x, lines, xLabel, yLabel, height = 260, yRange, logY } = opts;
  lastArgs[key] = { node, opts };
  const g = opts.group || key;
  if (!groups[g]) groups[g] = new Set();
  groups[g].add(key);
  const pref = prefOf(opts, key);
  const hasStats = lines.some((ln) => ln.stats);
  const { box, reset } = tools(key, node, opts, pref, hasStats);
  const plot = el("div", { class: "chart-plot" });
  const log = pref.logX && x.some((v) => v > 0) ? logAxis(x, widthOf(node) - 80) : null;
  const xs = log ? x.map(log.fwd) : x;
  const data = [xs];
  const series = [
    {
      label: xLabel,
      value: (_u, _v, _si, idx) =>
        idx === null || idx === undefined ? "–" : x[idx] === 0 ? "0 (empty memory)" : fmt(x[idx]),
    },
  ];
  const bands = [];
  const edges = [];
  lines.forEach((ln, i) => {
    const c = ln.colour || colour(ln.label, i);
    const band = bandOf(ln, pref.spread);
    data.push(clip(ln.values, opts.clip));
    const at = data.length - 1;
    const label = ln.running ? `${ln.label} (running)` : ln.label;
    series.push({
      label,
      stroke: strokeOf(c),
      width: ln.running ? 1.5 : 2,
      dash: ln.running ? [6, 4] : undefined,
      spanGaps: true,
      points: { show: x.length < 40 },
      value: (_u, _v, _si, idx) => {
        if (
          idx === null ||
          idx === undefined ||
          ln.values[idx] === null ||
          ln.values[idx] === undefined
        )
          return "–";
        const extra = band?.text ? band.text(idx) : "";
        return extra ? `${fmt(ln.values[idx])} ${extra}` : fmt(ln.values[idx]);
      },
    });
    if (band) {
      data.push(clip(band.hi, opts.clip), clip(band.lo, opts.clip));
      series.push({
        label: `${ln.label} band high`,
        stroke: "transparent",
        spanGaps: true,
        points: { show: false },
      });
      series.push({
        label: `${ln.label} band low`,
        stroke: "transparent",
        spanGaps: true,
        points: { show: false },
      });
      bands.push({ series: [at + 1, at + 2], fill: alpha(c, 0.16) });
      edges.push(at + 1, at + 2);
    }
  });
  const zeroNote =
    log && x.some((v) => v <= 0)
      ? opts.compact
        ? "; 0: empty memory"
        : "; 0: the empty memory"
      : "";
  const logLabel = opts.compact
    ? `iteration (log scale${zeroNote})`
    : `${xLabel}, log scale${zeroNote}`;
  const xAxis = {
    ...axisInk,
    label: log ? logLabel : xLabel,
    labelSize: 20,
    size: 40,
    values: countTicks,
  };
  if (log) {
    xAxis.splits = () => log.ticks;
    xAxis.values = (_u, splits) => splits.map(log.label);
  }
  const uopts = {
    width: widthOf(node),
    height,
    series,
    bands,
    scales: {
      x: Object.assign({ time: false }, log ? { range: (_u, _a, b) => [log.zero, b] } : {}),
      y: Object.assign(logY ? { distr: 3 } : {}, yRange ? { range: yRange } : {}),
    },
    axes: [xAxis, { ...axisInk, label: yLabel, labelSize: 20, size: 60, values: valueTicks }],
    legend: { live: true },
    cursor: { drag: { x: true, y: false } },
  };
  const old = charts[key];
  if (old) {
    resizers.delete(old);
    old.destroy();
  }
  node.replaceChildren(box, plot);
  const u = new uPlot(uopts, data, plot);
  charts[key] = u;
  resizers.set(u, node);
  u.impbLogX = !!log;
  u.impbTicks = log ? log.ticks.map(log.label) : null;
  u.impbX = x;
  u.impbSpread = pref.spread;
  u.impbLines = lines;
  reset.addEventListener("click", () =>
    u.setScale("x", { min: log ? log.zero : xs[0], max: xs[xs.length - 1] }),
  );
  const legendRows = u.root.querySelectorAll(".u-legend .u-series");
  for (const i of edges) if (legendRows[i]) legendRows[i].classList.add("band-edge");
  return u;
}

// Stacked shares: layers [{label, values, colour}] summing to 1 at each x; bands fill between
// consecutive cumulative sums; the legend shows each layer's own share.
export function stackedChart(key, node, { x, layers, xLabel, yLabel, height = 260 }) {
  const data = [x];
  const series = [{ label: xLabel }];
  const bands = [];
  const acc = x.map(() => 0);
  layers.forEach((ly, i) => {
    const c = ly.colour || PALETTE[i % PALETTE.length];
    ly.values.forEach((v, j) => {
      acc[j] += v || 0;
    });
    data.push(acc.slice());
    series.push({
      label: ly.label,
      stroke: c,
      width: 1,
      points: { show: false },
      fill: i === 0 ? alpha(c, 0.55) : undefined,
      value: (_u, _v, _si, idx) =>
        idx === null || idx === undefined ? "–" : fmt(ly.values[idx], 2),
    });
    if (i > 0) bands.push({ series: [i + 1, i], fill: alpha(c, 0.55) });
  });
  const opts = {
    width: widthOf(node),
    height,
    series,
    bands,
    scales: { x: { time: false }, y: { range: [0, 1] } },
    axes: axes(xLabel, yLabel),
    cursor: { points: { show: false }, drag: { x: true, y: false } },
  };
  const u = place(key, node, opts, data);
  u.impbLayers = layers;
  const reset = el("button", { type: "button", class: "small secondary reset-zoom" }, "Reset zoom");
  reset.addEventListener("click", () => u.setScale("x", { min: x[0], max: x[x.length - 1] }));
  node.append(
    el(
      "div",
      { class: "chart-tools" },
      reset,
      el("span", { class: "hint" }, "drag across the chart to zoom"),
    ),
  );
  return u;
}

// Grouped bars: groups [{label, values}] over integer categories cats (e.g. policy sizes).
export function barChart(key, node, { cats, groups, xLabel, yLabel, height = 240 }) {
  const n = Math.max(1, groups.length);
  const w = 0.8 / n;
  const xs = [];
  for (const c of cats) for (let j = 0; j < n; j++) xs.push(c + (j - (n - 1) / 2) * w);
  const data = [xs];
  // Hovering anywhere on a category shows every group's value there (and the category).
  const catOf = (idx) => (idx === null || idx === undefined ? null : Math.floor(idx / n));
  const series = [
    {
      label: xLabel,
      value: (_u, _v, _si, idx) => (catOf(idx) === null ? "–" : String(cats[catOf(idx)])),
    },
  ];
  groups.forEach((g, j) => {
    const col = g.colour || colour(g.label, j);
    const vals = xs.map(() => null);
    cats.forEach((_c, ci) => {
      vals[ci * n + j] = g.values[ci] ?? 0;
    });
    data.push(vals);
    series.push({
      label: g.label,
      stroke: col,
      fill: alpha(col, 0.75),
      width: 1,
      paths: uPlot.paths.bars({ size: [0.92, Infinity], align: 0 }),
      points: { show: false },
      value: (_u, _v, _si, idx) => (catOf(idx) === null ? "–" : percent(g.values[catOf(idx)] ?? 0)),
    });
  });
  const lo = cats.length ? Math.min(...cats) - 0.5 : 0;
  const hi = cats.length ? Math.max(...cats) + 0.5 : 1;
  const opts = {
    width: widthOf(node),
    height,
    series,
    scales: {
      x: { time: false, range: [lo, hi] },
      y: { range: (_u, _a, b) => [0, Math.max(b, 1e-9) * 1.08] },
    },
    axes: [
      {
        ...axisInk,
        label: xLabel,
        labelSize: 20,
        size: 40,
        splits: () => cats,
        values: (_u, v) => v.map(String),
      },
      { ...axisInk, label: yLabel, labelSize: 20, size: 56, values: valueTicks },
    ],
    legend: { live: true },
    cursor: { points: { show: false }, drag: { x: false, y: false } },
  };
  const u = place(key, node, opts, data);
  u.impbGroups = groups;
  u.impbCats = cats;
  return u;
}

// Points (x sorted on the way in) with rectangles drawn under them; onPick(x, y) on click.
export function scatterChart(
  key,
  node,
  { xs, ys, xLabel, yLabel, xRange, yRange, rects, onPick, height = 420 },
) {
  const order = xs.map((_, i) => i).sort((a, b) => xs[a] - xs[b]);
  const data = [order.map((i) => xs[i]), order.map((i) => ys[i])];
  const maxInterest = Math.max(1e-12, ...rects.map((r) => r.interest));
  const opts = {
    width: widthOf(node),
    height,
    mode: 1,
    series: [
      { label: xLabel },
      {
        label: yLabel,
        stroke: "#1f5fbf",
        paths: () => null,
        points: {
          show: true,
          size: 3.5,
          stroke: "#1f5fbf",
          fill: "rgba(31,95,191,0.55)",
          width: 0.5,
        },
      },
    ],
    scales: { x: { time: false, range: xRange }, y: { range: yRange } },
    axes: axes(xLabel, yLabel),
    legend: { show: false },
    cursor: { drag: { x: false, y: false }, points: { show: false } },
    hooks: {
      drawClear: [
        (u) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.beginPath();
          ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
          ctx.clip();
          for (const r of rects) {
            const x0 = u.valToPos(r.x0, "x", true),
              x1 = u.valToPos(r.x1, "x", true);
            const y0 = u.valToPos(r.y0, "y", true),
              y1 = u.valToPos(r.y1, "y", true);
            const a = 0.04 + (0.5 * Math.max(0, r.interest)) / maxInterest;
            ctx.fillStyle = `rgba(240,140,0,${a})`;
            ctx.fillRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0), Math.abs(y1 - y0));
            ctx.strokeStyle = "rgba(160,90,0,0.35)";
            ctx.lineWidth = 1;
            ctx.strokeRect(
              Math.min(x0, x1),
              Math.min(y0, y1),
              Math.abs(x1 - x0),
              Math.abs(y1 - y0),
            );
          }
          ctx.restore();
        },
      ],
      draw: [
        (u) => {
          const m = u.impbMarker;
          if (!m) return;
          const ctx = u.ctx;
          const px = u.valToPos(m.x, "x", true),
            py = u.valToPos(m.y, "y", true);
          ctx.save();
          ctx.strokeStyle = m.colour || "#c2255c";
          ctx.lineWidth = 2.5;
          ctx.beginPath();
          ctx.moveTo(px - 8, py);
          ctx.lineTo(px + 8, py);
          ctx.moveTo(px, py - 8);
          ctx.lineTo(px, py + 8);
          ctx.stroke();
          if (m.reached) {
            const rx = u.valToPos(m.reached.x, "x", true),
              ry = u.valToPos(m.reached.y, "y", true);
            ctx.strokeStyle = "#2b8a3e";
            ctx.beginPath();
            ctx.arc(rx, ry, 7, 0, 2 * Math.PI);
            ctx.stroke();
          }
          ctx.restore();
        },
      ],
    },
  };
  const u = place(key, node, opts, data);
  u.impbRects = rects;
  if (onPick) {
    u.over.addEventListener("click", (e) => {
      const box = u.over.getBoundingClientRect();
      const left = e.clientX - box.left,
        top = e.clientY - box.top;
      if (left < 0 || top < 0 || left > box.width || top > box.height) return;
      onPick(u.posToVal(left, "x"), u.posToVal(top, "y"));
    });
  }
  return u;
}
