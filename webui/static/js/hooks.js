// The dashboard's one global, window.impbTest: the state the browser tests (tests/webui) read
// to check what a page drew, kept in one object so that no other global is needed. The page
// scripts write to it and never read it back.
//   charts      every uPlot chart on the page by its key (charts.js)
//   arm         the world view's state: {steps, frame, done, trajectory, result} (run.js,
//               from the world's view module: docs/world-views.md)
//   cells       the experiment's cell table and curves (experiment-cells.js)
//   cellsShown  the cells ticked in the table By cell (cell-selection.js)
//   parallel    the parallel coordinates' axes, ranges brushed and rows inside them
//               (experiment-cells.js)
//   claims      the experiment's claims as last drawn, null when its world has none
//               (experiment-claims.js)
//   experiment  the experiment page's data as last drawn (experiment.js)
//   compare     the comparison page's data (compare.js)
//   docs        the Swagger UI instance of /docs (api-docs.js)
export const hook = { charts: {} };
window.impbTest = hook;
