// Runs page: every run, updated in place by polling; filters live in the address bar.
"use strict";

(function () {
  const { api, el, fmt, duration, runDuration, poll, pollMs } = window.impb;
  const tbody = document.querySelector("#runs tbody");
  const summary = document.getElementById("summary");
  const updated = document.getElementById("updated");
  const form = document.getElementById("filters");
  const expSelect = document.getElementById("f-experiment");
  const rows = new Map();
  const experiments = new Map();

  const params = new URLSearchParams(location.search);
  for (const name of ["experiment_id", "algorithm", "status"]) {
    const v = params.get(name);
    if (v) {
      const sel = form.elements[name];
      if (name === "experiment_id" && ![...sel.options].some((o) => o.value === v)) sel.append(el("option", { value: v }, `#${v}`));
      sel.value = v;
    }
  }

  function query() {
    const q = new URLSearchParams();
    for (const name of ["experiment_id", "algorithm", "status"]) {
      const v = form.elements[name].value;
      if (v) q.set(name, v);
    }
    return q;
  }

  form.addEventListener("change", () => {
    const q = query();
    history.replaceState(null, "", q.toString() ? `/runs?${q}` : "/runs");
    refresh();
  });
  form.addEventListener("submit", (e) => e.preventDefault());

  async function loadExperiments() {
    const page = await api("/api/experiments?limit=1000");
    const current = expSelect.value;
    for (const e of page.items) experiments.set(e.id, e);
    expSelect.replaceChildren(el("option", { value: "" }, "all"),
      ...page.items.map((e) => el("option", { value: String(e.id) }, `#${e.id} ${e.name}`)));
    expSelect.value = current;
  }

  const QUESTIONS = {
    cancel: (id) => `Cancel run ${id}? A running run stops at its worker's next heartbeat; what it stored so far is kept.`,
    requeue: (id) => `Re-queue run ${id}? Its stored episodes, curves and results are deleted and it runs again from the start.`,
  };

  async function act(run, action, button) {
    if (!window.confirm(QUESTIONS[action](run.id))) return;
    button.disabled = true;
    try {
      await api(`/api/runs/${run.id}/${action}`, { method: "POST" });
      await refresh();
    } catch (e) {
      window.impb.showBanner(`Could not ${action} run ${run.id}: ${e.message}`, true);
      button.disabled = false;
    }
  }

  function makeRow(run) {
    const c = {};
    c.exp = el("td", { class: "name" });
    c.status = el("span", { class: "status" });
    c.bar = el("progress", { max: "1", value: "0", "aria-label": `progress of run ${run.id}` });
    c.ptext = el("span", { class: "ptext" });
    c.worker = el("td", {});
    c.duration = el("td", { class: "num" });
    c.cancel = el("button", { type: "button", class: "small danger", "aria-label": `Cancel run ${run.id}` }, "Cancel");
    c.requeue = el("button", { type: "button", class: "small secondary", "aria-label": `Re-queue run ${run.id}` }, "Re-queue");
    c.cancel.addEventListener("click", () => act(c.run, "cancel", c.cancel));
    c.requeue.addEventListener("click", () => act(c.run, "requeue", c.requeue));
    c.tr = el("tr", { dataset: { id: run.id } },
      el("td", { class: "num" }, el("a", { href: `/runs/${run.id}` }, `#${run.id}`)),
      c.exp,
      el("td", {}, run.algorithm),
      el("td", { class: "num" }, run.seed),
      el("td", {}, c.status),
      el("td", { class: "progress-cell" }, c.bar, el("br"), c.ptext),
      c.worker, c.duration,
      el("td", {}, c.cancel, " ", c.requeue));
    return c;
  }

  function update(c, run) {
    c.run = run;
    const p = run.progress;
    const e = run.experiment_id ? experiments.get(run.experiment_id) : null;
    if (c.expId !== run.experiment_id || (e && c.expName !== e.name)) {
      c.expId = run.experiment_id;
      c.expName = e ? e.name : null;
      c.exp.replaceChildren(run.experiment_id
        ? el("a", { href: `/experiments/${run.experiment_id}` }, e ? e.name : `#${run.experiment_id}`) : "–");
    }
    c.status.textContent = run.status;
    c.status.className = `status ${run.status}`;
    c.tr.dataset.status = run.status;
    c.bar.max = p.iterations;
    c.bar.value = p.iteration;
    c.tr.dataset.iteration = p.iteration;
    const parts = [`${p.iteration.toLocaleString("en-US")} / ${p.iterations.toLocaleString("en-US")}`];
    if (["running", "queued"].includes(run.status) && p.phase) parts.push(window.impb.phaseText(p.phase));
    if (run.status === "running" && p.rate) parts.push(`${fmt(p.rate)} it/s`);
    if (run.status === "running" && p.eta_seconds !== null && p.eta_seconds !== undefined) parts.push(`${duration(p.eta_seconds)} left`);
    if (p.global_error !== null && p.global_error !== undefined) parts.push(`error ${fmt(p.global_error)}`);
    if (run.status === "failed" && run.error_summary) parts.push(run.error_summary.slice(0, 100));
    c.ptext.textContent = parts.join(" · ");
    c.worker.textContent = run.worker || "–";
    c.duration.textContent = duration(run.seconds ?? runDuration(run));
    c.cancel.hidden = !["queued", "running"].includes(run.status);
    c.requeue.hidden = !["failed", "cancelled"].includes(run.status) || run.failure_kind === "settings";
    c.cancel.disabled = false;
    c.requeue.disabled = false;
  }

  let loadedExperiments = false;
  async function refresh() {
    if (!loadedExperiments) { await loadExperiments(); loadedExperiments = true; }
    const q = query();
    q.set("limit", "1000");
    const page = await api(`/api/runs?${q}`);
    const seen = new Set();
    const ordered = page.items.slice().sort((a, b) => b.id - a.id);
    let missingExp = false;
    for (const run of ordered) {
      seen.add(run.id);
      let c = rows.get(run.id);
      if (!c) { c = makeRow(run); rows.set(run.id, c); }
      if (run.experiment_id && !experiments.has(run.experiment_id)) missingExp = true;
      update(c, run);
    }
    for (const [id, c] of rows) if (!seen.has(id)) { c.tr.remove(); rows.delete(id); }
    // Keep the DOM order (newest first) without re-creating rows.
    ordered.forEach((run, i) => {
      const tr = rows.get(run.id).tr;
      if (tbody.children[i] !== tr) tbody.insertBefore(tr, tbody.children[i] || null);
    });
    if (missingExp) loadedExperiments = false;
    const active = page.items.filter((r) => r.status === "running").length;
    summary.textContent = `${page.total} run${page.total === 1 ? "" : "s"}` +
      (page.total > page.items.length ? ` (showing ${page.items.length})` : "") + `, ${active} running`;
    updated.textContent = `updated ${new Date().toLocaleTimeString()}`;
    return true;
  }

  poll(refresh, pollMs);
})();
