// The launch form's grid: a field given several values ("1.2, 1.5"; list settings "0, 1 | 0, 1, 2")
// becomes a factor of the grid. Shows how many runs the grid makes before anything is sent,
// with the rule the server applies: cells an algorithm does not tell apart are one run for it.
import { plural } from "./common.js";

// A field's grid values (parsed by parseNumber(text, kind)), or null when it holds one value.
export function values(input, parseNumber) {
  const kind = input.dataset.kind;
  const text = input.value.trim();
  if (kind === "int" || kind === "float") {
    if (!/[,;]/.test(text)) return null;
    const parts = text.split(/[\s,;]+/).filter(Boolean);
    return parts.length > 1 ? parts.map((p) => parseNumber(p, kind)) : null;
  }
  if (kind === "int-list" || kind === "float-list") {
    if (!text.includes("|")) return null;
    const one = kind === "int-list" ? "int" : "float";
    return text.split("|").map((part) =>
      part
        .trim()
        .split(/[\s,;]+/)
        .filter(Boolean)
        .map((x) => parseNumber(x, one)),
    );
  }
  return null;
}

function readBy(reads, algorithm, path) {
  const [section, name] = path.split(".");
  return section !== "learner" || (reads[algorithm] || []).includes(name);
}

function update(form, reads, preview) {
  const grid = {};
  for (const input of form.querySelectorAll("[data-kind]")) {
    const v = input.disabled ? null : values(input, (x) => x);
    const field = input.closest(".field");
    if (field) field.classList.toggle("factor", !!v);
    if (v) grid[input.dataset.path.replace(/^settings\./, "")] = v;
  }
  const algorithms = [...form.querySelectorAll('input[name="algorithms"]:checked')].map(
    (i) => i.value,
  );
  const seedText = form.elements.seeds.value.trim();
  const seeds = /^\d+$/.test(seedText)
    ? Number(seedText)
    : seedText.split(/[\s,;]+/).filter(Boolean).length;
  const paths = Object.keys(grid);
  if (!paths.length) {
    preview.textContent = "";
    return;
  }
  const cells = paths.reduce((n, p) => n * grid[p].length, 1);
  const runs =
    seeds *
    algorithms.reduce(
      (n, a) =>
        n + paths.filter((p) => readBy(reads, a, p)).reduce((m, p) => m * grid[p].length, 1),
      0,
    );
  const factors = paths.map((p) => `${p} (${grid[p].length})`).join(" × ");
  preview.textContent =
    `Grid: ${factors} = ${plural(cells, "cell")}; ` +
    `with ${plural(algorithms.length, "algorithm")} × ${plural(seeds, "seed")}: ` +
    plural(runs, "run") +
    (runs < cells * algorithms.length * seeds
      ? " (cells an algorithm does not tell apart are one run)"
      : "") +
    (runs > 10000 ? " — over the 10,000 limit" : "");
}

const form = document.getElementById("launch");
const preview = document.getElementById("grid-preview");
if (form && preview) {
  const reads = JSON.parse(form.dataset.reads || "{}");
  const refresh = () => update(form, reads, preview);
  form.addEventListener("input", refresh);
  form.addEventListener("change", refresh);
  form.addEventListener("reset", () => setTimeout(refresh, 0));
  refresh();
}
