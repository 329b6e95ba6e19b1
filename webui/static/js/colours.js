// The dashboard's chart colours, in one place: the palette lines take in order, each
// algorithm's own colour (the same on every page), and the strategies' colours.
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

export const ALGORITHM_COLOURS = {
  RandomPolicy: "#495057",
  "SAGG-RIAC": "#2b8a3e",
  "Random-PB": "#d9480f",
  "IM-PB": "#1f5fbf",
};

// The run page's "Strategy chosen" layers, in the order /choices lists them.
export const STRATEGY_COLOURS = ["#495057", "#1f5fbf", "#d9480f"];
// Lines that are not an algorithm's: a run's global error, its iterations with no goal.
export const GLOBAL_COLOUR = "#000000";
export const NO_GOAL_COLOUR = "#adb5bd";

// An algorithm's own colour, else the palette's i-th.
export function colour(name, i) {
  return ALGORITHM_COLOURS[name] || PALETTE[i % PALETTE.length];
}
