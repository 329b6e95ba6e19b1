// Experiment page: the paper's figures for one sweep (mean ± std per algorithm), histograms,
// final errors. Refreshes while runs are still queued or running.
"use strict";

(function () {
  const { api, el, fmt, fillSettings, poll, context } = window.impb;
  const { lineChart, barChart, empty } = window.impbChart;
  const root = document.getElementById("experiment");
  const id = Number(root.dataset.experimentId);
  const HIST_SPACES = ["Omega0", "Omega1", "Omega2"];
  const spaceLabel = Object.fromEntries(context.spaces.map((s) => [s.name, s.label]));

  function band(ms) {
    const lo = ms.mean.map((m, i) => (m === null || ms.std[i] === null ? null : m - ms.std[i]));
    const hi = ms.mean.map((m, i) => (m === null || ms.std[i] === null ? null : m + ms.std[i]));
    return { lo, hi };
  }

  function drawCurves(curves) {
    const algos = Object.keys(curves.algorithms);
    const x = curves.iterations;
    const targets = [["global", null], ...context.spaces.map((s) => [s.name, s.name])];
    for (const [key, space] of targets) {
      const node = document.getElementById(`chart-${key}`);
      if (!x.length || !algos.length) { empty(`curve-${key}`, node, "No finished run yet."); continue; }
      const lines = algos.map((a) => {
        const ms = space ? curves.algorithms[a].spaces[space] : curves.algorithms[a].global;
        if (!ms) return { label: a, values: x.map(() => null) };
        return { label: `${a} (${curves.algorithms[a].runs})`, colour: window.impbChart.colour(a, algos.indexOf(a)), values: ms.mean, ...band(ms) };
      });
      lineChart(`curve-${key}`, node, {
        x, lines, xLabel: "iteration (episodes)",
        yLabel: space ? "error (mean distance, world units)" : "mean error over spaces (world units)",
        height: key === "global" ? 320 : 240,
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
      if (!withData.length) { empty(`hist-${s}`, node, "No analysis yet."); continue; }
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

  function drawFinal(curves) {
    const table = document.getElementById("final-table");
    const algos = Object.keys(curves.algorithms);
    const names = context.spaces.map((s) => s.name);
    table.tHead.replaceChildren(el("tr", {}, el("th", { scope: "col" }, "Algorithm"),
      el("th", { scope: "col", class: "num" }, "runs"),
      ...names.map((n) => el("th", { scope: "col", class: "num", title: spaceLabel[n] }, n)),
      el("th", { scope: "col", class: "num" }, "global")));
    const last = curves.iterations.length - 1;
    const cell = (ms) => {
      if (!ms || last < 0 || ms.mean[last] === null) return el("td", { class: "num" }, "–");
      return el("td", { class: "num" }, `${fmt(ms.mean[last])} ± ${fmt(ms.std[last], 2)}`);
    };
    table.tBodies[0].replaceChildren(...algos.map((a) => {
      const c = curves.algorithms[a];
      return el("tr", { dataset: { algorithm: a } }, el("th", { scope: "row" }, a), el("td", { class: "num" }, c.runs),
        ...names.map((n) => cell(c.spaces[n])), cell(c.global));
    }));
    if (!algos.length) table.tBodies[0].replaceChildren(el("tr", {}, el("td", {}, "No finished run yet.")));
    table.caption?.remove();
    if (last >= 0) table.prepend(el("caption", { class: "muted" }, `at iteration ${curves.iterations[last]}; mean ± std over seeds`));
  }

  let shownDone = -1;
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
    if (done !== shownDone) {
      const [curves, hists] = await Promise.all([
        api(`/api/experiments/${id}/curves`), api(`/api/experiments/${id}/histograms`)]);
      drawCurves(curves);
      drawHistograms(hists);
      drawFinal(curves);
      shownDone = done;
      window.impbExperiment = { curves, hists, experiment: exp };
    }
    root.dataset.loaded = "true";
    return Boolean(c.queued || c.running);
  }

  poll(refresh, 3000);
})();
