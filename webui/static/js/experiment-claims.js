// The experiment page's "Claims" section: the verdicts of /api/experiments/{id}/claims per
// IM-PB cell (docs/model.md, "Reading the claims"), each with its p and comparison count. The
// claims are the paper's: the section is shown only when the experiment's world declares them
// (the arm; the page context's worlds), and removed for any other world.

import { api, context, el, fmt, plural, poll } from "./common.js";
import { hook } from "./hooks.js";
import { count } from "./numbers.js";

const root = document.getElementById("experiment");
const id = Number(root.dataset.experimentId);
const section = document.getElementById("claims-section");
const status = document.getElementById("claims-status");
const holder = document.getElementById("claims-cells");
let last = null;

const VERDICT = { true: "holds", false: "does not hold", null: "not judged" };
const cellText = (cell) =>
  Object.keys(cell).length
    ? Object.entries(cell)
        .map(([k, v]) => `${k.split(".").pop()}=${Array.isArray(v) ? v.join(" ") : v}`)
        .join(", ")
    : "the experiment's one cell";
const pText = (c) =>
  c.test === "exact" ? "exact (zero variance)" : c.p === null ? "p n/a" : `p = ${fmt(c.p)}`;

function verdictCell(holds) {
  const key = String(holds);
  return el(
    "td",
    {
      class: `verdict ${key === "true" ? "good" : key === "false" ? "bad" : "muted"}`,
      dataset: { holds: key },
    },
    VERDICT[key],
  );
}

function claimsTable(claims) {
  const body = claims.map((c) =>
    el(
      "tr",
      { dataset: { claim: c.claim } },
      el("th", { scope: "row" }, `${c.claim}. ${c.text}`),
      verdictCell(c.holds),
      el("td", { class: "num" }, c.comparisons),
      el("td", { class: "detail" }, c.detail),
    ),
  );
  return el(
    "table",
    { class: "data claims" },
    el(
      "thead",
      {},
      el(
        "tr",
        {},
        el("th", {}, "Claim"),
        el("th", {}, "Verdict"),
        el("th", {}, "Comparisons"),
        el("th", {}, "Numbers"),
      ),
    ),
    el("tbody", {}, ...body),
  );
}

// Claim 2 as a matrix: IM-PB against each other algorithm, per space, at the last iteration.
function claim2Table(two) {
  if (!two.per_space) return null;
  const keys = Object.keys(two.per_space);
  const others = two.per_space[keys[0]].pairs.map((p) => p.b);
  const rows = keys.map((k) =>
    el(
      "tr",
      { dataset: { space: k } },
      el("th", { scope: "row" }, k),
      ...two.per_space[k].pairs.map((p) =>
        el(
          "td",
          {
            class: `pair ${p.verdict === "beats" ? "good" : p.verdict === "loses" ? "bad" : ""}`,
            dataset: { b: p.b, verdict: p.verdict },
          },
          `${p.verdict} (${pText(p)})`,
        ),
      ),
      el("td", {}, two.per_space[k].counts ? "yes" : "no"),
      el("td", { class: "num" }, two.per_space[k].never_beaten_from ?? "–"),
    ),
  );
  return el(
    "table",
    { class: "data compact claim2" },
    el(
      "caption",
      { class: "muted" },
      `Claim 2 at iteration ${two.iteration}: IM-PB against each other algorithm`,
    ),
    el(
      "thead",
      {},
      el(
        "tr",
        {},
        el("th", {}, "space"),
        ...others.map((o) => el("th", {}, `vs ${o}`)),
        el("th", {}, "counts"),
        el("th", {}, "never beaten from"),
      ),
    ),
    el("tbody", {}, ...rows),
  );
}

// Claim 2's two readings (strict, and without the world's first space), each with its verdict,
// the spaces it judges, where it fails, and every pair's p per space and global.
const pOnly = (p) => (p === null ? "p n/a" : `p = ${fmt(p)}`);

function claim2Readings(two) {
  if (!two.readings) return null;
  const rows = two.readings.map((r) =>
    el(
      "tr",
      { dataset: { reading: r.name } },
      el("th", { scope: "row" }, r.name),
      verdictCell(r.holds),
      el("td", {}, r.spaces.join(", ") || "none"),
      el("td", {}, r.fails_on.join(", ") || "–"),
      el("td", {}, r.globally ? "yes" : "no"),
      el(
        "td",
        { class: "detail p-values" },
        Object.entries(r.p)
          .map(
            ([k, ps]) =>
              `${k}: ` +
              Object.entries(ps)
                .map(([b, p]) => `${b} ${pOnly(p)}`)
                .join(", "),
          )
          .join("; "),
      ),
    ),
  );
  return el(
    "table",
    { class: "data compact claim2-readings" },
    el("caption", { class: "muted" }, "Claim 2, two readings: every space, and all but the first"),
    el(
      "thead",
      {},
      el(
        "tr",
        {},
        el("th", {}, "reading"),
        el("th", {}, "verdict"),
        el("th", {}, "spaces judged"),
        el("th", {}, "fails on"),
        el("th", {}, "beats all three globally"),
        el("th", {}, "p of IM-PB against each"),
      ),
    ),
    el("tbody", {}, ...rows),
  );
}

function comparedText(compared) {
  return (
    "Compared with " +
    Object.entries(compared)
      .map(([a, c]) =>
        c.cell === null
          ? `${a}: none (${c.why})`
          : `${a} (${Object.keys(c.cell).length ? cellText(c.cell) : "its one cell"}, ` +
            `${c.runs} runs)`,
      )
      .join("; ") +
    "."
  );
}

// The experiment's size against the paper's, and what its seeds let Welch's test see: a verdict
// from 2 seeds and 2,000 iterations is not the paper's from 5 and 25,000.
function contextText(c) {
  const its = c.iterations.map(count).join(" | ");
  const size =
    `This experiment: ${its} iterations × ${plural(c.seeds, "seed")}; ` +
    `the paper's: ${count(c.paper_iterations)} × ${c.paper_seeds}.`;
  const power =
    c.smallest_detectable === null
      ? " With one seed a side there is no test: every verdict is n/a."
      : ` With ${c.seeds} seeds a side, Welch's test can reach p < 0.05 only for a difference` +
        ` of at least ${fmt(c.smallest_detectable, 2)} standard deviations of the runs` +
        ` (with the paper's ${c.paper_seeds}: ${fmt(c.paper_smallest_detectable, 2)}).`;
  const reading = c.smaller_than_paper
    ? " A claim that does not hold here may only mean the experiment is too small to tell;" +
      " it does not contradict the paper."
    : "";
  return size + power + reading;
}

function render(data) {
  const ctx = document.getElementById("claims-context");
  ctx.textContent = contextText(data.context);
  ctx.classList.toggle("warn", data.context.smaller_than_paper);
  if (!data.cells.length) {
    status.textContent = "No finished IM-PB run yet: the claims are judged on IM-PB's cells.";
    holder.replaceChildren();
    return;
  }
  status.textContent = `${plural(data.cells.length, "IM-PB cell")} judged.`;
  holder.replaceChildren(
    ...data.cells.map((cell, i) =>
      el(
        "details",
        { class: "claims-cell", open: i === 0, dataset: { cellKey: cell.cell_key } },
        el(
          "summary",
          {},
          `IM-PB · ${cellText(cell.cell)} (${cell.runs} runs): `,
          ...cell.claims.flatMap((c) => [
            " ",
            el(
              "span",
              { class: `badge ${c.holds === true ? "good" : c.holds === false ? "bad" : "muted"}` },
              `${c.claim} ${VERDICT[String(c.holds)]}`,
            ),
          ]),
        ),
        el("p", { class: "muted compared" }, comparedText(cell.compared)),
        el("div", { class: "table-wrap" }, claimsTable(cell.claims)),
        el("div", { class: "table-wrap" }, claim2Table(cell.claims[1])),
        el("div", { class: "table-wrap" }, claim2Readings(cell.claims[1])),
      ),
    ),
  );
}

async function refresh() {
  const data = await api(`/api/experiments/${id}/claims`);
  const text = JSON.stringify(data);
  if (text !== last) {
    last = text;
    render(data);
    hook.claims = data;
  }
  return true;
}

// A stored experiment that names no world is of the default one, the arm (worker/settings.py).
const worldOf = (exp) => exp.settings?.world_name || "arm";

async function start() {
  const exp = await api(`/api/experiments/${id}`);
  const world = (context.worlds || []).find((w) => w.name === worldOf(exp));
  if (!world?.claims) {
    section.remove();
    hook.claims = null;
    return;
  }
  section.hidden = false;
  poll(refresh, 5000);
}

start().catch((e) => console.error(e));
