// The pusher world's view (docs/world-views.md): the table from above, with the fingertip's and
// the object's paths over the chosen entry's primitives. MuJoCo does not run in a browser, so the
// view draws the stored outcome records only (one per primitive: where the fingertip and the
// object were when it ended), never a recomputed execution. Self-contained: it imports nothing.

const OBJECT_RADIUS = 0.05; // the model's cylinder (assets/pusher_v5.xml)
const BASE = [0, -0.6]; // the shoulder's position on the table (the model's r_shoulder_pan_link)
const VIEW = { lo: [0.2, -1.3], hi: [1.0, 0.1] }; // metres shown: the hand's low reach and more

function fixed(v) {
  return v === null || v === undefined ? "–" : Number(v).toFixed(3);
}

// The paths the records give: the fingertip after each primitive (x, y, z), and the object,
// from its start, after each primitive (a record whose object space is unreached: not moved).
export function paths(data) {
  const world = data.world || {};
  const start = [world.object_x ?? 0.7, world.object_y ?? -0.45];
  const tip = [];
  const object = [start];
  for (const row of data.outcomes || []) {
    tip.push([row[0], row[1], row[2]]);
    const moved = row[3] !== null && row[3] !== undefined;
    object.push(moved ? [row[3], row[4]] : object.length > 1 ? object[object.length - 1] : start);
  }
  return { start, tip, object };
}

export function draw(ctx, W, H, data, p, step) {
  const sx = W / (VIEW.hi[0] - VIEW.lo[0]);
  const sy = H / (VIEW.hi[1] - VIEW.lo[1]);
  const s = Math.min(sx, sy);
  // Table x to the right, y up: the robot's base at the bottom.
  const X = (x) => (x - VIEW.lo[0]) * s;
  const Y = (y) => H - (y - VIEW.lo[1]) * s;
  ctx.clearRect(0, 0, W, H);
  ctx.fillStyle = "#f1f3f5";
  ctx.fillRect(0, 0, W, H);
  ctx.fillStyle = "#868e96";
  ctx.beginPath();
  ctx.arc(X(BASE[0]), Y(BASE[1]), 0.1 * s, 0, 2 * Math.PI);
  ctx.fill();
  // The object's start, dashed.
  ctx.setLineDash([4, 3]);
  ctx.strokeStyle = "#495057";
  ctx.beginPath();
  ctx.arc(X(p.start[0]), Y(p.start[1]), OBJECT_RADIUS * s, 0, 2 * Math.PI);
  ctx.stroke();
  ctx.setLineDash([]);
  const upto = Math.min(step + 1, p.tip.length);
  // The fingertip's path: from the first record on, a dot per primitive's end.
  ctx.strokeStyle = "#1c7ed6";
  ctx.lineWidth = 2;
  ctx.beginPath();
  for (let k = 0; k < upto; k++) {
    const [x, y] = p.tip[k];
    if (k === 0) ctx.moveTo(X(x), Y(y));
    else ctx.lineTo(X(x), Y(y));
  }
  ctx.stroke();
  ctx.fillStyle = "#1c7ed6";
  for (let k = 0; k < upto; k++) {
    ctx.beginPath();
    ctx.arc(X(p.tip[k][0]), Y(p.tip[k][1]), 3, 0, 2 * Math.PI);
    ctx.fill();
  }
  // The object's path and where it is now.
  ctx.strokeStyle = "#e8590c";
  ctx.beginPath();
  for (let k = 0; k <= upto; k++) {
    const [x, y] = p.object[k];
    if (k === 0) ctx.moveTo(X(x), Y(y));
    else ctx.lineTo(X(x), Y(y));
  }
  ctx.stroke();
  const [ox, oy] = p.object[upto];
  ctx.fillStyle = "rgba(232, 89, 12, 0.6)";
  ctx.beginPath();
  ctx.arc(X(ox), Y(oy), OBJECT_RADIUS * s, 0, 2 * Math.PI);
  ctx.fill();
  // The goal asked, in the space it belongs to.
  const goal = data.goal || [];
  const name = data.space?.name;
  let g = null;
  if (name === "fingertip" || name === "object") g = [goal[0], goal[1]];
  if (name === "push" && goal[0] !== null && goal[1] !== null) {
    const from = p.object[Math.max(0, p.object.length - 2)];
    g = [from[0] + goal[0], from[1] + goal[1]];
  }
  if (g && g[0] !== null && g[1] !== null && g[0] !== undefined && g[1] !== undefined) {
    ctx.strokeStyle = "#c92a2a";
    ctx.lineWidth = 2;
    const gx = X(g[0]);
    const gy = Y(g[1]);
    ctx.beginPath();
    ctx.moveTo(gx - 6, gy - 6);
    ctx.lineTo(gx + 6, gy + 6);
    ctx.moveTo(gx + 6, gy - 6);
    ctx.lineTo(gx - 6, gy + 6);
    ctx.stroke();
  }
  ctx.fillStyle = "#212529";
  ctx.font = "12px sans-serif";
  const tip = p.tip[upto - 1] || [null, null, null];
  ctx.fillText(
    `primitive ${upto}/${p.tip.length}  fingertip (${fixed(tip[0])}, ${fixed(tip[1])}, ${fixed(tip[2])})  object (${fixed(ox)}, ${fixed(oy)})`,
    8,
    16,
  );
}

export function mount(element, data, { stepsPerSecond = 2, onDone } = {}) {
  const p = paths(data);
  const canvas = document.createElement("canvas");
  canvas.width = 480;
  canvas.height = 560;
  canvas.setAttribute("role", "img");
  canvas.setAttribute(
    "aria-label",
    "the table from above: the fingertip's path (blue) and the object's (orange) over the policy's primitives",
  );
  element.replaceChildren(canvas);
  const ctx = canvas.getContext("2d");
  const S = p.tip.length;
  const state = {
    steps: S,
    frame: 0,
    done: false,
    trajectory: p,
    outcomes: data.outcomes,
    result: data,
  };
  const reduce = window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;
  let start = null;
  let raf = null;
  function frame(ts) {
    if (start === null) start = ts;
    const s = reduce ? S - 1 : Math.min(S - 1, Math.floor(((ts - start) / 1000) * stepsPerSecond));
    draw(ctx, canvas.width, canvas.height, data, p, s);
    state.frame = s;
    if (s < S - 1) raf = requestAnimationFrame(frame);
    else {
      raf = null;
      state.done = true;
      if (onDone) onDone();
    }
  }
  raf = requestAnimationFrame(frame);
  return {
    state,
    stop() {
      if (raf) cancelAnimationFrame(raf);
    },
  };
}
