// Run page: its curves, its choices over time, its outcomes with the interest regions, its
// policy sizes, and the world reaching a clicked goal: the world's own view (a module served
// from its package, docs/world-views.md) replays the chosen entry's policy in the browser.

import { barChart, empty, lineChart, scatterChart, stackedChart } from "./charts.js";
import { GLOBAL_COLOUR, NO_GOAL_COLOUR, PALETTE, STRATEGY_COLOURS } from "./colours.js";
import {
  api,
  context,
  count,
  duration,
  el,
  fillSettings,
  fmt,
  friendlyError,
  keySettings,
  phaseText,
  plural,
  poll,
  pollMs,
  runDuration,
  showBanner,
  spaceLabel,
} from "./common.js";
import { hook } from "./hooks.js";
import { RUN_QUESTIONS } from "./labels.js";

const root = document.getElementById("run");
const id = Number(root.dataset.runId);
const spaces = Object.fromEntries(context.spaces.map((s) => [s.name, s]));
const spaceSel = document.getElementById("scatter-space");
const xSel = document.getElementById("scatter-x");
const ySel = document.getElementById("scatter-y");
const reachForm = document.getElementById("reach-form");
const reachInputs = document.getElementById("reach-inputs");
const reachError = document.getElementById("reach-error");
const reachResult = document.getElementById("reach-result");
const worldView = document.getElementById("world-view");
const replay = document.getElementById("replay");
let run = null;
let regions = {};
let lastReach = null;
let player = null;
const views = {};
let loaded = { records: -1, finished: false, curvePoints: -1, curvesRunning: null };
let finalGlobal = null;
const FINISHED = ["succeeded", "failed", "cancelled"];
let restart = () => {};
function fact(label, value) {
  return el("div", {}, el("dt", {}, label), el("dd", {}, value));
}

function drawFacts(r, exp) {
  document.getElementById("run-title").textContent = `${r.algorithm}, seed ${r.seed}`;
  document.title = `Run ${r.id}: ${r.algorithm} · impb-lab`;
  const link = document.getElementById("exp-link");
  if (r.experiment_id) {
    link.href = `/experiments/${r.experiment_id}`;
    link.hidden = false;
  }
  const p = r.progress;
  document
    .getElementById("run-facts")
    .replaceChildren(
      fact("status", el("span", { class: `status ${r.status}` }, r.status)),
      fact("experiment", exp ? exp.name : r.experiment_id ? `#${r.experiment_id}` : "–"),
      fact("worker", r.worker || "–"),
      fact("duration", duration(r.seconds ?? runDuration(r))),
      fact("attempts", `${r.attempts} of ${r.max_attempts}`),
      fact("records stored", count(r.records)),
      fact(
        "global error",
        el("span", { id: "run-global-error" }, fmt(p.global_error ?? finalGlobal)),
      ),
      fact("version", r.worker_version || r.package_version),
      fact("plugins", pluginsText(r.plugins)),
    );
  drawKeySettings(r, exp);
  drawPlatform(r.platform);
  const bar = document.getElementById("run-progress");
  bar.max = p.iterations;
  bar.value = p.iteration;
  const parts = [`${count(p.iteration)} / ${count(p.iterations)} iterations`];
  if (p.phase) parts.push(phaseText(p.phase));
  if (r.status === "running" && p.rate) parts.push(`${fmt(p.rate)} it/s`);
  if (r.status === "running" && p.eta_seconds !== null && p.eta_seconds !== undefined)
    parts.push(`about ${duration(p.eta_seconds)} left`);
  if (r.status !== "running" && r.status !== "queued") parts.push(r.status);
  const text = document.getElementById("run-progress-text");
  text.textContent = parts.join(" · ");
  root.dataset.status = r.status;
  root.dataset.phase = p.phase || "";
  drawNote("run-waiting", r.waiting_reason ? `Waiting: ${r.waiting_reason}.` : "");
  drawNote("run-resume-note", r.resume_note ? `Not resumed: ${r.resume_note}.` : "");
  fillSettings(document.querySelector("#settings-table tbody"), r.settings);
  drawFailure(r);
  drawActions(r);
}

// Its world and learner with the versions it runs (only a worker with both claims it).
function pluginsText(plugins) {
  if (!plugins?.world || !plugins?.learner) return "–";
  const { world, learner } = plugins;
  return `world ${world.name} ${world.version} · learner ${learner.name} ${learner.version}`;
}

// A one-line note under the progress bar (why a queued run waits, why an attempt did not
// resume); hidden when there is nothing to say.
function drawNote(id, text) {
  const note = document.getElementById(id);
  note.textContent = text;
  note.hidden = !text;
}

// Its algorithm, seed, iterations and every setting its experiment's grid varied: two cells'
// runs are told apart at a glance, without opening "Every setting".
function drawKeySettings(r, exp) {
  const grid = exp?.grid || Object.fromEntries(Object.keys(r.cell || {}).map((k) => [k, []]));
  document
    .getElementById("run-key-settings")
    .replaceChildren(
      ...keySettings(r, grid).map(([k, v, note]) =>
        el(
          "div",
          { dataset: { path: k }, class: note ? "muted" : null },
          el("dt", {}, k),
          el("dd", {}, v, note ? el("span", { class: "hint" }, ` (${note})`) : ""),
        ),
      ),
    );
}

// What the run ran on (sent by its worker at completion), to trace a difference between runs.
function drawPlatform(pf) {
  const box = document.getElementById("ran-on");
  box.hidden = !pf;
  if (!pf) return;
  const v = (x) => x || "–";
  document
    .getElementById("ran-on-facts")
    .replaceChildren(
      fact("CPU", v(pf.cpu)),
      fact("SIMD", v(pf.cpu_flags)),
      fact("OpenBLAS", v(pf.openblas)),
      fact("numpy", `${v(pf.numpy)}${pf.numpy_simd ? ` (${pf.numpy_simd})` : ""}`),
      fact("numba", `${v(pf.numba)} (${v(pf.numba_cpu)})`),
      fact("Python", v(pf.python)),
      fact("impb-lab", v(pf.package)),
      fact("platform", v(pf.platform)),
    );
}

// What a kind of failure means (the template's #failure-kinds holds one paragraph per kind).
function kindText(kind) {
  const p = kind
    ? document.querySelector(`#failure-kinds [data-kind="${CSS.escape(kind)}"]`)
    : null;
  return p ? p.textContent : "";
}

function drawFailure(r) {
  const box = document.getElementById("failure-box");
  box.hidden = r.status !== "failed";
  if (box.hidden) return;
  document.getElementById("failure-summary").textContent =
    r.error_summary || "The worker gave no reason.";
  document.getElementById("failure-kind").textContent = kindText(r.failure_kind);
  box.dataset.kind = r.failure_kind || "";
  document.getElementById("failure-traceback").textContent = r.error || "";
  document.getElementById("failure-details").hidden =
    !r.error || r.error.trim() === (r.error_summary || "").trim();
}

function drawActions(r) {
  const cancel = document.getElementById("run-cancel");
  const requeue = document.getElementById("run-requeue");
  cancel.hidden = !["queued", "running"].includes(r.status);
  requeue.hidden = !["failed", "cancelled"].includes(r.status) || r.failure_kind === "settings";
}

async function act(action, question) {
  if (!window.confirm(question)) return;
  try {
    await api(`/api/runs/${id}/${action}`, { method: "POST" });
    loaded = { records: -1, finished: false, curvePoints: -1, curvesRunning: null };
    restart();
  } catch (e) {
    showBanner(
      `Could not ${action === "requeue" ? "re-queue" : action} run ${id}: ${e.message}`,
      true,
    );
  }
}

async function drawLog(force) {
  const details = document.getElementById("log-details");
  if (!force && !details.open) return;
  const pre = document.getElementById("run-log");
  const info = document.getElementById("log-info");
  let g;
  try {
    g = await api(`/api/runs/${id}/log`);
  } catch (e) {
    if (e.status === 404) {
      pre.textContent = "";
      info.textContent = "(none yet: the worker sends it as the run goes)";
      return;
    }
    throw e;
  }
  const atEnd = pre.scrollTop + pre.clientHeight >= pre.scrollHeight - 4;
  pre.textContent = g.text;
  if (atEnd) pre.scrollTop = pre.scrollHeight;
  const lines = g.text ? g.text.trimEnd().split("\n").length : 0;
  info.textContent =
    `(${plural(lines, "line")}` +
    (g.dropped_bytes
      ? `; the first ${count(g.dropped_bytes)} bytes were dropped to keep the size bound)`
      : ")");
}

// The curves so far: drawn again whenever a point arrives, dashed while the run runs.
async function drawCurves() {
  const node = document.getElementById("chart-curves");
  const running = !run || !FINISHED.includes(run.status);
  let c;
  try {
    c = await api(`/api/runs/${id}/curves`);
  } catch (e) {
    if (e.status === 404) {
      empty(
        "run-curves",
        node,
        running
          ? "The curves appear here as the run evaluates them (at iteration 0, then on the " +
              "evaluation schedule)."
          : "This run stored no curves.",
      );
      return;
    }
    throw e;
  }
  if (c.skipped) {
    empty("run-curves", node, `The stored curves are not shown: ${c.skipped}`);
    return;
  }
  if (c.iterations.length === loaded.curvePoints && running === loaded.curvesRunning) return;
  loaded.curvePoints = c.iterations.length;
  loaded.curvesRunning = running;
  finalGlobal = c.global.length ? c.global[c.global.length - 1] : null;
  const ge = document.getElementById("run-global-error");
  if (ge && finalGlobal !== null) ge.textContent = fmt(finalGlobal);
  const lines = Object.entries(c.spaces).map(([name, values], i) => ({
    label: spaceLabel(name),
    values,
    colour: PALETTE[i % PALETTE.length],
    running,
  }));
  lines.push({ label: "global", values: c.global, colour: GLOBAL_COLOUR, running });
  const cap = run?.settings?.evaluation?.unreached_error ?? context.unreached_error;
  lineChart("run-curves", node, {
    x: c.iterations,
    lines,
    xLabel: "iteration (episodes)",
    yLabel: "error (raw units)",
    height: 300,
    logX: true,
    clip: cap !== undefined ? [0, cap] : undefined,
  });
  node.dataset.points = String(c.iterations.length);
  node.dataset.running = String(running);
}

function windowError(text) {
  const box = document.getElementById("choices-error");
  const input = document.getElementById("choices-window");
  box.textContent = text || "";
  box.hidden = !text;
  if (text) input.setAttribute("aria-invalid", "true");
  else input.removeAttribute("aria-invalid");
}

let windowChosen = false; // by the reader; else about 25 windows over what is stored so far

async function drawChoices() {
  const input = document.getElementById("choices-window");
  if (!windowChosen && run && run.records > 0)
    input.value = String(Math.max(1, Math.ceil(run.records / 25)));
  const w = input.value.trim();
  if (w && !(/^\d+$/.test(w) && Number(w) >= 1 && Number(w) <= 1000000)) {
    windowError("Window: give a whole number of iterations from 1 to 1,000,000.");
    return;
  }
  const q = w ? `?window=${encodeURIComponent(w)}` : "";
  const goalsNode = document.getElementById("chart-goals");
  const stratNode = document.getElementById("chart-strategies");
  let c;
  try {
    c = await api(`/api/runs/${id}/choices${q}`);
  } catch (e) {
    if (e.status === 404) {
      empty("run-goals", goalsNode, "No episode stored yet.");
      empty("run-strategies", stratNode, "No episode stored yet.");
      return;
    }
    if (e.status === 422) {
      windowError(`Window: ${friendlyError(e)}`);
      return;
    }
    throw e;
  }
  windowError("");
  if (!w) document.getElementById("choices-window").value = c.window;
  const xLabel = `iteration (window start; ${c.window} per window)`;
  const gl = Object.entries(c.spaces).map(([n, v], i) => ({
    label: n === "none" ? "no goal" : spaceLabel(n),
    values: v,
    colour: n === "none" ? NO_GOAL_COLOUR : PALETTE[i % PALETTE.length],
  }));
  stackedChart("run-goals", goalsNode, {
    x: c.starts,
    layers: gl,
    xLabel,
    yLabel: "share of iterations",
  });
  const sl = Object.entries(c.strategies).map(([n, v], i) => ({
    label: n,
    values: v,
    colour: STRATEGY_COLOURS[i],
  }));
  stackedChart("run-strategies", stratNode, {
    x: c.starts,
    layers: sl,
    xLabel,
    yLabel: "share of iterations",
  });
}

function fillComponentSelects() {
  const sp = spaces[spaceSel.value];
  const opts = () => sp.components.map((c, i) => el("option", { value: String(i) }, c));
  xSel.replaceChildren(...opts());
  ySel.replaceChildren(...opts());
  xSel.value = "0";
  ySel.value = String(Math.min(1, sp.dim - 1));
  document.getElementById("reach-space-name").textContent = `${sp.name} (${sp.label})`;
  reachInputs.replaceChildren(
    ...sp.components.map((c, i) =>
      el(
        "label",
        {},
        c,
        el("input", {
          name: `g${i}`,
          inputmode: "decimal",
          "aria-label": `goal ${c}`,
          placeholder: "any",
        }),
      ),
    ),
  );
}

async function drawScatter() {
  const sp = spaces[spaceSel.value];
  const x = Number(xSel.value),
    y = Number(ySel.value);
  const node = document.getElementById("chart-scatter");
  const info = document.getElementById("scatter-info");
  let s;
  try {
    s = await api(`/api/runs/${id}/scatter?space=${sp.name}&x=${x}&y=${y}`);
  } catch (e) {
    if (e.status === 404) {
      empty("run-scatter", node, "No episode stored yet.");
      info.textContent = "";
      return;
    }
    throw e;
  }
  info.textContent = `${s.shown} of ${s.total} outcomes shown`;
  const rects = (regions[sp.name] || []).map((r) => ({
    x0: r.lo[x],
    x1: r.hi[x],
    y0: r.lo[y],
    y1: r.hi[y],
    interest: Math.max(r.interest.policy || 0, r.interest.procedure || 0),
    points: r.points,
  }));
  const u = scatterChart("run-scatter", node, {
    xs: s.points.x,
    ys: s.points.y,
    xLabel: `${sp.name} ${sp.components[x]} (world units)`,
    yLabel: `${sp.name} ${sp.components[y]} (world units)`,
    xRange: [sp.lo[x], sp.hi[x]],
    yRange: [sp.lo[y], sp.hi[y]],
    rects,
    onPick: (gx, gy) => {
      for (const inp of reachInputs.querySelectorAll("input")) inp.value = "";
      reachForm.elements[`g${x}`].value = String(Math.round(gx * 1000) / 1000);
      reachForm.elements[`g${y}`].value = String(Math.round(gy * 1000) / 1000);
      reachForm.requestSubmit();
    },
  });
  u.impbSpace = sp.name;
  u.impbX = x;
  u.impbY = y;
  u.impbTotal = s.total;
}

async function reach(ev) {
  ev.preventDefault();
  reachError.hidden = true;
  const sp = spaces[spaceSel.value];
  const goal = sp.components.map((_, i) => {
    const v = reachForm.elements[`g${i}`].value.trim();
    return v === "" ? null : Number(v);
  });
  if (goal.every((g) => g === null) || goal.some((g) => g !== null && !Number.isFinite(g))) {
    reachError.textContent = "Give at least one component of the goal, as numbers.";
    reachError.hidden = false;
    return;
  }
  reachResult.textContent = "Finding the entry of least dn·γ^size…";
  let r;
  try {
    r = await api(`/api/runs/${id}/reach`, { method: "POST", json: { space: sp.name, goal } });
  } catch (e) {
    reachResult.textContent = "";
    reachError.textContent = e.message;
    reachError.hidden = false;
    return;
  }
  lastReach = r;
  const u = hook.charts["run-scatter"];
  const x = Number(xSel.value),
    y = Number(ySel.value);
  if (u && u.impbSpace === sp.name) {
    u.impbMarker = {
      x: goal[x] ?? r.entry.outcome[x],
      y: goal[y] ?? r.entry.outcome[y],
      reached:
        r.reached[x] !== null && r.reached[y] !== null
          ? { x: r.reached[x], y: r.reached[y] }
          : null,
    };
    u.redraw(false);
  }
  animate(r);
}

// The world's view module, imported once per world: GET /plugins/worlds/{name}/view.js.
function worldModule(name) {
  if (!views[name]) views[name] = import(`/plugins/worlds/${encodeURIComponent(name)}/view.js`);
  return views[name];
}

async function animate(r) {
  if (player) player.stop();
  const fmtVec = (v) => `(${v.map((c) => (c === null ? "any" : fmt(c))).join(", ")})`;
  const size = plural(r.entry.size, "primitive");
  const perf = `dn·γ^size = ${fmt(r.entry.perf)}`;
  const done = () => {
    const reached = r.reached.some((v) => v === null) ? "not reached" : fmtVec(r.reached);
    reachResult.replaceChildren(
      el("span", { id: "reach-outcome" }, `Goal ${fmtVec(r.goal)} → reached ${reached}`),
      el("br"),
      `normalized distance dn = ${fmt(r.entry.dn)} with ${size}; ${perf}`,
    );
  };
  reachResult.replaceChildren(
    `Executing a policy of ${size} (${r.entry.strategy}, ` +
      `stored at iteration ${r.entry.iteration}, ${perf})…`,
  );
  replay.disabled = false;
  const name = run?.settings?.world_name ?? r.world_name ?? "arm";
  let view;
  try {
    view = await worldModule(name);
  } catch {
    delete views[name];
    worldView.replaceChildren(el("p", { class: "muted" }, `The world ${name} has no view here.`));
    done();
    return;
  }
  if (r !== lastReach) return; // another goal was asked for meanwhile
  if (player) player.stop();
  try {
    player = view.mount(worldView, r, { onDone: done });
  } catch (e) {
    player = null;
    reachResult.textContent = "";
    reachError.textContent = `The world's view could not replay this policy: ${e.message}`;
    reachError.hidden = false;
    return;
  }
  hook.arm = player.state;
}

async function drawHistograms() {
  const grid = document.getElementById("hist-grid");
  let a;
  const later = el(
    "p",
    { class: "muted" },
    "The policy-size analysis arrives when the run finishes.",
  );
  if (!run || !FINISHED.includes(run.status)) {
    grid.replaceChildren(later);
    return;
  }
  try {
    a = await api(`/api/runs/${id}/analysis`);
  } catch (e) {
    if (e.status === 404) {
      grid.replaceChildren(later);
      return;
    }
    throw e;
  }
  if (a.skipped) {
    const note = `The stored policy-size analysis is not shown: ${a.skipped}`;
    grid.replaceChildren(el("p", { class: "muted" }, note));
    return;
  }
  const entries = Object.entries(a.spaces || {});
  if (!entries.length) {
    grid.replaceChildren(el("p", { class: "muted" }, "No policy-size analysis for this run."));
    return;
  }
  grid.replaceChildren();
  for (const [name, h] of entries) {
    const node = el("div", {
      class: "chart",
      id: `hist-${name}`,
      role: "img",
      "aria-label": `policy sizes for ${name}`,
    });
    grid.append(
      el(
        "figure",
        {},
        el("figcaption", {}, `${name}: ${spaces[name] ? spaces[name].label : ""}`),
        node,
      ),
    );
    const total = h.counts.reduce((s, c) => s + c, 0) || 1;
    barChart(`run-hist-${name}`, node, {
      cats: h.sizes,
      groups: [{ label: run.algorithm, values: h.counts.map((c) => c / total) }],
      xLabel: "policy size (primitives)",
      yLabel: "fraction of goals",
    });
  }
}

async function loadResults() {
  try {
    regions = await api(`/api/runs/${id}/regions`);
  } catch (e) {
    if (e.status !== 404) throw e;
    regions = {};
  }
  if (regions.skipped) regions = {};
  await Promise.all([drawCurves(), drawHistograms()]);
}

async function refresh() {
  run = await api(`/api/runs/${id}`);
  let exp = null;
  if (run.experiment_id) {
    try {
      exp = await api(`/api/experiments/${run.experiment_id}`);
    } catch (_e) {
      /* shown as its id */
    }
  }
  drawFacts(run, exp);
  const finished = FINISHED.includes(run.status);
  if (finished && !loaded.finished) {
    await loadResults();
    loaded.finished = true;
    if (run.status === "failed") document.getElementById("log-details").open = true;
    await drawLog(run.status === "failed");
  } else if (!finished) {
    await drawCurves();
    if (loaded.records < 0) await drawHistograms();
    await drawLog(false);
  }
  if (
    run.records !== loaded.records &&
    (finished || loaded.records < 0 || run.records - loaded.records >= 500)
  ) {
    loaded.records = run.records;
    await Promise.all([drawChoices(), drawScatter()]);
  }
  root.dataset.loaded = "true";
  return !finished;
}

spaceSel.addEventListener("change", () => {
  fillComponentSelects();
  drawScatter();
});
xSel.addEventListener("change", drawScatter);
ySel.addEventListener("change", drawScatter);
document.getElementById("scatter-form").addEventListener("submit", (e) => {
  e.preventDefault();
  drawScatter();
});
document.getElementById("choices-form").addEventListener("submit", (e) => {
  e.preventDefault();
  windowChosen = true;
  drawChoices();
});
reachForm.addEventListener("submit", reach);
document.getElementById("log-details").addEventListener("toggle", (e) => {
  if (e.target.open) drawLog(true);
});
document
  .getElementById("run-cancel")
  .addEventListener("click", () => act("cancel", RUN_QUESTIONS.cancel(id)));
document
  .getElementById("run-requeue")
  .addEventListener("click", () => act("requeue", RUN_QUESTIONS.requeue(id)));
replay.addEventListener("click", () => {
  if (lastReach) animate(lastReach);
});
fillComponentSelects();
let poller = poll(refresh, Math.max(pollMs, 2000));
restart = () => {
  poller.stop();
  poller = poll(refresh, Math.max(pollMs, 2000));
};
