// Parallel coordinates in SVG: one vertical axis per setting or measure, one polyline per row
// crossing every axis at its value. Dragging along an axis brushes a range on it; the rows
// inside every brushed range pass, the others are dimmed, and `onBrush` hears which pass (null
// once no brush is left). A click on an axis without dragging clears its brush.
//
// axes: [{key, title, values?: [...] (a category axis: its values in order), value: (row) =>
// a number, one of the values, or null (the row's "none" slot below the axis)}]
// rows: [{key, colour, label}]
// state: {ranges} to keep the ranges brushed from one drawing to the next (the same object
// each time); onBrush(keys, ranges): ranges per axis key, {lo, hi, none} on a number axis,
// {values, none} on a category one (none: the range holds the "none" slot).

const NS = "http://www.w3.org/2000/svg";
// An SVG coordinate to a tenth of a pixel: short path data, not a number for a reader.
const tenth = (v) => Math.round(v * 10) / 10;
const TOP = 34; // room for the axes' titles
const BOTTOM = 30; // room for the "none" slot
const SIDE = 46;
const NONE_GAP = 16;

function svg(tag, attrs = {}) {
  const node = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs))
    if (v !== null && v !== undefined) node.setAttribute(k, v);
  return node;
}

const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);

function tickText(v, fmt) {
  if (typeof v === "number") return fmt(v);
  return Array.isArray(v) ? v.join(" ") : String(v);
}

// An axis's scale: a value's y (null: the "none" slot) and the ticks it labels.
function scaleOf(axis, rows, top, bottom, fmt) {
  const none = bottom + NONE_GAP;
  if (axis.values) {
    const n = axis.values.length;
    const at = (i) => (n === 1 ? (top + bottom) / 2 : bottom - (i * (bottom - top)) / (n - 1));
    return {
      y: (v) => {
        if (v === null || v === undefined) return none;
        const i = axis.values.findIndex((w) => same(w, v));
        return i < 0 ? none : at(i);
      },
      ticks: axis.values.map((v, i) => [at(i), tickText(v, fmt)]),
      none,
    };
  }
  const vs = rows.map((r) => axis.value(r)).filter((v) => typeof v === "number");
  let lo = vs.length ? Math.min(...vs) : 0;
  let hi = vs.length ? Math.max(...vs) : 1;
  if (hi === lo) {
    const pad = Math.abs(lo) * 0.05 || 0.5;
    lo -= pad;
    hi += pad;
  }
  const y = (v) =>
    typeof v !== "number" ? none : bottom - ((v - lo) / (hi - lo)) * (bottom - top);
  const ticks = [0, 0.25, 0.5, 0.75, 1].map((f) => {
    const v = lo + f * (hi - lo);
    return [y(v), fmt(v)];
  });
  return {
    y,
    ticks,
    none,
    lo,
    hi,
    value: (py) => lo + ((bottom - py) / (bottom - top)) * (hi - lo),
  };
}

// A range in values (as `onBrush` reports it) back in pixels on a scale: a number range
// between its ends, a category range around its values, either down to the "none" slot if it
// held it.
function pixelsOf(range, scale) {
  const ys = range.values
    ? range.values.map((v) => scale.y(v)).flatMap((y) => [y - 2, y + 2])
    : [scale.y(range.lo), scale.y(range.hi)];
  if (range.none) ys.push(scale.none - 2, scale.none + 2);
  return ys.length ? [Math.min(...ys), Math.max(...ys)] : [scale.none, scale.none];
}

export function parallelCoordinates(node, { axes, rows, fmt, height = 300, onBrush, state }) {
  const width = Math.max(560, Math.floor(node.getBoundingClientRect().width || 900));
  const top = TOP;
  const bottom = height - BOTTOM - NONE_GAP;
  const step = axes.length > 1 ? (width - 2 * SIDE) / (axes.length - 1) : 0;
  const xOf = (i) => (axes.length > 1 ? SIDE + i * step : width / 2);
  const scales = axes.map((a) => scaleOf(a, rows, top, bottom, fmt));
  // axis key -> [y0, y1] in pixels, y0 < y1; `state.ranges` keeps them in values across
  // redraws, so that a range stays on the same values when new runs move an axis's scale.
  const brushes = {};
  for (const [i, a] of axes.entries()) {
    const r = state?.ranges?.[a.key];
    if (r) brushes[a.key] = pixelsOf(r, scales[i]);
  }
  const root = svg("svg", {
    width,
    height,
    viewBox: `0 0 ${width} ${height}`,
    class: "parallel",
    role: "img",
    "aria-label": `parallel coordinates: ${axes.map((a) => a.title).join(", ")}`,
  });
  const lineLayer = svg("g", { class: "lines" });
  const lines = new Map();
  for (const r of rows) {
    const points = axes.map((a, i) => `${tenth(xOf(i))},${tenth(scales[i].y(a.value(r)))}`);
    const line = svg("polyline", {
      points: points.join(" "),
      stroke: r.colour,
      "data-key": r.key,
    });
    const title = svg("title");
    title.textContent = r.label;
    line.append(title);
    lines.set(r.key, line);
    lineLayer.append(line);
  }
  root.append(lineLayer);

  const passing = () => {
    const active = axes.map((a, i) => [a, i]).filter(([a]) => brushes[a.key]);
    if (!active.length) return null;
    return rows
      .filter((r) =>
        active.every(([a, i]) => {
          const y = scales[i].y(a.value(r));
          const [y0, y1] = brushes[a.key];
          return y >= y0 && y <= y1;
        }),
      )
      .map((r) => r.key);
  };
  const report = () => {
    const keys = passing();
    const pass = keys ? new Set(keys) : null;
    for (const [k, line] of lines) line.classList.toggle("dimmed", !!pass && !pass.has(k));
    const ranges = {};
    axes.forEach((a, i) => {
      const b = brushes[a.key];
      if (!b) return;
      const none = b[0] <= scales[i].none && scales[i].none <= b[1];
      ranges[a.key] = scales[i].value
        ? { lo: scales[i].value(b[1]), hi: scales[i].value(b[0]), none }
        : {
            values: (a.values || []).filter(
              (v) => scales[i].y(v) >= b[0] && scales[i].y(v) <= b[1],
            ),
            none,
          };
    });
    if (state) state.ranges = ranges;
    onBrush?.(keys, ranges);
  };

  axes.forEach((a, i) => {
    const x = xOf(i);
    const g = svg("g", { class: "axis", "data-axis": a.key, transform: `translate(${x},0)` });
    g.append(svg("line", { x1: 0, x2: 0, y1: top, y2: bottom, class: "axis-line" }));
    const title = svg("text", { x: 0, y: top - 18, "text-anchor": "middle", class: "axis-title" });
    title.textContent = a.title;
    const full = svg("title");
    full.textContent = a.full || a.title;
    title.append(full);
    g.append(title);
    for (const [y, text] of scales[i].ticks) {
      g.append(svg("line", { x1: -4, x2: 0, y1: y, y2: y, class: "tick" }));
      const t = svg("text", { x: -6, y: y + 3, "text-anchor": "end", class: "tick-label" });
      t.textContent = text;
      g.append(t);
    }
    if (rows.some((r) => scales[i].y(a.value(r)) === scales[i].none)) {
      const t = svg("text", {
        x: 0,
        y: scales[i].none + 12,
        "text-anchor": "middle",
        class: "tick-label none",
      });
      t.textContent = a.noneText || "none";
      g.append(t);
    }
    const band = svg("rect", { x: -7, width: 14, class: "brush", visibility: "hidden" });
    const showBand = () => {
      const b = brushes[a.key];
      band.setAttribute("visibility", b ? "visible" : "hidden");
      if (b) {
        band.setAttribute("y", b[0]);
        band.setAttribute("height", Math.max(1, b[1] - b[0]));
      }
    };
    showBand();
    g.append(band);
    // The hit area: a strip around the axis, over its whole height (the "none" slot included).
    const hit = svg("rect", {
      x: -14,
      y: top - 6,
      width: 28,
      height: scales[i].none - top + 14,
      class: "hit",
      "data-axis": a.key,
    });
    let start = null;
    const yAt = (ev) => {
      const box = root.getBoundingClientRect();
      return ((ev.clientY - box.top) * height) / box.height;
    };
    hit.addEventListener("pointerdown", (ev) => {
      ev.preventDefault();
      hit.setPointerCapture?.(ev.pointerId);
      start = yAt(ev);
    });
    hit.addEventListener("pointermove", (ev) => {
      if (start === null) return;
      const y = yAt(ev);
      brushes[a.key] = [Math.min(start, y), Math.max(start, y)];
      showBand();
    });
    hit.addEventListener("pointerup", (ev) => {
      if (start === null) return;
      const y = yAt(ev);
      if (Math.abs(y - start) < 3) delete brushes[a.key];
      else brushes[a.key] = [Math.min(start, y), Math.max(start, y)];
      start = null;
      showBand();
      report();
    });
    g.append(hit);
    root.append(g);
  });
  node.replaceChildren(root);
  report();
  return {
    brushes,
    clear() {
      for (const k of Object.keys(brushes)) delete brushes[k];
      for (const band of root.querySelectorAll("rect.brush"))
        band.setAttribute("visibility", "hidden");
      report();
    },
  };
}
