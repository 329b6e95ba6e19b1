// Runs page: the run list filtered, searched, sorted and paged on the server; rows update in
// place by polling. The address bar holds the whole view (filters, sort, page, the chosen
// columns as cols=), so a view can be shared, and Save view keeps one in this browser. Columns
// are the run's own (name, status, ...), any space's final error, and any setting (the list
// asks the API for those settings' values: ?columns=). Ticked runs take bulk actions (compare,
// tag, cancel, delete), each asked first; each row can also be cancelled, re-queued, edited
// (name, tags, notes) and deleted.

import {
  ApiError,
  api,
  cellText,
  context,
  count,
  duration,
  el,
  fmt,
  friendlyError,
  phaseText,
  plural,
  poll,
  pollMs,
  runDuration,
  showBanner,
} from "./common.js";
import { edit, RUN_QUESTIONS, remove, tagList } from "./labels.js";

const table = document.getElementById("runs");
const headRow = table.querySelector("thead tr");
const tbody = table.querySelector("tbody");
const summary = document.getElementById("summary");
const updated = document.getElementById("updated");
const form = document.getElementById("filters");
const expSelect = document.getElementById("f-experiment");
const filterError = document.getElementById("filter-error");
const compareBtn = document.getElementById("compare");
const tagBtn = document.getElementById("bulk-tag");
const cancelBtn = document.getElementById("bulk-cancel");
const deleteBtn = document.getElementById("bulk-delete");
const pageInfo = document.getElementById("page-info");
const prev = document.getElementById("prev");
const next = document.getElementById("next");
const rows = new Map();
const experiments = new Map();
const selected = new Map(); // run id -> the run as last listed (it may be on another page)
const PLAIN = ["q", "experiment_id", "algorithm", "status", "tag"];
const state = { sort: "-id", offset: 0, limit: 100, total: 0 };
const VIEWS_KEY = "impb-run-views"; // saved views in localStorage: {name: address}

// Every setting's path and kind (the template's datalist, from the settings models).
const SETTING_KINDS = new Map(
  [...document.querySelectorAll("#setting-paths option")].map((o) => [o.value, o.dataset.kind]),
);
const SPACES = context.spaces || [];

// The columns. `key` is what cols= holds; the first and last are always shown.
const BASIC = [
  { key: "name", title: "Name", sort: "name" },
  { key: "experiment", title: "Experiment", sort: "experiment_id" },
  { key: "algorithm", title: "Algorithm", sort: "algorithm" },
  { key: "seed", title: "Seed", sort: "seed", num: true },
  { key: "cell", title: "Cell" },
  { key: "status", title: "Status", sort: "status" },
  { key: "progress", title: "Progress", sort: "progress", cls: "progress-col" },
  { key: "global_error", title: "Final error", sort: "global_error", num: true },
  { key: "worker", title: "Worker", sort: "worker" },
  { key: "duration", title: "Duration", sort: "duration", num: true },
];
const DEFAULT_COLS = BASIC.map((c) => c.key);
const errorKey = (space) => `error:${space}`;

const sortable = (path) => ((SETTING_KINDS.get(path) || "").endsWith("-list") ? null : path);

function columnOf(key) {
  const basic = BASIC.find((c) => c.key === key);
  if (basic) return basic;
  if (key.startsWith("error:")) {
    const name = key.slice(6);
    const space = SPACES.find((s) => s.name === name);
    if (!space) return null;
    return {
      key,
      title: `${space.label || name} error`,
      hint: `${name}: final error in the ${space.label || name} space`,
      num: true,
      space: name,
    };
  }
  if (!SETTING_KINDS.has(key)) return null;
  const kind = SETTING_KINDS.get(key);
  return {
    key,
    title: key,
    setting: key,
    num: ["int", "float"].includes(kind),
    sort: sortable(key),
  };
}

let cols = DEFAULT_COLS.slice();
const settingCols = () => cols.filter((k) => SETTING_KINDS.has(k));

// The address bar -> the form and the columns.
const params = new URLSearchParams(location.search);
for (const name of PLAIN) {
  const v = params.get(name);
  if (!v) continue;
  const input = form.elements[name];
  if (name === "experiment_id" && ![...input.options].some((o) => o.value === v))
    input.append(el("option", { value: v }, `#${v}`));
  input.value = v;
}
form.elements.seed.value = params.getAll("seed").join(", ");
form.elements.settings.value = [...params.entries()]
  .filter(([k]) => k.includes("."))
  .map(([k, v]) => `${k}=${v.includes(",") && !v.trim().startsWith("[") ? `[${v}]` : v}`)
  .join(", ");
state.sort = params.get("sort") || state.sort;
state.offset = Number(params.get("offset")) || 0;
state.limit = Number(params.get("limit")) || 100;
form.elements.limit.value = String(state.limit);
if (params.has("cols"))
  cols = params
    .get("cols")
    .split(",")
    .map((k) => k.trim())
    .filter((k) => k && columnOf(k));

// The form -> a query (what the API takes, and what the address bar shows).
function query() {
  const q = new URLSearchParams();
  for (const name of PLAIN) {
    const v = form.elements[name].value.trim();
    if (v) q.set(name, v);
  }
  for (const s of form.elements.seed.value.split(/[\s,;]+/).filter(Boolean)) q.append("seed", s);
  // path=value pairs separated by commas; a list value in brackets may hold commas of its own.
  for (const part of form.elements.settings.value
    .split(/,(?![^[]*\])/)
    .map((x) => x.trim())
    .filter(Boolean)) {
    const [k, ...rest] = part.split("=");
    q.append(k.trim(), rest.join("=").trim());
  }
  if (state.sort !== "-id") q.set("sort", state.sort);
  if (state.offset) q.set("offset", String(state.offset));
  if (state.limit !== 100) q.set("limit", String(state.limit));
  return q;
}

// The page's own address: the query and the columns when they are not the default ones.
function address() {
  const q = query();
  q.delete("token");
  if (cols.join(",") !== DEFAULT_COLS.join(",")) q.set("cols", cols.join(","));
  return q.toString() ? `/runs?${q}` : "/runs";
}

function showQuery() {
  history.replaceState(null, "", address());
  markView();
}

let typing = null;
function changed() {
  state.offset = 0;
  state.limit = Number(form.elements.limit.value) || 100;
  showQuery();
  refresh();
}
form.addEventListener("change", changed);
form.addEventListener("input", (e) => {
  if (e.target.tagName !== "INPUT") return;
  clearTimeout(typing);
  typing = setTimeout(changed, 300);
});
form.addEventListener("submit", (e) => {
  e.preventDefault();
  changed();
});

// The header: a sortable column's button toggles it, down first.
const pickAll = el("input", { type: "checkbox", "aria-label": "Select every run on this page" });
pickAll.addEventListener("change", () => {
  for (const c of rows.values()) {
    c.pick.checked = pickAll.checked;
    if (pickAll.checked) selected.set(c.run.id, c.run);
    else selected.delete(c.run.id);
  }
  updateBulk();
});

function drawHead() {
  const th = (col) => {
    const attrs = { scope: "col", class: [col.num ? "num" : "", col.cls || ""].join(" ").trim() };
    if (col.hint) attrs.title = col.hint;
    if (!col.sort) return el("th", { ...attrs, dataset: { col: col.key } }, col.title);
    attrs.class = `${attrs.class} sortable`.trim();
    const button = el("button", { type: "button", class: "sort" }, col.title);
    button.addEventListener("click", () => {
      const current = state.sort.replace(/^-/, "");
      state.sort =
        current === col.sort ? (state.sort.startsWith("-") ? col.sort : `-${col.sort}`) : col.sort;
      state.offset = 0;
      markSort();
      showQuery();
      refresh();
    });
    return el("th", { ...attrs, dataset: { sort: col.sort, col: col.key } }, button);
  };
  headRow.replaceChildren(
    el("th", { scope: "col", class: "sortable num", dataset: { sort: "id", col: "id" } }, pickAll),
    ...cols.map((k) => th(columnOf(k))),
    el("th", { scope: "col" }, el("span", { class: "sr-only" }, "Actions")),
  );
  const idButton = el("button", { type: "button", class: "sort" }, "#");
  idButton.addEventListener("click", () => {
    state.sort = state.sort === "-id" ? "id" : "-id";
    state.offset = 0;
    markSort();
    showQuery();
    refresh();
  });
  headRow.firstChild.append(" ", idButton);
  markSort();
}

function markSort() {
  const key = state.sort.replace(/^-/, "");
  for (const th of headRow.querySelectorAll("th.sortable")) {
    if (th.dataset.sort === key)
      th.setAttribute("aria-sort", state.sort.startsWith("-") ? "descending" : "ascending");
    else th.removeAttribute("aria-sort");
  }
}

prev.addEventListener("click", () => {
  state.offset = Math.max(0, state.offset - state.limit);
  showQuery();
  refresh();
});
next.addEventListener("click", () => {
  state.offset += state.limit;
  showQuery();
  refresh();
});

// The column chooser: the run's columns, each space's final error, any setting by its path.
const chooser = {
  basic: document.getElementById("cols-basic"),
  errors: document.getElementById("cols-errors"),
  settings: document.getElementById("cols-settings"),
  input: document.getElementById("col-setting"),
  add: document.getElementById("col-add"),
  error: document.getElementById("col-setting-error"),
};

function setCols(next) {
  cols = next;
  drawChooser();
  drawHead();
  for (const c of rows.values()) c.tr.remove();
  rows.clear();
  showQuery();
  refresh();
}

function toggle(key, on) {
  if (on && !cols.includes(key)) {
    // A run column goes back to its place among the run columns; the others go last.
    const at = DEFAULT_COLS.indexOf(key);
    const copy = cols.slice();
    if (at >= 0) {
      const before = copy.findIndex(
        (k) => DEFAULT_COLS.indexOf(k) > at || !DEFAULT_COLS.includes(k),
      );
      copy.splice(before < 0 ? copy.length : before, 0, key);
    } else copy.push(key);
    setCols(copy);
  } else if (!on) setCols(cols.filter((k) => k !== key));
}

function box(key, text, hint) {
  const input = el("input", { type: "checkbox", value: key, dataset: { col: key } });
  input.checked = cols.includes(key);
  input.addEventListener("change", () => toggle(key, input.checked));
  return el("label", hint ? { title: hint } : {}, input, ` ${text}`);
}

function drawChooser() {
  chooser.basic.replaceChildren(...BASIC.map((c) => box(c.key, c.title)));
  chooser.errors.replaceChildren(
    ...SPACES.map((s) => box(errorKey(s.name), s.label || s.name, s.name)),
  );
  chooser.settings.replaceChildren(...settingCols().map((p) => box(p, p)));
}

function addSetting() {
  const path = chooser.input.value.trim();
  chooser.error.hidden = true;
  if (!path) return;
  if (!SETTING_KINDS.has(path)) {
    chooser.error.textContent = `${path}: not a setting (paths look like learner.gamma)`;
    chooser.error.hidden = false;
    chooser.input.setAttribute("aria-invalid", "true");
    return;
  }
  chooser.input.removeAttribute("aria-invalid");
  chooser.input.value = "";
  if (!cols.includes(path)) setCols([...cols, path]);
}
chooser.add.addEventListener("click", addSetting);
chooser.input.addEventListener("keydown", (e) => {
  if (e.key === "Enter") {
    e.preventDefault();
    addSetting();
  }
});
document
  .getElementById("cols-reset")
  .addEventListener("click", () => setCols(DEFAULT_COLS.slice()));

// Saved views: a name and the page's address, kept in this browser.
const viewSelect = document.getElementById("views");
const viewSave = document.getElementById("view-save");
const viewDelete = document.getElementById("view-delete");

function savedViews() {
  try {
    const v = JSON.parse(localStorage.getItem(VIEWS_KEY) || "{}");
    return v && typeof v === "object" && !Array.isArray(v) ? v : {};
  } catch {
    return {};
  }
}

function storeViews(views) {
  try {
    localStorage.setItem(VIEWS_KEY, JSON.stringify(views));
    return true;
  } catch (e) {
    showBanner(`Could not save the view in this browser: ${e.message}`, true);
    return false;
  }
}

function drawViews() {
  const views = savedViews();
  viewSelect.replaceChildren(
    el("option", { value: "" }, "saved views…"),
    ...Object.keys(views)
      .sort()
      .map((n) => el("option", { value: n }, n)),
  );
  markView();
}

// The saved view this address is, if any.
function markView() {
  const here = address();
  const match = Object.entries(savedViews()).find(([, url]) => url === here);
  viewSelect.value = match ? match[0] : "";
  viewDelete.disabled = !match;
}

viewSelect.addEventListener("change", () => {
  const url = savedViews()[viewSelect.value];
  if (url) location.assign(url);
});
viewSave.addEventListener("click", () => {
  const name = (window.prompt("Save this view (its filters, sort and columns) as:") || "").trim();
  if (!name) return;
  const views = savedViews();
  if (views[name] && !window.confirm(`Replace the saved view “${name}”?`)) return;
  views[name] = address();
  if (storeViews(views)) drawViews();
});
viewDelete.addEventListener("click", () => {
  const name = viewSelect.value;
  if (!name || !window.confirm(`Delete the saved view “${name}”? The runs stay.`)) return;
  const views = savedViews();
  delete views[name];
  if (storeViews(views)) drawViews();
});

// Bulk actions on the ticked runs.
const ids = (runs) => runs.map((r) => `#${r.id}`).join(", ");
const cancellable = () =>
  [...selected.values()].filter((r) => ["queued", "running"].includes(r.status));
const deletable = () => [...selected.values()].filter((r) => r.status !== "running");

function updateBulk() {
  const n = selected.size;
  compareBtn.disabled = n < 2;
  compareBtn.textContent = n ? `Compare selected (${n})` : "Compare selected";
  tagBtn.disabled = n === 0;
  tagBtn.textContent = n ? `Tag (${n})…` : "Tag…";
  const nc = cancellable().length;
  cancelBtn.disabled = nc === 0;
  cancelBtn.textContent = nc ? `Cancel (${nc})` : "Cancel";
  const nd = deletable().length;
  deleteBtn.disabled = nd === 0;
  deleteBtn.textContent = nd ? `Delete (${nd})` : "Delete";
  const onPage = [...rows.values()];
  pickAll.checked = onPage.length > 0 && onPage.every((c) => selected.has(c.run.id));
}

// Each run in turn (the server takes one at a time); the failures are reported together.
async function each(runs, verb, call) {
  for (const b of [compareBtn, tagBtn, cancelBtn, deleteBtn]) b.disabled = true;
  const failed = [];
  for (const r of runs) {
    try {
      await call(r);
    } catch (e) {
      failed.push(`#${r.id} (${friendlyError(e)})`);
    }
  }
  if (failed.length) showBanner(`Could not ${verb} ${failed.join(", ")}`, true);
  await refresh();
  updateBulk();
}

compareBtn.addEventListener("click", () =>
  location.assign(`/compare?runs=${[...selected.keys()].join(",")}`),
);
tagBtn.addEventListener("click", async () => {
  const runs = [...selected.values()];
  const text = window.prompt(`Tags to add to ${plural(runs.length, "run")} (comma-separated):`);
  const tags = (text || "")
    .split(",")
    .map((t) => t.trim())
    .filter(Boolean);
  if (!tags.length) return;
  if (
    !window.confirm(
      `Add the tags ${tags.join(", ")} to ${plural(runs.length, "run")}: ${ids(runs)}?`,
    )
  )
    return;
  await each(runs, "tag", (r) =>
    api(`/api/runs/${r.id}`, {
      method: "PATCH",
      json: { tags: [...new Set([...(r.tags || []), ...tags])] },
    }),
  );
});
cancelBtn.addEventListener("click", async () => {
  const runs = cancellable();
  const question =
    `Cancel ${plural(runs.length, "run")}: ${ids(runs)}? A running run stops at its ` +
    "worker's next heartbeat; what it stored so far is kept.";
  if (!window.confirm(question)) return;
  await each(runs, "cancel", (r) => api(`/api/runs/${r.id}/cancel`, { method: "POST" }));
});
deleteBtn.addEventListener("click", async () => {
  const runs = deletable();
  const running = selected.size - runs.length;
  const question =
    `Delete ${plural(runs.length, "run")}: ${ids(runs)}? Their episode logs and results are ` +
    `removed for good.${running ? ` (${plural(running, "running run")} stay: cancel first.)` : ""}`;
  if (!window.confirm(question)) return;
  await each(runs, "delete", async (r) => {
    await api(`/api/runs/${r.id}`, { method: "DELETE" });
    selected.delete(r.id);
  });
});

async function loadExperiments() {
  const page = await api("/api/experiments?limit=1000");
  const current = expSelect.value;
  for (const e of page.items) experiments.set(e.id, e);
  expSelect.replaceChildren(
    el("option", { value: "" }, "all"),
    ...page.items.map((e) => el("option", { value: String(e.id) }, `#${e.id} ${e.name}`)),
  );
  if (current && ![...expSelect.options].some((o) => o.value === current))
    expSelect.append(el("option", { value: current }, `#${current}`));
  expSelect.value = current;
}

async function act(run, action, button) {
  if (!window.confirm(RUN_QUESTIONS[action](run.id))) return;
  button.disabled = true;
  try {
    await api(`/api/runs/${run.id}/${action}`, { method: "POST" });
    await refresh();
  } catch (e) {
    showBanner(`Could not ${action} run ${run.id}: ${e.message}`, true);
    button.disabled = false;
  }
}

function actionButtons(c, run) {
  const button = (cls, label, text) =>
    el(
      "button",
      { type: "button", class: `small ${cls}`, "aria-label": `${label} run ${run.id}` },
      text,
    );
  c.cancel = button("danger", "Cancel", "Cancel");
  c.requeue = button("secondary", "Re-queue", "Re-queue");
  c.edit = button("secondary", "Edit", "Edit");
  c.del = button("danger", "Delete", "Delete");
  c.cancel.addEventListener("click", () => act(c.run, "cancel", c.cancel));
  c.requeue.addEventListener("click", () => act(c.run, "requeue", c.requeue));
  c.edit.addEventListener("click", async () => {
    const r = c.run;
    const saved = await edit({
      title: `Run ${r.id}`,
      url: `/api/runs/${r.id}`,
      name: r.name,
      tags: r.tags,
      notes: r.notes,
    });
    if (saved) {
      update(c, { ...r, ...saved });
      refresh();
    }
  });
  c.del.addEventListener("click", async () => {
    if (await remove(`/api/runs/${c.run.id}`, `run ${c.run.id}`)) {
      selected.delete(c.run.id);
      updateBulk();
      refresh();
    }
  });
  return el("td", { class: "actions-cell" }, c.cancel, " ", c.requeue, " ", c.edit, " ", c.del);
}

function progressText(run) {
  const p = run.progress;
  const parts = [`${count(p.iteration)} / ${count(p.iterations)}`];
  if (["running", "queued"].includes(run.status) && p.phase) parts.push(phaseText(p.phase));
  if (run.status === "running" && p.rate) parts.push(`${fmt(p.rate)} it/s`);
  if (run.status === "running" && p.eta_seconds !== null && p.eta_seconds !== undefined)
    parts.push(`${duration(p.eta_seconds)} left`);
  if (p.global_error !== null && p.global_error !== undefined)
    parts.push(`error ${fmt(p.global_error)}`);
  if (run.status === "failed" && run.error_summary) parts.push(run.error_summary.slice(0, 100));
  return parts.join(" · ");
}

// A chosen column's cell, filled again on every update from the run.
function fill(c, key, td, run) {
  const col = columnOf(key);
  const p = run.progress;
  if (col.space) td.textContent = fmt(p.errors?.[col.space]);
  else if (col.setting) {
    const v = run.columns?.[col.setting];
    td.textContent = Array.isArray(v)
      ? `[${v.join(", ")}]`
      : v === null || v === undefined
        ? "–"
        : typeof v === "number"
          ? fmt(v)
          : String(v);
  } else if (key === "name") {
    const labelKey = JSON.stringify([run.name, run.tags, run.notes]);
    if (c.labelKey === labelKey) return;
    c.labelKey = labelKey;
    td.replaceChildren(
      run.name ? el("a", { href: `/runs/${run.id}`, class: "run-name" }, run.name) : "",
      run.name && run.tags?.length ? " " : "",
      tagList(run.tags),
    );
    td.title = run.notes || "";
  } else if (key === "experiment") {
    const e = run.experiment_id ? experiments.get(run.experiment_id) : null;
    const expKey = JSON.stringify([run.experiment_id, e ? e.name : null]);
    if (c.expKey === expKey) return;
    c.expKey = expKey;
    td.replaceChildren(
      run.experiment_id
        ? el(
            "a",
            { href: `/experiments/${run.experiment_id}` },
            e ? e.name : `#${run.experiment_id}`,
          )
        : "–",
    );
  } else if (key === "algorithm") td.textContent = run.algorithm;
  else if (key === "seed") td.textContent = String(run.seed);
  else if (key === "cell") td.textContent = cellText(run.cell) || "–";
  else if (key === "status") {
    if (!td.firstChild) td.append(el("span", { class: "status" }));
    td.firstChild.textContent = run.status;
    td.firstChild.className = `status ${run.status}`;
  } else if (key === "progress") {
    if (!c.bar) {
      c.bar = el("progress", { max: "1", value: "0", "aria-label": `progress of run ${run.id}` });
      c.ptext = el("span", { class: "ptext" });
      td.className = "progress-cell";
      td.append(c.bar, el("br"), c.ptext);
    }
    c.bar.max = p.iterations;
    c.bar.value = p.iteration;
    c.ptext.textContent = progressText(run);
  } else if (key === "global_error") td.textContent = fmt(p.global_error);
  else if (key === "worker") td.textContent = run.worker || "–";
  else if (key === "duration") td.textContent = duration(run.seconds ?? runDuration(run));
}

function makeRow(run) {
  const c = { run, tds: new Map() };
  c.pick = el("input", { type: "checkbox", "aria-label": `Select run ${run.id}` });
  c.pick.checked = selected.has(run.id);
  c.pick.addEventListener("change", () => {
    if (c.pick.checked) selected.set(c.run.id, c.run);
    else selected.delete(c.run.id);
    updateBulk();
  });
  for (const key of cols) {
    const col = columnOf(key);
    c.tds.set(
      key,
      el("td", {
        class: col.num ? "num" : key === "experiment" ? "name" : "",
        dataset: { col: key },
      }),
    );
  }
  c.tr = el(
    "tr",
    { dataset: { id: run.id } },
    el(
      "td",
      { class: "num", dataset: { col: "id" } },
      c.pick,
      " ",
      el("a", { href: `/runs/${run.id}` }, `#${run.id}`),
    ),
    ...c.tds.values(),
    actionButtons(c, run),
  );
  return c;
}

function update(c, run) {
  c.run = run;
  if (selected.has(run.id)) selected.set(run.id, run);
  c.tr.dataset.status = run.status;
  c.tr.dataset.iteration = run.progress.iteration;
  for (const [key, td] of c.tds) fill(c, key, td, run);
  c.cancel.hidden = !["queued", "running"].includes(run.status);
  c.requeue.hidden =
    !["failed", "cancelled"].includes(run.status) || run.failure_kind === "settings";
  c.del.hidden = run.status === "running";
  c.cancel.disabled = false;
  c.requeue.disabled = false;
}

let loadedExperiments = false;
async function refresh() {
  if (!loadedExperiments) {
    await loadExperiments();
    loadedExperiments = true;
  }
  const q = query();
  q.set("limit", String(state.limit));
  q.set("sort", state.sort); // the page's default (-id, newest first) is not the API's (id)
  if (settingCols().length) q.set("columns", settingCols().join(","));
  let page;
  try {
    page = await api(`/api/runs?${q}`);
    filterError.hidden = true;
  } catch (e) {
    if (!(e instanceof ApiError) || e.status !== 422) throw e;
    filterError.textContent = `Filter: ${e.message}`;
    filterError.hidden = false;
    return true;
  }
  state.total = page.total;
  const seen = new Set();
  let missingExp = false;
  for (const run of page.items) {
    seen.add(run.id);
    let c = rows.get(run.id);
    if (!c) {
      c = makeRow(run);
      rows.set(run.id, c);
    }
    if (run.experiment_id && !experiments.has(run.experiment_id)) missingExp = true;
    update(c, run);
  }
  for (const [id, c] of rows)
    if (!seen.has(id)) {
      c.tr.remove();
      rows.delete(id);
    }
  // Keep the server's order without re-creating rows.
  page.items.forEach((run, i) => {
    const tr = rows.get(run.id).tr;
    if (tbody.children[i] !== tr) tbody.insertBefore(tr, tbody.children[i] || null);
  });
  if (missingExp) loadedExperiments = false;
  const active = page.items.filter((r) => r.status === "running").length;
  const first = page.items.length ? state.offset + 1 : 0;
  const last = state.offset + page.items.length;
  summary.textContent =
    `${count(page.total)} run${page.total === 1 ? "" : "s"}` +
    (page.total > page.items.length ? ` (showing ${count(first)}–${count(last)})` : "") +
    `, ${active} running on this page`;
  pageInfo.textContent = `${count(first)}–${count(last)} of ${count(page.total)}`;
  prev.disabled = state.offset === 0;
  next.disabled = last >= page.total;
  updated.textContent = `updated ${new Date().toLocaleTimeString()}`;
  tbody.dataset.total = String(page.total);
  updateBulk();
  return true;
}

drawChooser();
drawHead();
drawViews();
updateBulk();
poll(refresh, pollMs);
