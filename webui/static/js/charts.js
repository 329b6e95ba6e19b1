// Chart builders over uPlot. Every chart is kept on window.impbCharts[key] (tests read
// its series and data), has axis labels with units, and follows its container's width.
"use strict";

(function () {
  const PALETTE = ["#1f5fbf", "#d9480f", "#2b8a3e", "#862e9c", "#c2255c", "#0b7285", "#5c940d", "#495057"];
  const ALGO_COLOURS = { "RandomPolicy": "#495057", "SAGG-RIAC": "#2b8a3e", "Random-PB": "#d9480f", "IM-PB": "#1f5fbf" };
  window.impbCharts = window.impbCharts || {};

  function colour(name, i) {
    return ALGO_COLOURS[name] || PALETTE[i % PALETTE.length];
  }

  function alpha(hex, a) {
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
        if (!document.body.contains(node)) { resizers.delete(u); continue; }
        u.setSize({ width: widthOf(node), height: u.height });
      }
    }, 150);
  });

  function place(key, node, opts, data) {
    const old = window.impbCharts[key];
    if (old) { resizers.delete(old); old.destroy(); }
    node.replaceChildren();
    const u = new uPlot(opts, data, node);
    window.impbCharts[key] = u;
    resizers.set(u, node);
    return u;
  }

  function empty(key, node, text) {
    const old = window.impbCharts[key];
    if (old) { resizers.delete(old); old.destroy(); delete window.impbCharts[key]; }
    node.replaceChildren(impb.el("p", { class: "empty" }, text));
  }

  function axes(xLabel, yLabel, extraY) {
    return [
      { label: xLabel, labelSize: 20, size: 40 },
      Object.assign({ label: yLabel, labelSize: 20, size: 56 }, extraY || {}),
    ];
  }

  // lines: [{label, values, colour?, lo?, hi?}] over x; lo/hi shade a band around the line.
  function lineChart(key, node, { x, lines, xLabel, yLabel, height = 260, yRange, logY }) {
    const data = [x];
    const series = [{ label: xLabel }];
    const bands = [];
    const edges = [];
    lines.forEach((ln, i) => {
      const c = ln.colour || colour(ln.label, i);
      data.push(ln.values);
      const at = data.length - 1;
      series.push({ label: ln.label, stroke: c, width: 2, spanGaps: true, points: { show: x.length < 40 } });
      if (ln.lo && ln.hi) {
        data.push(ln.hi, ln.lo);
        series.push({ label: `${ln.label} +σ`, stroke: "transparent", spanGaps: true, points: { show: false } });
        series.push({ label: `${ln.label} −σ`, stroke: "transparent", spanGaps: true, points: { show: false } });
        bands.push({ series: [at + 1, at + 2], fill: alpha(c, 0.16) });
        edges.push(at + 1, at + 2);
      }
    });
    const opts = {
      width: widthOf(node), height,
      series, bands,
      scales: { x: { time: false }, y: Object.assign(logY ? { distr: 3 } : {}, yRange ? { range: yRange } : {}) },
      axes: axes(xLabel, yLabel),
      legend: { live: true },
      cursor: { drag: { x: true, y: false } },
    };
    const u = place(key, node, opts, data);
    const legendRows = u.root.querySelectorAll(".u-legend .u-series");
    for (const i of edges) if (legendRows[i]) legendRows[i].classList.add("band-edge");
    return u;
  }

  // Stacked shares: layers [{label, values, colour}] summing to 1 at each x; bands fill between
  // consecutive cumulative sums; the legend shows each layer's own share.
  function stackedChart(key, node, { x, layers, xLabel, yLabel, height = 260 }) {
    const data = [x];
    const series = [{ label: xLabel }];
    const bands = [];
    const acc = x.map(() => 0);
    layers.forEach((ly, i) => {
      const c = ly.colour || PALETTE[i % PALETTE.length];
      ly.values.forEach((v, j) => { acc[j] += v || 0; });
      data.push(acc.slice());
      series.push({
        label: ly.label, stroke: c, width: 1, points: { show: false },
        fill: i === 0 ? alpha(c, 0.55) : undefined,
        value: (u, v, si, idx) => (idx === null || idx === undefined ? "–" : impb.fmt(ly.values[idx], 2)),
      });
      if (i > 0) bands.push({ series: [i + 1, i], fill: alpha(c, 0.55) });
    });
    const opts = {
      width: widthOf(node), height, series, bands,
      scales: { x: { time: false }, y: { range: [0, 1] } },
      axes: axes(xLabel, yLabel),
      cursor: { points: { show: false }, drag: { x: true, y: false } },
    };
    const u = place(key, node, opts, data);
    u.impbLayers = layers;
    return u;
  }

  // Grouped bars: groups [{label, values}] over integer categories cats (e.g. policy sizes).
  function barChart(key, node, { cats, groups, xLabel, yLabel, height = 240 }) {
    const n = Math.max(1, groups.length);
    const w = 0.8 / n;
    const xs = [];
    for (const c of cats) for (let j = 0; j < n; j++) xs.push(c + (j - (n - 1) / 2) * w);
    const data = [xs];
    const series = [{ label: xLabel }];
    groups.forEach((g, j) => {
      const col = g.colour || colour(g.label, j);
      const vals = xs.map(() => null);
      cats.forEach((c, ci) => { vals[ci * n + j] = g.values[ci] ?? 0; });
      data.push(vals);
      series.push({
        label: g.label, stroke: col, fill: alpha(col, 0.75), width: 1,
        paths: uPlot.paths.bars({ size: [0.92, Infinity], align: 0 }),
        points: { show: false },
      });
    });
    const lo = cats.length ? Math.min(...cats) - 0.5 : 0;
    const hi = cats.length ? Math.max(...cats) + 0.5 : 1;
    const opts = {
      width: widthOf(node), height, series,
      scales: { x: { time: false, range: [lo, hi] }, y: { range: (u, a, b) => [0, Math.max(b, 1e-9) * 1.08] } },
      axes: [
        { label: xLabel, labelSize: 20, size: 40, splits: () => cats, values: (u, v) => v.map(String) },
        { label: yLabel, labelSize: 20, size: 56 },
      ],
      legend: { live: false },
      cursor: { points: { show: false } },
    };
    const u = place(key, node, opts, data);
    u.impbGroups = groups;
    u.impbCats = cats;
    return u;
  }

  // Points (x sorted on the way in) with rectangles drawn under them; onPick(x, y) on click.
  function scatterChart(key, node, { xs, ys, xLabel, yLabel, xRange, yRange, rects, onPick, height = 420 }) {
    const order = xs.map((_, i) => i).sort((a, b) => xs[a] - xs[b]);
    const data = [order.map((i) => xs[i]), order.map((i) => ys[i])];
    const maxInterest = Math.max(1e-12, ...rects.map((r) => r.interest));
    const opts = {
      width: widthOf(node), height, mode: 1,
      series: [
        { label: xLabel },
        { label: yLabel, stroke: "#1f5fbf", paths: () => null,
          points: { show: true, size: 3.5, stroke: "#1f5fbf", fill: "rgba(31,95,191,0.55)", width: 0.5 } },
      ],
      scales: { x: { time: false, range: xRange }, y: { range: yRange } },
      axes: axes(xLabel, yLabel),
      legend: { show: false },
      cursor: { drag: { x: false, y: false }, points: { show: false } },
      hooks: {
        drawClear: [(u) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.beginPath();
          ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
          ctx.clip();
          for (const r of rects) {
            const x0 = u.valToPos(r.x0, "x", true), x1 = u.valToPos(r.x1, "x", true);
            const y0 = u.valToPos(r.y0, "y", true), y1 = u.valToPos(r.y1, "y", true);
            const a = 0.04 + 0.5 * Math.max(0, r.interest) / maxInterest;
            ctx.fillStyle = `rgba(240,140,0,${a.toFixed(3)})`;
            ctx.fillRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0), Math.abs(y1 - y0));
            ctx.strokeStyle = "rgba(160,90,0,0.35)";
            ctx.lineWidth = 1;
            ctx.strokeRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0), Math.abs(y1 - y0));
          }
          ctx.restore();
        }],
        draw: [(u) => {
          const m = u.impbMarker;
          if (!m) return;
          const ctx = u.ctx;
          const px = u.valToPos(m.x, "x", true), py = u.valToPos(m.y, "y", true);
          ctx.save();
          ctx.strokeStyle = m.colour || "#c2255c";
          ctx.lineWidth = 2.5;
          ctx.beginPath();
          ctx.moveTo(px - 8, py); ctx.lineTo(px + 8, py); ctx.moveTo(px, py - 8); ctx.lineTo(px, py + 8);
          ctx.stroke();
          if (m.reached) {
            const rx = u.valToPos(m.reached.x, "x", true), ry = u.valToPos(m.reached.y, "y", true);
            ctx.strokeStyle = "#2b8a3e";
            ctx.beginPath(); ctx.arc(rx, ry, 7, 0, 2 * Math.PI); ctx.stroke();
          }
          ctx.restore();
        }],
      },
    };
    const u = place(key, node, opts, data);
    u.impbRects = rects;
    if (onPick) {
      u.over.addEventListener("click", (e) => {
        const box = u.over.getBoundingClientRect();
        const left = e.clientX - box.left, top = e.clientY - box.top;
        if (left < 0 || top < 0 || left > box.width || top > box.height) return;
        onPick(u.posToVal(left, "x"), u.posToVal(top, "y"));
      });
    }
    return u;
  }

  window.impbChart = { lineChart, stackedChart, barChart, scatterChart, empty, colour, alpha, PALETTE };
})();
