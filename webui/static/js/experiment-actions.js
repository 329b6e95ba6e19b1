// The experiment page's management: progress with its estimate, rename/tag/annotate, cancel
// every run, delete (after confirmation), and extend the grid (more seeds, more values).

import { api, count, duration, el, poll, showBanner } from "./common.js";
import { edit, remove, tagList } from "./labels.js";

const root = document.getElementById("experiment");
const id = Number(root.dataset.experimentId);
const progressLine = document.getElementById("exp-progress");
const extendForm = document.getElementById("extend-form");
const extendStatus = document.getElementById("extend-status");
const factorsSpan = document.getElementById("x-factors");
let exp = null;

function showLabels(e) {
  document.getElementById("exp-tags").replaceChildren(tagList(e.tags));
  document.getElementById("exp-notes").textContent = e.notes || "";
  document.getElementById("exp-name").textContent = e.name;
}

function showFactors(e) {
  const paths = Object.keys(e.grid || {});
  if (factorsSpan.dataset.paths === paths.join("|")) return;
  factorsSpan.dataset.paths = paths.join("|");
  factorsSpan.replaceChildren(
    ...paths.map((p, i) =>
      el(
        "label",
        {},
        `More ${p} `,
        el("input", {
          name: `grid-${i}`,
          dataset: { path: p },
          size: "12",
          placeholder: (e.grid[p] || []).join(", "),
        }),
      ),
    ),
  );
}

async function refresh() {
  const [e, p] = await Promise.all([
    api(`/api/experiments/${id}`),
    api(`/api/experiments/${id}/progress`),
  ]);
  exp = e;
  showLabels(e);
  showFactors(e);
  const eta =
    p.done < p.runs
      ? p.eta_seconds === null
        ? ", time left unknown (none running)"
        : `, about ${duration(p.eta_seconds)} left`
      : "";
  const [itDone, itTotal] = [p.iterations_done, p.iterations_total].map(count);
  const iterations = `${itDone} of ${itTotal}`;
  progressLine.textContent = `${p.done} of ${p.runs} runs done · ${iterations} iterations${eta}`;
  progressLine.dataset.done = String(p.done);
  progressLine.dataset.runs = String(p.runs);
  document.getElementById("exp-cancel").disabled = !(
    p.status_counts.queued || p.status_counts.running
  );
  return p.done < p.runs;
}

document.getElementById("exp-edit").addEventListener("click", async () => {
  if (!exp) return;
  const saved = await edit({
    title: `Experiment ${id}`,
    url: `/api/experiments/${id}`,
    name: exp.name,
    description: exp.description,
    tags: exp.tags,
    notes: exp.notes,
    nameRequired: true,
  });
  if (saved) {
    exp = saved;
    showLabels(saved);
    document.getElementById("exp-description").textContent = saved.description;
  }
});

document.getElementById("exp-cancel").addEventListener("click", async (ev) => {
  if (!window.confirm("Cancel every queued and running run of this experiment?")) return;
  ev.target.disabled = true;
  try {
    const got = await api(`/api/experiments/${id}/cancel`, { method: "POST" });
    extendStatus.textContent = `${got.cancelled} run${got.cancelled === 1 ? "" : "s"} cancelled.`;
    await refresh();
  } catch (e) {
    showBanner(`Could not cancel: ${e.message}`, true);
  }
});

document.getElementById("exp-delete").addEventListener("click", async () => {
  if (await remove(`/api/experiments/${id}`, `experiment ${id} and all its runs`))
    location.assign("/");
});

extendForm.addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const number = (t) => (Number.isFinite(Number(t)) && t.trim() !== "" ? Number(t) : t.trim());
  const body = {
    seeds: extendForm.elements.seeds.value
      .split(/[\s,;]+/)
      .filter(Boolean)
      .map(number),
    grid: {},
  };
  for (const input of factorsSpan.querySelectorAll("input")) {
    const values = input.value
      .split(/[,;]+/)
      .map((x) => x.trim())
      .filter(Boolean)
      .map(number);
    if (values.length) body.grid[input.dataset.path] = values;
  }
  extendStatus.textContent = "Queuing…";
  try {
    const got = await api(`/api/experiments/${id}/extend`, { method: "POST", json: body });
    extendStatus.textContent = `${got.added.length} run${got.added.length === 1 ? "" : "s"} added.`;
    extendForm.reset();
    await refresh();
    document.dispatchEvent(new CustomEvent("impb:experiment-changed"));
  } catch (e) {
    extendStatus.textContent = `Not extended: ${e.message}`;
  }
});

poll(refresh, 3000);
