// The dashboard's one number format, on every page: a measured value (an error, a rate, a
// setting) at three significant digits, switching to exponent notation outside [0.001, 100000)
// so a column of errors keeps its width; a count (iterations, runs, bytes) whole, grouped by
// thousands with commas whatever the browser's locale, so two pages never write one figure two
// ways. "–" stands for a value that is missing.

export const MISSING = "–";

// A measured value: 0.0123, 1.5, 2.35e-4.
export function fmt(v, digits = 3) {
  if (v === null || v === undefined || Number.isNaN(v)) return MISSING;
  if (typeof v !== "number") return String(v);
  if (!Number.isFinite(v)) return v > 0 ? "∞" : "−∞";
  if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5)) return v.toExponential(digits - 1);
  return Number(v.toPrecision(digits)).toString();
}

// A count: 25,000.
export function count(n) {
  if (n === null || n === undefined || !Number.isFinite(n)) return MISSING;
  return Math.round(n).toLocaleString("en-US");
}

// A share as a percentage: 12.5 %.
export function percent(share, digits = 3) {
  if (share === null || share === undefined || Number.isNaN(share)) return MISSING;
  return `${fmt(100 * share, digits)} %`;
}
