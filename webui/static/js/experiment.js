// Experiment page: the paper's figures for one sweep (mean and a chosen spread per algorithm over
// its finished runs), the running runs' curves as they grow (dashed), histograms, final errors.
// Refreshes while runs are still queued or running.
"use strict";

(function () {
  const { api, el, fmt, fillSettings, poll, context } = window.impb;
  const { lineChart, barChart, empty } = window.impbChart;
  const root = document.getElementById("experiment");
  const id = Number(root.dataset.experimentId);
  const HIST_SPACES = ["Omega0", "Omega1", "Omega2"];
  const spaceLabel = Object.fromEntries(context.spaces.map((s) => [s.name, s.label]));

  // Values of `its` mapped onto the sorted union `x` (null where a series has no point).
  function onto(x, its, values) {
    const at = new Map(its.map((it, i) => [it, values[i]]));
    return x.map((v) => (at.has(v) ? at.get(v) : null));
  }

  function drawCurves(curves, live, cap) {
    const algos = Object.keys(curves.algorithms);
    const xs = new Set(curves.iterations);
    for (const r of live) for (const it of r.curves.iterations) xs.add(it);
    const x = [...xs].sort((a, b) => a - b);
    const targets = [["global", null], ...context.spaces.map((s) => [s.name, s.name])];
    for (const [key, space] of targets) {
      const node = document.getElementById(`chart-${key}`);
      if (!x.length || (!algos.length && !live.length)) {
        empty(`curve-${key}`, node, "No curve yet: the lines appear as the runs evaluate (the first at iteration 0).");
        continue;
      }
      const lines = algos.map((a) => {
        const ms = space ? curves.algorithms[a].spaces[space] : curves.algorithms[a].global;
        const colour = window.impbChart.colour(a, algos.indexOf(a));
        const label = `${a} (${curves.algorithms[a].runs})`;
        if (!ms) return { label, colour, values: x.map(() => null) };
        const m = (v) => onto(x, curves.iterations, v);
        return { label, colour, values: m(ms.mean),
          stats: { std: m(ms.std), count: ms.count ? m(ms.count) : null, min: ms.min ? m(ms.min) : null, max: ms.max ? m(ms.max) : null } };
      });
      for (const r of live) {
        const values = space ? r.curves.spaces[space] : r.curves.global;
        if (!values) continue;
        lines.push({ label: `${r.algorithm} seed ${r.seed} #${r.id}`, colour: window.impbChart.colour(r.algorithm, 0),
          values: onto(x, r.curves.iterations, values), running: true });
      }
      lineChart(`curve-${key}`, node, {
        x, lines, xLabel: "iteration (episodes)", group: "curves", logX: true,
        clip: cap !== undefined ? [0, cap] : undefined,
        yLabel: space ? "error (raw units)" : "mean error over spaces (raw units)",
        height: key === "global" ? 320 : 240, compact: key !== "global",
      });
    }
  }

  function drawHistograms(hists) {
    const grid = document.getElementById("hist-grid");
    if (!grid.children.length) {
      for (const s of HIST_SPACES) {
        grid.append(el("figure", {}, el("figcaption", {}, `${s}: ${spaceLabel[s] || ""}`),
          el("div", { class: "chart", id: `hist-${s}`, role: "img", "aria-label": `policy sizes for ${s}` })));
      }
    }
    const algos = Object.keys(hists.algorithms);
    for (const s of HIST_SPACES) {
      const node = document.getElementById(`hist-${s}`);
      const withData = algos.filter((a) => hists.algorithms[a].spaces[s]);
      if (!withData.length) { empty(`hist-${s}`, node, "No analysis yet: it is made at the end of each run."); continue; }
      const maxSize = Math.max(...withData.map((a) => Math.max(0, ...hists.algorithms[a].spaces[s].sizes)));
      const cats = Array.from({ length: maxSize }, (_, i) => i + 1);
      const groups = withData.map((a) => {
        const h = hists.algorithms[a].spaces[s];
        const bySize = Object.fromEntries(h.sizes.map((k, i) => [k, h.fraction[i]]));
        return { label: a, colour: window.impbChart.colour(a, algos.indexOf(a)), values: cats.map((k) => bySize[k] || 0) };
      });
      barChart(`hist-${s}`, node, { cats, groups, xLabel: "policy size (primitives)", yLabel: "fraction of goals" });
    }
  }

  // One number format for the whole table (3 decimals, raw units), the lowest mean of each
  // column marked as the best.
  function drawFinal(curves) {
    const table = document.getElementById("final-table");
    const algos = Object.keys(curves.algorithms);
    const names = context.spaces.map((s) => s.name);
    table.tHead.replaceChildren(el("tr", {}, el("th", { scope: "col" }, "Algorithm"),
      el("th", { scope: "col", class: "num" }, "runs"),
      ...names.map((n) => el("th", { scope: "col", class: "num", title: spaceLabel[n] }, n)),
      el("th", { scope: "col", class: "num" }, "global")));
    const last = curves.iterations.length - 1;
    const f3 = (v) => (v === null || v === undefined ? "–" : v.toFixed(3));
    const pick = (a, n) => (n === "global" ? curves.algorithms[a].global : curves.algorithms[a].spaces[n]);
    const best = {};
    for (const n of [...names, "global"]) {
      const means = algos.map((a) => { const ms = pick(a, n); return ms && last >= 0 ? ms.mean[last] : null; });
      const ok = means.filter((v) => v !== null && v !== undefined);
      best[n] = algos.length > 1 && ok.length ? Math.min(...ok) : null;
    }
    const cell = (a, n) => {
      const ms = pick(a, n);
      if (!ms || last < 0 || ms.mean[last] === null) return el("td", { class: "num" }, "–");
      const text = `${f3(ms.mean[last])} ± ${f3(ms.std[last])}`;
      const isBest = best[n] !== null && ms.mean[last] === best[n];
      return el("td", { class: isBest ? "num best" : "num", title: isBest ? "lowest final error" : null },
        isBest ? el("strong", {}, text) : text, isBest ? el("span", { class: "sr-only" }, " (best)") : null);
    };
    table.tBodies[0].replaceChildren(...algos.map((a) => {
      const c = curves.algorithms[a];
      return el("tr", { dataset: { algorithm: a } }, el("th", { scope: "row" }, a), el("td", { class: "num" }, c.runs),
        ...names.map((n) => cell(a, n)), cell(a, "global"));
    }));
    if (!algos.length) table.tBodies[0].replaceChildren(el("tr", {}, el("td", { colspan: names.length + 3 }, "No finished run yet: the table fills in as runs finish.")));
    table.caption?.remove();
    if (last >= 0) table.prepend(el("caption", { class: "muted" }, `at iteration ${curves.iterations[last].toLocaleString("en-US")}; mean ± std over seeds (raw units); bold: the lowest`));
  }

  async function liveRuns() {
    const page = await api(`/api/runs?experiment_id=${id}&status=running&limit=100`);
    const out = await Promise.all(page.items.map(async (r) => {
      try { return { ...r, curves: await api(`/api/runs/${r.id}/curves`) }; } catch (e) { if (e.status === 404) return null; throw e; }
    }));
    return out.filter(Boolean);
  }

  let shownDone = -1;
  let shownLive = "";
  let data = null;
  async function refresh() {
    const exp = await api(`/api/experiments/${id}`);
    document.getElementById("exp-name").textContent = exp.name;
    document.title = `${exp.name} · impb-lab`;
    document.getElementById("exp-description").textContent = exp.description;
    const c = exp.status_counts || {};
    const total = Object.values(c).reduce((a, b) => a + b, 0);
    const done = c.succeeded || 0;
    document.getElementById("exp-status").textContent =
      `${exp.algorithms.join(", ")} × ${exp.seeds.length} seed${exp.seeds.length === 1 ? "" : "s"}: ` +
      `${done} of ${total} runs finished` + ["running", "queued", "failed", "cancelled"].filter((s) => c[s]).map((s) => `, ${c[s]} ${s}`).join("");
    fillSettings(document.querySelector("#settings-table tbody"), exp.settings);
    const live = c.running ? await liveRuns() : [];
    const liveKey = live.map((r) => `${r.id}:${r.curves.iterations.length}`).join(",");
    const cap = (exp.settings && exp.settings.evaluation && exp.settings.evaluation.unreached_error) ?? context.unreached_error;
    if (done !== shownDone) {
      const [curves, hists] = await Promise.all([
        api(`/api/experiments/${id}/curves`), api(`/api/experiments/${id}/histograms`)]);
      data = { curves, hists };
      drawHistograms(hists);
      drawFinal(curves);
      shownDone = done;
      shownLive = null;
    }
    if (liveKey !== shownLive) {
      drawCurves(data.curves, live, cap);
      shownLive = liveKey;
    }
    window.impbExperiment = { curves: data.curves, hists: data.hists, experiment: exp, live };
    root.dataset.loaded = "true";
    root.dataset.live = String(live.length);
    return Boolean(c.queued || c.running);
  }

  poll(refresh, 3000);
})();
