// The dashboard's chart colours, in one place: the palette lines take in order, each
// algorithm's own colour (the same on every page), and the strategies' colours.
import { context } from "./common.js";
import { isDark } from "./theme.js";

export const PALETTE = [
  "#1f5fbf",
  "#d9480f",
  "#2b8a3e",
  "#862e9c",
  "#c2255c",
  "#0b7285",
  "#5c940d",
  "#495057",
];

// Each installed learner's colour: the one its declaration gives (the page context, from the
// registry), else the palette's next colour no learner has taken, in the registry's order.
function learnerColours(learners) {
  const out = {};
  const taken = new Set(learners.map((l) => l.colour).filter(Boolean));
  const free = PALETTE.filter((c) => !taken.has(c));
  let next = 0;
  for (const l of learners) {
    if (l.colour) out[l.name] = l.colour;
    else {
      out[l.name] = free.length ? free[next % free.length] : PALETTE[next % PALETTE.length];
      next++;
    }
  }
  return out;
}

export const ALGORITHM_COLOURS = learnerColours(context.learners || []);

// The run page's "Strategy chosen" layers, in the order /choices lists them.
export const STRATEGY_COLOURS = ["#495057", "#1f5fbf", "#d9480f"];
// Lines that are not an algorithm's: a run's global error, its iterations with no goal.
// GLOBAL_COLOUR is a name more than a colour: charts.js draws it in the theme's ink.
export const GLOBAL_COLOUR = "#000000";
export const NO_GOAL_COLOUR = "#adb5bd";

// An algorithm's own colour, else the palette's i-th.
export function colour(name, i) {
  return ALGORITHM_COLOURS[name] || PALETTE[i % PALETTE.length];
}

// What a chart draws besides its series, in the page's theme (theme.js): axes and their text,
// the grid, and the global error's line (black on light, near-white on dark).
export function ink() {
  return isDark()
    ? { axis: "#c9d1de", grid: "rgba(255,255,255,0.12)", global: "#e3e8f1" }
    : { axis: "#1d2330", grid: "rgba(0,0,0,0.07)", global: "#000000" };
}
