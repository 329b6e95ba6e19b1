// The cells ticked in the experiment page's table By cell (experiment-cells.js), which the
// page's other figures (experiment.js) follow: a grid's settings are never pooled under one
// algorithm's curve. A change is announced with the event CELLS_SHOWN on the document.
import { hook } from "./hooks.js";

export const CELLS_SHOWN = "impb:cells-shown";
let current = null;

// selection: {keys, rows, curves, label(row), colourOf(key)}.
export function announce(selection) {
  current = selection;
  hook.cellsShown = selection;
  document.dispatchEvent(new CustomEvent(CELLS_SHOWN));
}

// The selection last announced, or null before the table's first draw.
export function cellsShown() {
  return current;
}
