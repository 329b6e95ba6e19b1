// Comparison: runs (or experiments) overlaid on one chart, their settings side by side with
// the differing ones highlighted. The address (/compare?runs=3,8) is the shareable link.

import { empty, lineChart } from "./charts.js";
import { PALETTE } from "./colours.js";
import { api, el, fmt } from "./common.js";
import { hook } from "./hooks.js";

const root = document.getElementById("compare");
const params = new URLSearchParams(location.search);
const kind = params.has("experiments") ? "experiments" : "runs";
const ids = params.get(kind) || "";
const status = document.getElementById("cmp-status");
const spaceSelect = document.getElementById("cmp-space");
const onlyDiff = document.getElementById("only-diff");
let data = null;

function drawCurves() {
  const node = document.getElementById("chart-compare");
  const space = spaceSelect.value;
  const lines = [];
  let x = [];
  if (kind === "runs") {
    const with_ = data.runs.filter((r) => r.curves);
    x = [...new Set(with_.flatMap((r) => r.curves.iterations))].sort((a, b) => a - b);
    with_.forEach((r, i) => {
      const at = new Map(r.curves.iterations.map((it, j) => [it, j]));
      const series = space === "global" ? r.curves.global : r.curves.spaces[space] || [];
      lines.push({
        label: r.label,
        colour: PALETTE[i % PALETTE.length],
        values: x.map((it) => (at.has(it) ? series[at.get(it)] : null)),
      });
    });
  } else {
    x = [...new Set(data.experiments.flatMap((e) => e.curves.iterations))].sort((a, b) => a - b);
    let n = 0;
    for (const e of data.experiments) {
      const at = new Map(e.curves.iterations.map((it, j) => [it, j]));
      for (const [algo, c] of Object.entries(e.curves.algorithms)) {
        const ms = space === "global" ? c.global : c.spaces[space];
        if (!ms) continue;
        const pick = (arr) => x.map((it) => (at.has(it) ? arr[at.get(it)] : null));
        const mean = pick(ms.mean),
          std = pick(ms.std);
        lines.push({
          label: `${e.label} · ${algo} (${c.runs})`,
          colour: PALETTE[n++ % PALETTE.length],
          values: mean,
          lo: mean.map((m, i) => (m === null || std[i] === null ? null : m - std[i])),
          hi: mean.map((m, i) => (m === null || std[i] === null ? null : m + std[i])),
        });
      }
    }
  }
  if (!lines.length || !x.length) {
    empty("compare", node, "None of these has finished yet.");
    return;
  }
  lineChart("compare", node, {
    x,
    lines,
    xLabel: "iteration (episodes)",
    height: 360,
    yLabel:
      space === "global" ? "mean error over spaces (world units)" : `${space} error (world units)`,
  });
}

function show(v) {
  if (v === null || v === undefined) return "–";
  if (Array.isArray(v))
    return v.map((x) => (typeof x === "number" ? fmt(x, 6) : String(x))).join(", ");
  if (typeof v === "object") return JSON.stringify(v);
  return typeof v === "number" ? fmt(v, 6) : String(v);
}

function drawSettings() {
  const items = data[kind];
  const t = document.getElementById("cmp-settings");
  t.tHead.replaceChildren(
    el(
      "tr",
      {},
      el("th", { scope: "col" }, "setting"),
      ...items.map((x) => el("th", { scope: "col" }, x.label)),
    ),
  );
  const rows = data.settings.filter((r) => r.differs || !onlyDiff.checked);
  t.tBodies[0].replaceChildren(
    ...rows.map((r) =>
      el(
        "tr",
        { class: r.differs ? "differs" : null, dataset: { path: r.path } },
        el("th", { scope: "row" }, r.path),
        ...r.values.map((v) => el("td", {}, show(v))),
      ),
    ),
  );
  const n = data.settings.filter((r) => r.differs).length;
  document.getElementById("diff-count").textContent =
    `${n} of ${data.settings.length} settings differ (highlighted).`;
}

async function load() {
  if (!ids) {
    status.textContent =
      "Nothing to compare: tick runs on the Runs page (or experiments on Experiments) " +
      "and press Compare.";
    return;
  }
  try {
    data = await api(`/api/compare?${kind}=${encodeURIComponent(ids)}`);
  } catch (e) {
    status.textContent = `Cannot compare: ${e.message}`;
    return;
  }
  const items = data[kind];
  document.getElementById("cmp-what").textContent = `${items.length} ${kind}`;
  document
    .getElementById("cmp-items")
    .replaceChildren(
      ...items.map((x) =>
        el(
          "li",
          {},
          el("a", { href: kind === "runs" ? `/runs/${x.id}` : `/experiments/${x.id}` }, x.label),
          kind === "runs"
            ? ` — ${x.status}${x.experiment_name ? `, experiment ${x.experiment_name}` : ""}`
            : "",
        ),
      ),
    );
  status.textContent =
    kind === "runs"
      ? "Each run's own curves."
      : "Each experiment's mean per algorithm, shaded ± one std over its runs.";
  drawCurves();
  drawSettings();
  hook.compare = data;
  root.dataset.loaded = "true";
}

spaceSelect.addEventListener("change", () => data && drawCurves());
onlyDiff.addEventListener("change", () => data && drawSettings());
document.getElementById("copy-link").addEventListener("click", async () => {
  const out = document.getElementById("copy-status");
  try {
    await navigator.clipboard.writeText(location.href);
    out.textContent = "Link copied.";
  } catch {
    out.textContent = location.href;
  }
});
load();
