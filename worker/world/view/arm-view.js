// The arm world's dashboard view (docs/world-views.md): the run page imports this module from
// GET /plugins/worlds/arm/view.js and mounts it with a policy and the run's world settings; it
// recomputes the whole trajectory here, in the browser, and animates it. The server never
// executes a world inside a request: it sends the stored entry and the settings, and this module
// rolls the policy out exactly as worker/world/ does (docs/model.md, "The world"):
//
//   the DMP rollout          worker/world/dmp.py        (the per-step linear map, cached)
//   the kinematics           worker/world/kinematics.py (primitive after primitive)
//   the contacts             worker/world/contacts.py   (pen, drawing, joysticks, character)
//   exp, sin, cos            worker/numerics/elementary.py (fdlibm, in the same order)
//
// Every operation is an IEEE double operation in the order the Python writes it, numpy's sums
// included (pairwise, as numpy adds), so the trajectory is the one
// World(config).execute(policy, trajectory=True).trajectory.to_dict() gives
// (tests/webui/test_world_view.py compares them). The module is self-contained: it imports
// nothing, since a world's view ships in the world's own package.

// ---------------------------------------------------------------------------------------------
// exp, sin, cos: the FreeBSD msun (fdlibm) algorithms of worker/numerics/elementary.py.
// The fdlibm notice: Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved. Developed
// at SunPro, a Sun Microsystems, Inc. business. Permission to use, copy, modify, and distribute
// this software is freely granted, provided that this notice is preserved.

const bits = new DataView(new ArrayBuffer(8));

function fromWords(hi, lo) {
  bits.setUint32(0, hi);
  bits.setUint32(4, lo);
  return bits.getFloat64(0);
}

// 2 ** k for an integer k in [-1022, 1024], built from its bits (exact; 2 ** 1024 is Infinity).
function twoTo(k) {
  return k > 1023 ? Infinity : fromWords((k + 1023) << 20, 0);
}

// The exponent frexp gives: x = m * 2 ** e with 0.5 <= |m| < 1 (0 for zero).
function frexpExponent(x) {
  if (x === 0 || !Number.isFinite(x)) return 0;
  bits.setFloat64(0, x);
  const e = (bits.getUint32(0) >>> 20) & 0x7ff;
  if (e === 0) return frexpExponent(x * twoTo(54)) - 54;
  return e - 1022;
}

const O_THRESHOLD = 709.782712893384;
const U_THRESHOLD = -745.1332191019411;
const LN2_HI = 0.6931471803691238;
const LN2_LO = 1.9082149292705877e-10;
const INV_LN2 = Math.LOG2E;
const P1 = 0.16666666666666602;
const P2 = -0.0027777777777015593;
const P3 = 6.613756321437934e-5;
const P4 = -1.6533902205465252e-6;
const P5 = 4.1381367970572385e-8;
const TWO_M1000 = 9.332636185032189e-302;
const HALF_LN2 = fromWords(0x3fd62e43, 0);
const THREE_HALF_LN2 = fromWords(0x3ff0a2b2, 0);
const TWO_M28 = twoTo(-28);

const S1 = -0.16666666666666632;
const S2 = 0.00833333333332249;
const S3 = -0.0001984126982985795;
const S4 = 2.7557313707070068e-6;
const S5 = -2.5050760253406863e-8;
const S6 = 1.58969099521155e-10;
const C1 = 0.0416666666666666;
const C2 = -0.001388888888887411;
const C3 = 2.480158728947673e-5;
const C4 = -2.7557314351390663e-7;
const C5 = 2.087572321298175e-9;
const C6 = -1.1359647557788195e-11;
const INV_PIO2 = 0.6366197723675814;
const PIO2_1 = 1.5707963267341256;
const PIO2_1T = 6.077100506506192e-11;
const PIO2_2 = 6.077100506303966e-11;
const PIO2_2T = 2.0222662487959506e-21;
const PIO2_3 = 2.0222662487111665e-21;
const PIO2_3T = 8.4784276603689e-32;
const PIO4 = fromWords(0x3fe921fc, 0);

/** e ** x (fdlibm __ieee754_exp; error < 1 ulp). */
export function exp(x) {
  if (Number.isNaN(x)) return x + x;
  if (x > O_THRESHOLD) return Infinity;
  if (x < U_THRESHOLD) return 0;
  const ax = Math.abs(x);
  let k = 0;
  let hi = 0;
  let lo = 0;
  if (ax > HALF_LN2) {
    if (ax < THREE_HALF_LN2) {
      if (x >= 0) {
        hi = x - LN2_HI;
        lo = LN2_LO;
        k = 1;
      } else {
        hi = x + LN2_HI;
        lo = -LN2_LO;
        k = -1;
      }
    } else {
      k = Math.trunc(INV_LN2 * x + (x >= 0 ? 0.5 : -0.5));
      hi = x - k * LN2_HI;
      lo = k * LN2_LO;
    }
    x = hi - lo;
  } else if (ax < TWO_M28) {
    return 1 + x;
  }
  const t = x * x;
  const c = x - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
  if (k === 0) return 1 - ((x * c) / (c - 2) - x);
  const y = 1 - (lo - (x * c) / (2 - c) - hi);
  if (k >= -1021) return y * twoTo(k);
  return y * twoTo(k + 1000) * TWO_M1000;
}

function kernelSin(x, y) {
  const z = x * x;
  const w = z * z;
  const r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
  const v = z * x;
  return x - (z * (0.5 * y - v * r) - y - v * S1);
}

function kernelCos(x, y) {
  const z = x * x;
  let w = z * z;
  const r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  const hz = 0.5 * z;
  w = 1 - hz;
  return w + (1 - w - hz + (z * r - x * y));
}

/** [sin x, cos x] with one shared argument reduction (fdlibm's medium-size reduction). */
export function sincos(x) {
  if (!Number.isFinite(x)) return [NaN, NaN];
  const ax = Math.abs(x);
  if (ax < PIO4) return [kernelSin(x, 0), kernelCos(x, 0)];
  const fn = Math.floor(ax * INV_PIO2 + 0.5);
  let r = ax - fn * PIO2_1;
  let w = fn * PIO2_1T;
  let y0 = r - w;
  const j = frexpExponent(ax);
  if (j - frexpExponent(y0) > 16) {
    let t = r;
    w = fn * PIO2_2;
    r = t - w;
    w = fn * PIO2_2T - (t - r - w);
    y0 = r - w;
    if (j - frexpExponent(y0) > 49) {
      t = r;
      w = fn * PIO2_3;
      r = t - w;
      w = fn * PIO2_3T - (t - r - w);
      y0 = r - w;
    }
  }
  let y1 = r - y0 - w;
  let quadrant = Math.trunc(fn - 4 * Math.floor(fn * 0.25));
  if (x < 0) {
    y0 = -y0;
    y1 = -y1;
    quadrant = (4 - quadrant) & 3;
  }
  const s = kernelSin(y0, y1);
  const c = kernelCos(y0, y1);
  if (quadrant === 0) return [s, c];
  if (quadrant === 1) return [c, -s];
  if (quadrant === 2) return [-s, -c];
  return [-c, s];
}

// numpy's sum of a contiguous float64 array: below 8 terms in order, up to 128 in eight
// interleaved partial sums added pairwise, then the rest in order; beyond, halves recursively.
function numpySum(a, start = 0, n = a.length) {
  if (n < 8) {
    let res = 0;
    for (let i = start; i < start + n; i++) res += a[i];
    return res;
  }
  if (n <= 128) {
    const r = a.slice(start, start + 8);
    let i = 8;
    for (; i < n - (n % 8); i += 8) for (let k = 0; k < 8; k++) r[k] += a[start + i + k];
    let res = r[0] + r[1] + (r[2] + r[3]) + (r[4] + r[5] + (r[6] + r[7]));
    for (; i < n; i++) res += a[start + i];
    return res;
  }
  let n2 = Math.trunc(n / 2);
  n2 -= n2 % 8;
  return numpySum(a, start, n2) + numpySum(a, start + n2, n - n2);
}

// ---------------------------------------------------------------------------------------------
// The DMP (worker/world/dmp.py): q[t] = M[t] . (q0, g, w_0..w_{N-1}), integrated once.

function basis(world) {
  const n = world.n_basis;
  const centres = [];
  for (let i = 0; i < n; i++) centres.push(exp((-world.alpha * i) / (n - 1)));
  const widths = [];
  for (let i = 0; i < n - 1; i++) {
    const d = centres[i] - centres[i + 1];
    widths.push(1 / (d * d));
  }
  widths.push(widths[n - 2]);
  return { centres, widths };
}

/** The T x (N + 2) rollout matrix of one primitive (rows: steps; columns: q0, g, w_0..). */
export function rolloutMatrix(world) {
  const n = world.n_basis;
  const width = n + 2;
  const { centres, widths } = basis(world);
  const q = new Float64Array(width);
  q[0] = 1;
  const v = new Float64Array(width);
  const eGoal = new Float64Array(width);
  eGoal[1] = 1;
  const eStart = new Float64Array(width);
  eStart[0] = 1;
  const { K, D, tau, dt, alpha } = world;
  let s = 1;
  const out = [];
  const psi = new Float64Array(n);
  const f = new Float64Array(width);
  for (let t = 0; t < world.steps; t++) {
    for (let b = 0; b < n; b++) {
      const d = s - centres[b];
      psi[b] = exp(-widths[b] * (d * d));
    }
    const sum = numpySum(psi);
    for (let b = 0; b < n; b++) f[2 + b] = (psi[b] * s) / sum;
    for (let i = 0; i < width; i++) {
      const vdot =
        (K * (eGoal[i] - q[i]) - D * v[i] - K * (eGoal[i] - eStart[i]) * s + K * f[i]) / tau;
      v[i] = v[i] + dt * vdot;
      q[i] = q[i] + (dt * v[i]) / tau;
    }
    s = s + (dt * (-alpha * s)) / tau;
    out.push(Float64Array.from(q));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The kinematics (worker/world/kinematics.py) and the policy's shape (worker/world/policy.py).

/** Parameters of one primitive: (w_0..w_{N-1}, g) for each joint, then z. */
export function primitiveSize(world) {
  return world.n_joints * (world.n_basis + 1) + 1;
}

// The policy as rows of one primitive each; throws an Error naming the problem.
function asRows(policy, world) {
  const p = primitiveSize(world);
  const flat = Array.isArray(policy[0]) ? policy.flat() : Array.from(policy);
  if (flat.length === 0) throw new Error("policy: empty");
  if (Array.isArray(policy[0]) && policy.some((row) => row.length !== p)) {
    throw new Error(`policy: a primitive has ${p} parameters`);
  }
  if (flat.length % p) throw new Error(`policy: length ${flat.length} is not a multiple of ${p}`);
  if (!flat.every((x) => typeof x === "number" && Math.abs(x) <= 1)) {
    throw new Error("policy: values must be numbers in [-1, 1]");
  }
  const rows = [];
  for (let k = 0; k < flat.length; k += p) rows.push(flat.slice(k, k + p));
  return rows;
}

// Joint angles (n x J x T) and tips (n * T x 3), primitive after primitive from the reset pose.
function rollout(rows, world) {
  const B = world.n_basis;
  const J = world.n_joints;
  const T = world.steps;
  const L = world.link_length;
  const M = rolloutMatrix(world);
  const drive = [];
  for (let b = 0; b <= B; b++) {
    drive.push(M.map((m) => (b < B ? m[2 + b] * world.weight_scale : m[1] * world.goal_scale)));
  }
  const fromStart = M.map((m) => m[0]);
  const q0 = Array.from(world.reset_angles);
  const angles = [];
  const tips = [];
  for (const row of rows) {
    const zCmd = row[row.length - 1];
    const z = Math.max(world.floor, zCmd);
    const prim = [];
    for (let j = 0; j < J; j++) {
      const base = j * (B + 1);
      const joint = new Float64Array(T);
      for (let t = 0; t < T; t++) {
        let acc = fromStart[t] * q0[j];
        for (let b = 0; b <= B; b++) acc += row[base + b] * drive[b][t];
        joint[t] = acc;
      }
      prim.push(joint);
    }
    for (let j = 0; j < J; j++) q0[j] = prim[j][T - 1];
    for (let t = 0; t < T; t++) {
      let phi = 0;
      let xs = 0;
      let ys = 0;
      for (let j = 0; j < J; j++) {
        phi += prim[j][t];
        const [sinPhi, cosPhi] = sincos(phi);
        xs += cosPhi;
        ys += sinPhi;
      }
      tips.push([L * xs, L * ys, z]);
    }
    angles.push(prim);
  }
  return { angles, tips };
}

/** Where the tip starts: the reset pose at max(reset_height, floor). */
export function resetTip(world) {
  let phi = 0;
  const sines = [];
  const cosines = [];
  for (const a of world.reset_angles) {
    phi += a;
    const [s, c] = sincos(phi);
    sines.push(s);
    cosines.push(c);
  }
  const L = world.link_length;
  const z = Math.max(world.floor, world.reset_height);
  return [L * numpySum(cosines), L * numpySum(sines), z];
}

// ---------------------------------------------------------------------------------------------
// The contacts (worker/world/contacts.py: _walk), step by step, in the model's order.

const EMPTY = 0.0;
const PEN = 1.0;
const HAND_NAMES = ["empty", "pen", "joystick 1", "joystick 2"];
// Where each space starts in an outcome record, and its width (worker/world/spaces.py).
const SPACE_OFFSETS = [0, 3, 6, 10, 13, 16];
const SPACE_DIMS = [3, 3, 4, 3, 3, 2];
const TOTAL_DIM = 18.0;

function inCube(x, y, z, c, half) {
  return Math.abs(x - c[0]) <= half && Math.abs(y - c[1]) <= half && Math.abs(z - c[2]) <= half;
}

function inBall(x, y, z, p, r2) {
  const dx = x - p[0];
  const dy = y - p[1];
  const dz = z - p[2];
  return dx * dx + dy * dy + dz * dz <= r2;
}

function walk(tips, rows, world) {
  const T = world.steps;
  const n = rows.length;
  const centres = [world.joystick1_centre, world.joystick2_centre];
  const half = world.joystick_half_side;
  const r2 = world.grab_radius * world.grab_radius;
  const floor = world.floor;
  const out = {
    hand: [],
    pen: [],
    functional: [],
    line: [],
    drawing: [],
    handles: [[], []],
    character: [],
    outcomes: [],
  };
  const pen = Array.from(world.pen_rest);
  const handle = [
    [0, 0, 0],
    [0, 0, 0],
  ];
  let hand = EMPTY;
  let functional = true;
  let heldEver = false;
  const everMoved = [false, false];
  const line = [NaN, NaN, NaN, NaN];
  let hasLine = false;
  let inProgress = false;
  const char = [0, 0];
  let charMoved = false;
  let [px, py, pz] = resetTip(world);
  for (let k = 0; k < n; k++) {
    const zCmd = rows[k][rows[k].length - 1];
    const pressing = Math.max(floor - zCmd, 0);
    const atFloor = zCmd <= floor;
    const moved = [false, false];
    for (let t = 0; t < T; t++) {
      const [x, y, z] = tips[k * T + t];
      // 1. Grab or release, by what the hand holds at the start of the step.
      if (hand === EMPTY) {
        if (functional && inBall(x, y, z, pen, r2) && !inBall(px, py, pz, pen, r2)) {
          hand = PEN;
          heldEver = true;
        } else if (inCube(x, y, z, centres[0], half) && !inCube(px, py, pz, centres[0], half)) {
          hand = 2;
        } else if (inCube(x, y, z, centres[1], half) && !inCube(px, py, pz, centres[1], half)) {
          hand = 3;
        }
      } else if (hand === PEN) {
        for (let j = 0; j < 2; j++) {
          if (inCube(x, y, z, centres[j], half) && !inCube(px, py, pz, centres[j], half)) {
            hand = EMPTY;
            pen[2] = floor; // dropped to the floor below where it was
            break;
          }
        }
      } else {
        const j = hand - 2;
        const leaves = !inCube(x, y, z, centres[j], half);
        const touchesPen = functional && inBall(x, y, z, pen, r2) && !inBall(px, py, pz, pen, r2);
        if (leaves || touchesPen) hand = EMPTY; // the handle stays; the pen is not grabbed
      }
      // 2. Effects.
      let drew = false;
      if (hand === PEN) {
        if (pressing > world.break_press) {
          functional = false;
          pen[2] = floor;
          hand = EMPTY;
        } else {
          pen[0] = x;
          pen[1] = y;
          pen[2] = z;
          if (atFloor) {
            if (!inProgress) {
              line[0] = x;
              line[1] = y;
            }
            line[2] = x;
            line[3] = y;
            inProgress = true;
            hasLine = true;
            drew = true;
          }
        }
      } else if (hand >= 2) {
        const j = hand - 2;
        const c = centres[j];
        handle[j] = [(x - c[0]) / half, (y - c[1]) / half, (z - c[2]) / half];
        moved[j] = true;
        everMoved[j] = true;
      }
      if (!drew) inProgress = false;
      out.hand.push(hand);
      out.pen.push(Array.from(pen));
      out.functional.push(functional);
      out.line.push(hasLine ? Array.from(line) : null);
      out.drawing.push(drew);
      out.handles[0].push(Array.from(handle[0]));
      out.handles[1].push(Array.from(handle[1]));
      px = x;
      py = y;
      pz = z;
    }
    // 3. End of the primitive: the character, then the record.
    if (moved[0]) {
      char[0] = handle[0][0];
      charMoved = true;
    }
    if (moved[1]) {
      char[1] = handle[1][1];
      charMoved = true;
    }
    out.character.push(Array.from(char));
    const record = new Array(TOTAL_DIM).fill(null);
    const put = (space, values) => {
      values.forEach((v, i) => {
        record[SPACE_OFFSETS[space] + i] = v;
      });
    };
    put(0, tips[k * T + T - 1]);
    if (heldEver && functional) put(1, pen);
    if (hasLine && functional) put(2, line);
    if (everMoved[0]) put(3, handle[0]);
    if (everMoved[1]) put(4, handle[1]);
    if (charMoved) put(5, char);
    out.outcomes.push(onlyFiniteReached(record));
  }
  return out;
}

// A space whose outcome is not finite was not reached (worker/world/world.py).
function onlyFiniteReached(record) {
  SPACE_OFFSETS.forEach((o, i) => {
    const part = record.slice(o, o + SPACE_DIMS[i]);
    if (part.some((v) => v !== null && !Number.isFinite(v)))
      part.forEach((_, c) => {
        record[o + c] = null;
      });
  });
  return record;
}

/**
 * Execute a policy in the arm world the run's settings describe.
 *
 * policy: n rows of primitiveSize(world) numbers in [-1, 1] (or the rows concatenated);
 * world: the run's world settings (WorldConfig's fields, as settings.world.model_dump() gives).
 * Returns {trajectory, outcomes}: the trajectory in Trajectory.to_dict()'s layout (every step
 * of every primitive) and the n outcome records (18 numbers, null where a space is unreached).
 */
export function execute(policy, world) {
  const rows = asRows(policy, world);
  const T = world.steps;
  const { angles, tips } = rollout(rows, world);
  const c = walk(tips, rows, world);
  const flatAngles = [];
  const character = [];
  angles.forEach((prim, k) => {
    const before = k > 0 ? c.character[k - 1] : [0, 0];
    for (let t = 0; t < T; t++) {
      flatAngles.push(prim.map((joint) => joint[t]));
      character.push(Array.from(t === T - 1 ? c.character[k] : before));
    }
  });
  const trajectory = {
    steps_per_primitive: T,
    angles: flatAngles,
    tip: tips,
    hand: c.hand,
    pen: c.pen,
    pen_functional: c.functional,
    drawing: c.drawing,
    line: c.line,
    joystick1: c.handles[0],
    joystick2: c.handles[1],
    character,
  };
  return { trajectory, outcomes: c.outcomes };
}

/** The trajectory alone (Trajectory.to_dict()'s layout). */
export function trajectory(policy, world) {
  return execute(policy, world).trajectory;
}

// ---------------------------------------------------------------------------------------------
// Drawing: a top view (x, y) and a side view (x, z), with the pen, the lines it draws, both
// joysticks and the video-game character's screen.

function cumsum(a) {
  let s = 0;
  return a.map((v) => {
    s += v;
    return s;
  });
}

/** Draw step s of trajectory t for the view's data d on a 2-D context of size W x H. */
export function draw(ctx, W, H, d, t, s) {
  const w = d.world;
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
  const [fx0, fy] = toSide(-1, w.floor);
  const [fx1] = toSide(1, w.floor);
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
  [w.joystick1_centre, w.joystick2_centre].forEach((c, j) => {
    const h = (j === 0 ? t.joystick1 : t.joystick2)[s];
    const [ax, ay] = toTop(c[0] - hs, c[1] + hs);
    const [bx, by] = toTop(c[0] + hs, c[1] - hs);
    ctx.strokeStyle = "#862e9c";
    ctx.setLineDash([3, 3]);
    ctx.strokeRect(ax, ay, bx - ax, by - ay);
    const [sx0, sy0] = toSide(c[0] - hs, c[2] + hs);
    const [sx1, sy1] = toSide(c[0] + hs, c[2] - hs);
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
    const [ax, ay] = toTop(line[0], line[1]);
    const [bx, by] = toTop(line[2], line[3]);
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
  let px = 0;
  let py = 0;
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
  const [b0x, b0y] = toSide(0, w.floor);
  const [b1x, b1y] = toSide(0, z);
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
  const sp = d.space.name;
  const goal = d.goal;
  if (["Omega0", "Omega1"].includes(sp) && goal[0] !== null && goal[1] !== null) {
    const [gx, gy] = toTop(goal[0], goal[1]);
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
    const cx = scr.x + ((ch[0] + 1) / 2) * scr.size;
    const cy = scr.y + (1 - (ch[1] + 1) / 2) * scr.size;
    ctx.fillStyle = "#f0a000";
    ctx.beginPath();
    ctx.arc(cx, cy, 4, 0, 2 * Math.PI);
    ctx.fill();
    if (sp === "Omega5" && goal[0] !== null && goal[1] !== null) {
      const gx = scr.x + ((goal[0] + 1) / 2) * scr.size;
      const gy = scr.y + (1 - (goal[1] + 1) / 2) * scr.size;
      ctx.strokeStyle = "#ff6b9a";
      ctx.beginPath();
      ctx.arc(gx, gy, 6, 0, 2 * Math.PI);
      ctx.stroke();
    }
  }
  const T = t.steps_per_primitive;
  ctx.fillStyle = "#1d2330";
  const primitive = `primitive ${Math.floor(s / T) + 1} of ${t.tip.length / T}`;
  const hand = `hand: ${HAND_NAMES[t.hand[s]] || t.hand[s]}`;
  ctx.fillText(`step ${s + 1} / ${t.tip.length} · ${primitive} · ${hand}`, pad, H - 8);
}

/**
 * The view's entry point: draw the arm executing data.policy inside element (its children are
 * replaced by the view's canvas), at stepsPerSecond, then call onDone.
 *
 * data: {policy, world, outcomes, space, goal} (the reach answer: its other fields are kept);
 * returns {state, stop()} where state is {steps, frame, done, trajectory, outcomes, result}
 * (result: data), updated as the animation runs.
 */
export function mount(element, data, { stepsPerSecond = 100, onDone } = {}) {
  const { trajectory: t, outcomes } = execute(data.policy, data.world);
  const canvas = document.createElement("canvas");
  canvas.width = 640;
  canvas.height = 330;
  canvas.setAttribute("role", "img");
  canvas.setAttribute("aria-label", "the arm executing the chosen policy: top view and side view");
  element.replaceChildren(canvas);
  const ctx = canvas.getContext("2d");
  const S = t.tip.length;
  const state = { steps: S, frame: 0, done: false, trajectory: t, outcomes, result: data };
  const reduce = window.matchMedia?.("(prefers-reduced-motion: reduce)").matches;
  let start = null;
  let raf = null;
  function frame(ts) {
    if (start === null) start = ts;
    const s = reduce ? S - 1 : Math.min(S - 1, Math.floor(((ts - start) / 1000) * stepsPerSecond));
    draw(ctx, canvas.width, canvas.height, data, t, s);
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
