// Shared helpers of every page: the API client, DOM building (textContent only), formatting
// (numbers through numbers.js, the one number format, re-exported here for the pages' imports).
import { count } from "./numbers.js";

export { count, fmt, percent } from "./numbers.js";

const ctxNode = document.getElementById("impb-context");
// What the server renders into every page (base.html): the spaces, algorithms, strategies, and
// the installed learners (label, declared colour) and worlds (label, whether they have claims).
export const context = ctxNode
  ? JSON.parse(ctxNode.textContent)
  : { spaces: [], algorithms: [], learners: [], worlds: [] };
// A space's name for a reader: its world's label ("arm tip"), else its code ("Omega0"); the code
// stays where a program reads it (the API, the address, a chart's key, a tooltip).
export function spaceLabel(name) {
  const space = (context.spaces || []).find((s) => s.name === name);
  return space?.label || name;
}
// The polling interval of the live pages; ?poll_ms= shortens it (the browser tests do).
export const pollMs = Number(new URLSearchParams(location.search).get("poll_ms")) || 1500;

export class ApiError extends Error {
  constructor(status, body) {
    const detail = body?.detail;
    super(typeof detail === "string" ? detail : `HTTP ${status}`);
    this.status = status;
    this.body = body;
  }
}

// fetch the JSON API with the login cookie; state-changing calls carry the CSRF header.
export async function api(path, options = {}) {
  const method = (options.method || "GET").toUpperCase();
  const headers = { Accept: "application/json" };
  if (method !== "GET" && method !== "HEAD") headers["X-Requested-With"] = "impb";
  let body;
  if (options.json !== undefined) {
    headers["Content-Type"] = "application/json";
    body = JSON.stringify(options.json);
  }
  const resp = await fetch(path, { method, headers, body, credentials: "same-origin" });
  let data = null;
  const type = resp.headers.get("content-type") || "";
  if (type.includes("json")) data = await resp.json();
  if (!resp.ok) {
    const err = new ApiError(resp.status, data);
    if (resp.status === 401) showBanner(unauthorizedText(data), true);
    throw err;
  }
  return data;
}

// A missing token and a wrong one are different problems with different fixes.
function unauthorizedText(body) {
  const detail = body && typeof body.detail === "string" ? body.detail : "";
  if (/missing/i.test(detail)) {
    return (
      "Not logged in: open a login link (impb serve prints one at start, impb token " +
      "login another; from another machine, impb token login --server URL)."
    );
  }
  return (
    `The token this browser holds was refused (${detail || "invalid token"}): it is wrong, ` +
    "expired or revoked. Open a current login link (impb token login prints one; from " +
    "another machine, impb token login --server URL)."
  );
}

// "1 run", "3 runs": a count and its noun, plural unless the count is 1.
export function plural(n, noun, nouns = `${noun}s`) {
  return `${n} ${n === 1 ? noun : nouns}`;
}

// Pydantic's messages, in plain words, each naming its field ("gamma: must be more than 0").
const FRIENDLY = [
  [/^Input should be greater than or equal to (.+)$/, (m) => `must be ${m[1]} or more`],
  [/^Input should be greater than (.+)$/, (m) => `must be greater than ${m[1]}`],
  [/^Input should be less than or equal to (.+)$/, (m) => `must be ${m[1]} or less`],
  [/^Input should be less than (.+)$/, (m) => `must be less than ${m[1]}`],
  [/^Input should be a valid integer.*$/, () => "must be a whole number (an integer)"],
  [/^Input should be a valid number.*$/, () => "must be a number"],
  [/^Input should be a finite number.*$/, () => "must be a finite number"],
  [/^Input should be a valid boolean.*$/, () => "must be on or off"],
  [
    /^Input should be a valid (list|array|tuple).*$/,
    () => "must be a list of values separated by commas",
  ],
  [/^Field required$/, () => "is required"],
  [/^String should have at least 1 character$/, () => "must not be empty"],
  [/^String should have at most (\d+) characters?$/, (m) => `must be at most ${m[1]} characters`],
  [
    /^List should have at least (\d+) items?.*$/,
    (m) => `needs at least ${m[1]} value${m[1] === "1" ? "" : "s"}`,
  ],
  [/^(Tuple|List) should have at most (\d+) items?.*$/, (m) => `takes at most ${m[2]} values`],
  [/^Extra inputs are not permitted$/, () => "is not a setting this version knows"],
  [/^Value error, (.*)$/s, (m) => m[1]],
  [/^Assertion failed, (.*)$/s, (m) => m[1]],
];

export function friendlyMessage(msg) {
  const text = String(msg || "").trim();
  for (const [re, f] of FRIENDLY) {
    const m = re.exec(text);
    if (m) return f(m);
  }
  return text;
}

// One line for an ApiError: the friendly text of each 422 entry, or the server's detail.
export function friendlyError(e) {
  const detail = e?.body?.detail;
  if (Array.isArray(detail)) {
    return detail
      .map((d) => {
        const loc = (d.loc || []).filter((x) => x !== "body" && x !== "query" && x !== "path");
        const name = loc.length ? String(loc[loc.length - 1]) : "";
        return `${name ? `${name}: ` : ""}${friendlyMessage(d.msg)}`;
      })
      .join("; ");
  }
  return e?.message ? e.message : String(e);
}

const PHASES = {
  queued: "waiting for a worker",
  iterating: "iterating",
  evaluating: "evaluating the last point",
  analysing: "analysing the policy sizes",
  uploading: "uploading the episode log",
};
export function phaseText(phase) {
  return PHASES[phase] || phase || "";
}

export function showBanner(text, bad) {
  const b = document.getElementById("banner");
  if (!b) return;
  b.textContent = text;
  b.classList.toggle("bad", !!bad);
  b.hidden = false;
}

export function hideBanner() {
  const b = document.getElementById("banner");
  if (b) b.hidden = true;
}

// el("td", {class: "num"}, "text", child, ...): strings become text nodes, never HTML.
export function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children) {
    if (c === null || c === undefined) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "–";
  const s = Math.max(0, Math.round(seconds));
  const h = Math.floor(s / 3600),
    m = Math.floor((s % 3600) / 60),
    r = s % 60;
  if (h) return `${h}h ${String(m).padStart(2, "0")}m`;
  if (m) return `${m}m ${String(r).padStart(2, "0")}s`;
  return `${r}s`;
}

export function runDuration(run, now = Date.now()) {
  if (!run.started_at) return null;
  const end = run.finished_at ? Date.parse(run.finished_at) : now;
  return (end - Date.parse(run.started_at)) / 1000;
}

export function when(iso) {
  if (!iso) return "–";
  const d = new Date(iso);
  return d.toLocaleString();
}

// Flatten a settings dict into [["learner.gamma", 1.2], ...] rows for a table.
export function flatten(obj, prefix = "") {
  const rows = [];
  for (const [k, v] of Object.entries(obj || {})) {
    const key = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === "object" && !Array.isArray(v)) rows.push(...flatten(v, key));
    else rows.push([key, Array.isArray(v) ? v.join(", ") : v]);
  }
  return rows;
}

export function fillSettings(tbody, settings) {
  tbody.replaceChildren(
    ...flatten(settings).map(([k, v]) =>
      el("tr", {}, el("th", { scope: "row" }, k), el("td", {}, String(v))),
    ),
  );
}

// A setting's value as the pages write it (a list in brackets).
export const valueText = (v) => (Array.isArray(v) ? `[${v.join(", ")}]` : String(v));
// The value at a dotted path of a settings dict ("learner.gamma").
export const valueAt = (settings, path) =>
  path.split(".").reduce((o, k) => (o === null || o === undefined ? undefined : o[k]), settings);
// A grid cell in a few words: "gamma=1.2, local_noise=0.05" (the last part of each path).
export const cellText = (cell) =>
  Object.entries(cell || {})
    .map(([k, v]) => `${k.split(".").pop()}=${Array.isArray(v) ? v.join(" ") : v}`)
    .join(", ");

// A run's key settings: its algorithm, seed and iterations, then every setting its
// experiment's grid varied, as the run holds it (a setting the algorithm does not read is
// marked so: the run holds the grid's first value). Rows of [label, text, note].
export function keySettings(run, grid) {
  const rows = [
    ["algorithm", run.algorithm, ""],
    ["seed", String(run.seed), ""],
    ["iterations", count(run.settings?.iterations ?? run.progress?.iterations ?? 0), ""],
  ];
  for (const path of Object.keys(grid || {})) {
    if (path === "iterations") continue;
    const read = path in (run.cell || {}); // a run's cell holds the grid paths it reads
    rows.push([
      path,
      valueText(read ? run.cell[path] : valueAt(run.settings, path)),
      read ? "" : `not read by ${run.algorithm}`,
    ]);
  }
  return rows;
}

// Call fn now and every `ms` while it returns true; pauses while the tab is hidden.
export function poll(fn, ms) {
  let timer = null;
  let stopped = false;
  async function tick() {
    timer = null;
    if (stopped) return;
    let again = true;
    if (!document.hidden) {
      try {
        again = await fn();
      } catch (e) {
        console.error(e);
        again = !(e instanceof ApiError && e.status === 401);
      }
    }
    if (again !== false && !stopped) timer = setTimeout(tick, ms);
  }
  document.addEventListener("visibilitychange", () => {
    if (!document.hidden && timer === null && !stopped) tick();
  });
  tick();
  return {
    stop() {
      stopped = true;
      if (timer) clearTimeout(timer);
    },
  };
}

// The Log out button of every page: the server revokes the session token and clears the
// cookie (a POST, with the CSRF header api() sends), then the browser lands on a page that
// says so and how to log in again.
const logoutButton = document.getElementById("logout");
if (logoutButton) {
  logoutButton.addEventListener("click", async () => {
    logoutButton.disabled = true;
    try {
      const done = await api("/logout", { method: "POST" });
      location.assign(
        done?.kept ? `/logged-out?kept=${encodeURIComponent(done.kept)}` : "/logged-out",
      );
    } catch (e) {
      showBanner(`Log out failed: ${friendlyError(e)}`, true);
      logoutButton.disabled = false;
    }
  });
}
