// Experiments page: the list of sweeps with their runs' status counts.

import { api, el, poll, when } from "./common.js";
import { tagList } from "./labels.js";

const tbody = document.querySelector("#experiments tbody");
const summary = document.getElementById("summary");

function counts(c) {
  const order = ["running", "queued", "succeeded", "failed", "cancelled"];
  return el(
    "span",
    {},
    ...order.filter((s) => c[s]).map((s) => el("span", { class: `status ${s}` }, `${c[s]} ${s}`)),
  );
}

// Tick experiments, press Compare; search names, descriptions, tags and notes.
const selected = new Set();
const search = document.getElementById("exp-q");
const compare = document.getElementById("compare-exps");
compare.addEventListener("click", () =>
  location.assign(`/compare?experiments=${[...selected].join(",")}`),
);
let typing = null;
search.addEventListener("input", () => {
  clearTimeout(typing);
  typing = setTimeout(refresh, 300);
});
function pick(e) {
  const box = el("input", { type: "checkbox", "aria-label": `Select experiment ${e.id}` });
  box.checked = selected.has(e.id);
  box.addEventListener("change", () => {
    if (box.checked) selected.add(e.id);
    else selected.delete(e.id);
    compare.disabled = selected.size < 2;
    compare.textContent = selected.size
      ? `Compare selected (${selected.size})`
      : "Compare selected";
  });
  return box;
}

async function refresh() {
  const q = search.value.trim();
  const page = await api(`/api/experiments?limit=1000${q ? `&q=${encodeURIComponent(q)}` : ""}`);
  const items = page.items.slice().reverse();
  summary.textContent = `${page.total} experiment${page.total === 1 ? "" : "s"}`;
  const none = page.total === 0;
  document.getElementById("empty-state").hidden = !none;
  document.getElementById("experiments-wrap").hidden = none;
  if (none) {
    const workers = await api("/api/workers");
    const recent = workers.filter((w) => Date.now() - Date.parse(w.last_seen_at) < 60000).length;
    document.getElementById("workers-seen").textContent = recent
      ? `${recent} worker${recent === 1 ? " is" : "s are"} connected now.`
      : "No worker has been seen in the last minute: start one (below), or `impb serve` with " +
        "local workers.";
  }
  tbody.replaceChildren(
    ...items.map((e) =>
      el(
        "tr",
        { dataset: { id: e.id } },
        el("td", { class: "num" }, pick(e), " ", e.id),
        el("td", { class: "name" }, el("a", { href: `/experiments/${e.id}` }, e.name)),
        el("td", {}, tagList(e.tags)),
        el("td", {}, e.algorithms.join(", ")),
        el("td", { class: "num" }, e.seeds.length),
        el("td", {}, counts(e.status_counts || {})),
        el("td", {}, when(e.created_at)),
      ),
    ),
  );
  return true;
}

poll(refresh, 5000);
