// Runs page: the run list filtered, searched, sorted and paged on the server (the address bar
// holds the whole query, so a view can be shared); rows update in place by polling. Tick runs
// and press Compare; each row can be cancelled, re-queued, edited (name, tags, notes), deleted.

import {
  ApiError,
  api,
  duration,
  el,
  fmt,
  phaseText,
  poll,
  pollMs,
  runDuration,
  showBanner,
} from "./common.js";
import { edit, RUN_QUESTIONS, remove, tagList } from "./labels.js";

const tbody = document.querySelector("#runs tbody");
const summary = document.getElementById("summary");
const updated = document.getElementById("updated");
const form = document.getElementById("filters");
const expSelect = document.getElementById("f-experiment");
const filterError = document.getElementById("filter-error");
const compareBtn = document.getElementById("compare");
const pageInfo = document.getElementById("page-info");
const prev = document.getElementById("prev");
const next = document.getElementById("next");
const rows = new Map();
const experiments = new Map();
const selected = new Set();
const PLAIN = ["q", "experiment_id", "algorithm", "status", "tag"];
const state = { sort: "-id", offset: 0, limit: 100, total: 0 };

// The address bar -> the form.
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

function showQuery() {
  const q = query();
  q.delete("token");
  history.replaceState(null, "", q.toString() ? `/runs?${q}` : "/runs");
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

// Sorting: a header's button toggles its column, down first for errors and progress.
function markSort() {
  const key = state.sort.replace(/^-/, "");
  for (const th of document.querySelectorAll("#runs th.sortable")) {
    if (th.dataset.sort === key)
      th.setAttribute("aria-sort", state.sort.startsWith("-") ? "descending" : "ascending");
    else th.removeAttribute("aria-sort");
  }
}
for (const th of document.querySelectorAll("#runs th.sortable")) {
  th.querySelector("button").addEventListener("click", () => {
    const key = th.dataset.sort;
    const current = state.sort.replace(/^-/, "");
    state.sort = current === key ? (state.sort.startsWith("-") ? key : `-${key}`) : key;
    state.offset = 0;
    markSort();
    showQuery();
    refresh();
  });
}
markSort();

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
compareBtn.addEventListener("click", () =>
  location.assign(`/compare?runs=${[...selected].join(",")}`),
);

function updateCompare() {
  compareBtn.disabled = selected.size < 2;
  compareBtn.textContent = selected.size
    ? `Compare selected (${selected.size})`
    : "Compare selected";
}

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

function cellText(cell) {
  const parts = Object.entries(cell || {}).map(
    ([k, v]) => `${k.split(".").pop()}=${Array.isArray(v) ? v.join(" ") : v}`,
  );
  return parts.join(", ") || "–";
}

function makeRow(run) {
  const c = {};
  c.pick = el("input", { type: "checkbox", "aria-label": `Select run ${run.id}` });
  c.pick.checked = selected.has(run.id);
  c.pick.addEventListener("change", () => {
    if (c.pick.checked) selected.add(run.id);
    else selected.delete(run.id);
    updateCompare();
  });
  c.label = el("span", { class: "run-label" });
  c.exp = el("td", { class: "name" });
  c.cell = el("td", { class: "cell" });
  c.status = el("span", { class: "status" });
  c.bar = el("progress", { max: "1", value: "0", "aria-label": `progress of run ${run.id}` });
  c.ptext = el("span", { class: "ptext" });
  c.final = el("td", { class: "num" });
  c.worker = el("td", {});
  c.duration = el("td", { class: "num" });
  c.cancel = el(
    "button",
    { type: "button", class: "small danger", "aria-label": `Cancel run ${run.id}` },
    "Cancel",
  );
  c.requeue = el(
    "button",
    { type: "button", class: "small secondary", "aria-label": `Re-queue run ${run.id}` },
    "Re-queue",
  );
  c.edit = el(
    "button",
    { type: "button", class: "small secondary", "aria-label": `Edit run ${run.id}` },
    "Edit",
  );
  c.del = el(
    "button",
    { type: "button", class: "small danger", "aria-label": `Delete run ${run.id}` },
    "Delete",
  );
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
      updateCompare();
      refresh();
    }
  });
  c.tr = el(
    "tr",
    { dataset: { id: run.id } },
    el(
      "td",
      { class: "num" },
      c.pick,
      " ",
      el("a", { href: `/runs/${run.id}` }, `#${run.id}`),
      el("br"),
      c.label,
    ),
    c.exp,
    el("td", {}, run.algorithm),
    el("td", { class: "num" }, run.seed),
    c.cell,
    el("td", {}, c.status),
    el("td", { class: "progress-cell" }, c.bar, el("br"), c.ptext),
    c.final,
    c.worker,
    c.duration,
    el("td", {}, c.cancel, " ", c.requeue, " ", c.edit, " ", c.del),
  );
  return c;
}

function update(c, run) {
  c.run = run;
  const p = run.progress;
  const e = run.experiment_id ? experiments.get(run.experiment_id) : null;
  if (c.expId !== run.experiment_id || (e && c.expName !== e.name)) {
    c.expId = run.experiment_id;
    c.expName = e ? e.name : null;
    c.exp.replaceChildren(
      run.experiment_id
        ? el(
            "a",
            { href: `/experiments/${run.experiment_id}` },
            e ? e.name : `#${run.experiment_id}`,
          )
        : "–",
    );
  }
  const labelKey = JSON.stringify([run.name, run.tags, run.notes]);
  if (c.labelKey !== labelKey) {
    c.labelKey = labelKey;
    c.label.replaceChildren(run.name ? el("strong", {}, run.name) : "", " ", tagList(run.tags));
    c.label.title = run.notes || "";
  }
  c.cell.textContent = cellText(run.cell);
  c.status.textContent = run.status;
  c.status.className = `status ${run.status}`;
  c.tr.dataset.status = run.status;
  c.bar.max = p.iterations;
  c.bar.value = p.iteration;
  c.tr.dataset.iteration = p.iteration;
  const parts = [
    `${p.iteration.toLocaleString("en-US")} / ${p.iterations.toLocaleString("en-US")}`,
  ];
  if (["running", "queued"].includes(run.status) && p.phase) parts.push(phaseText(p.phase));
  if (run.status === "running" && p.rate) parts.push(`${fmt(p.rate)} it/s`);
  if (run.status === "running" && p.eta_seconds !== null && p.eta_seconds !== undefined)
    parts.push(`${duration(p.eta_seconds)} left`);
  if (p.global_error !== null && p.global_error !== undefined)
    parts.push(`error ${fmt(p.global_error)}`);
  if (run.status === "failed" && run.error_summary) parts.push(run.error_summary.slice(0, 100));
  c.ptext.textContent = parts.join(" · ");
  c.final.textContent = fmt(p.global_error);
  c.worker.textContent = run.worker || "–";
  c.duration.textContent = duration(run.seconds ?? runDuration(run));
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
    `${page.total.toLocaleString()} run${page.total === 1 ? "" : "s"}` +
    (page.total > page.items.length
      ? ` (showing ${first.toLocaleString()}–${last.toLocaleString()})`
      : "") +
    `, ${active} running on this page`;
  const shown = `${first.toLocaleString()}–${last.toLocaleString()}`;
  pageInfo.textContent = `${shown} of ${page.total.toLocaleString()}`;
  prev.disabled = state.offset === 0;
  next.disabled = last >= page.total;
  updated.textContent = `updated ${new Date().toLocaleTimeString()}`;
  tbody.dataset.total = String(page.total);
  return true;
}

updateCompare();
poll(refresh, pollMs);
