// The arm executing a policy, step by step: a top view (x, y) and a side view (x, z), with the
// pen, the lines it draws, both joysticks and the video-game character's screen.
import { hook } from "./hooks.js";

const HAND = ["empty", "pen", "joystick 1", "joystick 2"];

function cumsum(a) {
  let s = 0;
  return a.map((v) => (s += v));
}

export function draw(ctx, W, H, r, s) {
  const t = r.trajectory,
    w = r.world;
  const L = w.link_length;
  ctx.clearRect(0, 0, W, H);
  ctx.font = "12px system-ui, sans-serif";
  const pad = 24;
  const view = Math.min((W - 3 * pad) / 2.35, H - 2 * pad - 14);
  // Top view occupies [pad, pad + view]; side view next to it; screen in the corner.
  const top = { x: pad, y: pad + 14, size: view };
  const side = { x: pad * 2 + view, y: pad + 14, size: view };
  const toTop = (x, y) => [top.x + ((x + 1) / 2) * top.size, top.y + (1 - (y + 1) / 2) * top.size];
  const toSide = (x, z) => [
    side.x + ((x + 1) / 2) * side.size,
    side.y + (1 - (z + 1) / 2) * side.size,
  ];

  for (const [box, title] of [
    [top, "top view (x, y)"],
    [side, "side view (x, z)"],
  ]) {
    ctx.fillStyle = "#fff";
    ctx.fillRect(box.x, box.y, box.size, box.size);
    ctx.strokeStyle = "#c9d1dd";
    ctx.strokeRect(box.x, box.y, box.size, box.size);
    ctx.fillStyle = "#5b6475";
    ctx.fillText(title, box.x, box.y - 6);
  }
  // Floor in the side view.
  const [fx0, fy] = toSide(-1, w.floor),
    [fx1] = toSide(1, w.floor);
  ctx.fillStyle = "#eef0f4";
  ctx.fillRect(fx0, fy, fx1 - fx0, side.y + side.size - fy);
  ctx.strokeStyle = "#8a94a6";
  ctx.beginPath();
  ctx.moveTo(fx0, fy);
  ctx.lineTo(fx1, fy);
  ctx.stroke();
  ctx.fillStyle = "#5b6475";
  ctx.fillText("floor", fx0 + 4, fy + 13);

  // Joysticks: cubes with their handles.
  const hs = w.joystick_half_side;
  w.joystick_centres.forEach((c, j) => {
    const h = (j === 0 ? t.joystick1 : t.joystick2)[s];
    const [ax, ay] = toTop(c[0] - hs, c[1] + hs),
      [bx, by] = toTop(c[0] + hs, c[1] - hs);
    ctx.strokeStyle = "#862e9c";
    ctx.setLineDash([3, 3]);
    ctx.strokeRect(ax, ay, bx - ax, by - ay);
    const [sx0, sy0] = toSide(c[0] - hs, c[2] + hs),
      [sx1, sy1] = toSide(c[0] + hs, c[2] - hs);
    ctx.strokeRect(sx0, sy0, sx1 - sx0, sy1 - sy0);
    ctx.setLineDash([]);
    const [px, py] = toTop(c[0] + h[0] * hs, c[1] + h[1] * hs);
    const [bx0, by0] = toTop(c[0], c[1]);
    ctx.strokeStyle = "#862e9c";
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.moveTo(bx0, by0);
    ctx.lineTo(px, py);
    ctx.stroke();
    ctx.lineWidth = 1;
    ctx.fillStyle = "#862e9c";
    ctx.beginPath();
    ctx.arc(px, py, 4, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillText(`joystick ${j + 1}`, ax, by + 13);
  });

  // Drawing: the pen's trail at the steps that drew, and the latest line.
  ctx.strokeStyle = "#2b8a3e";
  ctx.lineWidth = 2;
  ctx.beginPath();
  let drawing = false;
  for (let i = 0; i <= s; i++) {
    if (t.drawing[i]) {
      const [x, y] = toTop(t.tip[i][0], t.tip[i][1]);
      if (drawing) ctx.lineTo(x, y);
      else ctx.moveTo(x, y);
      drawing = true;
    } else drawing = false;
  }
  ctx.stroke();
  const line = t.line[s];
  if (line) {
    const [ax, ay] = toTop(line[0], line[1]),
      [bx, by] = toTop(line[2], line[3]);
    ctx.strokeStyle = "#2b8a3e";
    ctx.lineWidth = 1;
    ctx.setLineDash([4, 3]);
    ctx.beginPath();
    ctx.moveTo(ax, ay);
    ctx.lineTo(bx, by);
    ctx.stroke();
    ctx.setLineDash([]);
  }

  // Tip trail.
  ctx.strokeStyle = "rgba(31,95,191,0.3)";
  ctx.lineWidth = 1;
  ctx.beginPath();
  for (let i = 0; i <= s; i++) {
    const [x, y] = toTop(t.tip[i][0], t.tip[i][1]);
    if (i === 0) ctx.moveTo(x, y);
    else ctx.lineTo(x, y);
  }
  ctx.stroke();

  // The arm in both views.
  const phi = cumsum(t.angles[s]);
  const z = t.tip[s][2];
  let px = 0,
    py = 0;
  const joints = [[0, 0]];
  for (const a of phi) {
    px += L * Math.cos(a);
    py += L * Math.sin(a);
    joints.push([px, py]);
  }
  ctx.strokeStyle = "#18233a";
  ctx.lineWidth = 4;
  ctx.lineCap = "round";
  ctx.beginPath();
  joints.forEach(([x, y], i) => {
    const [X, Y] = toTop(x, y);
    if (i) ctx.lineTo(X, Y);
    else ctx.moveTo(X, Y);
  });
  ctx.stroke();
  ctx.beginPath();
  joints.forEach(([x], i) => {
    const [X, Y] = toSide(x, z);
    if (i) ctx.lineTo(X, Y);
    else ctx.moveTo(X, Y);
  });
  ctx.stroke();
  const [b0x, b0y] = toSide(0, w.floor),
    [b1x, b1y] = toSide(0, z);
  ctx.lineWidth = 6;
  ctx.strokeStyle = "#8a94a6";
  ctx.beginPath();
  ctx.moveTo(b0x, b0y);
  ctx.lineTo(b1x, b1y);
  ctx.stroke();
  ctx.lineWidth = 1;
  ctx.lineCap = "butt";
  ctx.fillStyle = "#18233a";
  for (const [x, y] of joints) {
    const [X, Y] = toTop(x, y);
    ctx.beginPath();
    ctx.arc(X, Y, 3, 0, 2 * Math.PI);
    ctx.fill();
  }

  // The pen (broken pens in grey).
  const pen = t.pen[s];
  ctx.fillStyle = t.pen_functional[s] ? "#d9480f" : "#adb5bd";
  for (const [X, Y] of [toTop(pen[0], pen[1]), toSide(pen[0], pen[2])]) {
    ctx.beginPath();
    ctx.arc(X, Y, 5, 0, 2 * Math.PI);
    ctx.fill();
  }

  // The goal (its first two components, for spaces drawn in x, y).
  const sp = r.space.name;
  if (["Omega0", "Omega1"].includes(sp) && r.goal[0] !== null && r.goal[1] !== null) {
    const [gx, gy] = toTop(r.goal[0], r.goal[1]);
    ctx.strokeStyle = "#c2255c";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(gx - 7, gy);
    ctx.lineTo(gx + 7, gy);
    ctx.moveTo(gx, gy - 7);
    ctx.lineTo(gx, gy + 7);
    ctx.stroke();
    ctx.lineWidth = 1;
  }

  // The character's screen.
  const scr = {
    x: side.x + side.size + pad / 2,
    y: top.y,
    size: Math.min(W - side.x - side.size - pad, view * 0.32),
  };
  if (scr.size > 30) {
    ctx.fillStyle = "#18233a";
    ctx.fillRect(scr.x, scr.y, scr.size, scr.size);
    ctx.fillStyle = "#5b6475";
    ctx.fillText("screen", scr.x, scr.y - 6);
    const ch = t.character[s];
    const cx = scr.x + ((ch[0] + 1) / 2) * scr.size,
      cy = scr.y + (1 - (ch[1] + 1) / 2) * scr.size;
    ctx.fillStyle = "#f0a000";
    ctx.beginPath();
    ctx.arc(cx, cy, 4, 0, 2 * Math.PI);
    ctx.fill();
    if (sp === "Omega5" && r.goal[0] !== null && r.goal[1] !== null) {
      const gx = scr.x + ((r.goal[0] + 1) / 2) * scr.size,
        gy = scr.y + (1 - (r.goal[1] + 1) / 2) * scr.size;
      ctx.strokeStyle = "#ff6b9a";
      ctx.beginPath();
      ctx.arc(gx, gy, 6, 0, 2 * Math.PI);
      ctx.stroke();
    }
  }
  const T = t.steps_per_primitive;
  ctx.fillStyle = "#1d2330";
  const primitive = `primitive ${Math.floor(s / T) + 1} of ${t.tip.length / T}`;
  const hand = `hand: ${HAND[t.hand[s]] || t.hand[s]}`;
  ctx.fillText(`step ${s + 1} / ${t.tip.length} · ${primitive} · ${hand}`, pad, H - 8);
}

// Animate result (the /reach answer) on canvas at stepsPerSecond; returns a controller.
export function play(canvas, result, { stepsPerSecond = 100, onDone } = {}) {
  const ctx = canvas.getContext("2d");
  const S = result.trajectory.tip.length;
  const state = { steps: S, frame: 0, done: false, result };
  hook.arm = state;
  const reduce = window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;
  let start = null;
  let raf = null;
  function frame(ts) {
    if (start === null) start = ts;
    const s = reduce ? S - 1 : Math.min(S - 1, Math.floor(((ts - start) / 1000) * stepsPerSecond));
    draw(ctx, canvas.width, canvas.height, result, s);
    state.frame = s;
    if (s < S - 1) raf = requestAnimationFrame(frame);
    else {
      state.done = true;
      if (onDone) onDone();
    }
  }
  raf = requestAnimationFrame(frame);
  return {
    stop() {
      if (raf) cancelAnimationFrame(raf);
    },
    state,
  };
}
