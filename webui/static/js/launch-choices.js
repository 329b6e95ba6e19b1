// The launch form's plugin choices: every installed learner with its colour (colours.js), the
// world (a choice when several are installed), and which fields the choice makes settings. A
// learner field is sent only when one of the chosen algorithms has it (its data-learners), a
// world field only when the chosen world has it (data-worlds): the server refuses the others.
// A field that is not a setting of the choice is disabled, which the form's body and the grid
// preview skip; a learner needing what the chosen world does not offer cannot be chosen; the
// analysed spaces become the chosen world's.
import { ALGORITHM_COLOURS } from "./colours.js";
import { context } from "./common.js";

const owners = (input, key) => (input.dataset[key] ? JSON.parse(input.dataset[key]) : null);

export function chosenAlgorithms(form) {
  return [...form.querySelectorAll('input[name="algorithms"]:checked')].map((i) => i.value);
}

function chosenWorld(form) {
  const select = form.querySelector('[data-path="settings.world_name"]');
  return select ? select.value : (context.worlds || [])[0]?.name;
}

// The analysed spaces follow the chosen world's own (the form's default is the first world's).
function analysedSpaces(form, decl) {
  const input = form.querySelector('[data-path="settings.evaluation.analysis_spaces"]');
  if (input && decl?.analysis_spaces?.length) input.value = decl.analysis_spaces.join(", ");
}

let shownWorld = null;
export function update(form, worlds) {
  const world = chosenWorld(form);
  const chosen = worlds.find((w) => w.name === world);
  if (shownWorld !== null && shownWorld !== world) analysedSpaces(form, chosen);
  shownWorld = world;
  const offers = new Set(chosen?.features || []);
  for (const box of form.querySelectorAll('input[name="algorithms"]')) {
    const missing = JSON.parse(box.dataset.needs || "[]").filter((f) => !offers.has(f));
    const label = box.closest("label");
    if (missing.length && !box.disabled) box.checked = false;
    box.disabled = missing.length > 0;
    label.title = missing.length
      ? `needs what the world ${world} does not offer: ${missing.join(", ")}`
      : label.dataset.title || label.title;
  }
  const algorithms = chosenAlgorithms(form);
  for (const input of form.querySelectorAll("[data-kind]")) {
    const learners = owners(input, "learners");
    const ws = owners(input, "worlds");
    const field = input.closest(".field");
    if (ws) {
      const own = ws.includes(world);
      input.disabled = !own;
      field.hidden = !own;
    } else if (learners) {
      input.disabled = !learners.some((a) => algorithms.includes(a));
      field.classList.toggle("not-chosen", input.disabled);
    }
  }
  const label = document.getElementById("world-label");
  const decl = (context.worlds || []).find((w) => w.name === world);
  if (label && decl) label.textContent = decl.label;
}

const form = document.getElementById("launch");
if (form) {
  for (const label of form.querySelectorAll("label[data-algorithm]")) {
    label.dataset.title = label.title;
    const swatch = label.querySelector(".swatch");
    swatch.dataset.colour = ALGORITHM_COLOURS[label.dataset.algorithm] || "";
    swatch.style.background = swatch.dataset.colour;
  }
  const worlds = JSON.parse(form.dataset.worlds || "[]");
  const refresh = () => update(form, worlds);
  form.addEventListener("change", refresh);
  form.addEventListener("reset", () =>
    setTimeout(() => {
      shownWorld = null;
      refresh();
    }, 0),
  );
  refresh();
}
