// Launch page: build ExperimentCreate from the form; show the API's 422 errors at their fields.

import { api, friendlyMessage } from "./common.js";
import { chosenAlgorithms } from "./launch-choices.js";
import { values as gridValues } from "./launch-grid.js";

const form = document.getElementById("launch");
const status = document.getElementById("launch-status");
const formError = document.getElementById("err-form");

const idOf = (path) => path.replaceAll(".", "-");

// A typed value, or the raw text when it does not parse (the server then says what is wrong).
function parseNumber(text, kind) {
  const t = text.trim();
  if (t === "") return t;
  const n = Number(t);
  if (!Number.isFinite(n)) return t;
  if (kind === "int" && !Number.isInteger(n)) return t;
  return n;
}

function fieldValue(input) {
  const kind = input.dataset.kind;
  if (kind === "bool") return input.checked;
  if (kind === "int" || kind === "float") return parseNumber(input.value, kind);
  if (kind === "int-list" || kind === "float-list") {
    const t = input.value.trim();
    if (t === "") return [];
    return t
      .split(/[\s,;]+/)
      .filter(Boolean)
      .map((x) => parseNumber(x, kind === "int-list" ? "int" : "float"));
  }
  return input.value;
}

function setPath(obj, path, value) {
  const keys = path.split(".");
  let o = obj;
  for (const k of keys.slice(0, -1)) o = o[k] = o[k] || {};
  o[keys[keys.length - 1]] = value;
}

function parseSeeds(text) {
  const t = text.trim();
  if (/^\d+$/.test(t)) {
    const n = Number(t);
    if (n < 1 || n > 10000) throw new Error("a count of seeds must lie in 1..10000");
    return Array.from({ length: n }, (_, i) => i);
  }
  const parts = t.split(/[\s,;]+/).filter(Boolean);
  if (!parts.length) throw new Error("give a count of seeds or a list of them");
  if (parts.length === 1 && t.includes(",") === false)
    throw new Error("not a count or a list of seeds");
  return parts.map((p) => {
    if (!/^\d+$/.test(p))
      throw new Error(`${JSON.stringify(p)} is not a seed (a whole number ≥ 0)`);
    return Number(p);
  });
}

function clearErrors() {
  formError.hidden = true;
  formError.textContent = "";
  for (const p of form.querySelectorAll("p.error")) {
    p.hidden = true;
    p.textContent = "";
  }
  for (const n of form.querySelectorAll("[aria-invalid]")) n.removeAttribute("aria-invalid");
}

// Show msg at the field of `path` (the longest known prefix), else at the form's top; the
// message names the field ("gamma must be greater than 0"), in plain words.
function showError(path, raw) {
  const parts = path.split(".");
  for (let n = parts.length; n > 0; n--) {
    const p = parts.slice(0, n).join(".");
    const box = document.getElementById(`err-${idOf(p)}`);
    if (box) {
      const field = form.querySelector(`[data-path="${CSS.escape(p)}"]`);
      const extra = parts.slice(n).join(".");
      const name = [field?.dataset.label ? field.dataset.label : parts[n - 1], extra]
        .filter(Boolean)
        .join(".");
      const msg = `${name} ${friendlyMessage(raw)}`;
      box.textContent = box.textContent ? `${box.textContent}; ${msg}` : msg;
      box.hidden = false;
      const input = form.querySelector(`[data-path="${CSS.escape(p)}"]`);
      if (input) input.setAttribute("aria-invalid", "true");
      return input || box;
    }
  }
  const msg = friendlyMessage(raw);
  formError.textContent = formError.textContent
    ? `${formError.textContent}; ${path}: ${msg}`
    : `${path ? `${path}: ` : ""}${msg}`;
  formError.hidden = false;
  return formError;
}

function body() {
  const errors = [];
  const out = {
    name: form.elements.name.value.trim(),
    description: form.elements.description.value,
    algorithms: chosenAlgorithms(form),
    settings: {},
    grid: {},
  };
  try {
    out.seeds = parseSeeds(form.elements.seeds.value);
  } catch (e) {
    errors.push(["seeds", e.message]);
  }
  for (const input of form.querySelectorAll("[data-kind]")) {
    // Not a setting of the chosen algorithms or world (launch-choices.js): not sent.
    if (input.disabled) continue;
    // A list of values makes the field a factor of the grid: "1.2, 1.5" for a number,
    // "0, 1 | 0, 1, 2" for a list setting (launch-grid.js).
    const values = gridValues(input, parseNumber);
    if (values) {
      out.grid[input.dataset.path.replace(/^settings\./, "")] = values;
      continue;
    }
    const value = fieldValue(input);
    const dflt = JSON.parse(input.dataset.default);
    if (JSON.stringify(value) === JSON.stringify(dflt)) continue;
    setPath(out, input.dataset.path, value);
  }
  return { out, errors };
}

form.addEventListener("submit", async (ev) => {
  ev.preventDefault();
  clearErrors();
  const { out, errors } = body();
  if (errors.length) {
    const first = errors.map(([p, m]) => showError(p, m))[0];
    if (first?.focus) first.focus();
    return;
  }
  const button = document.getElementById("submit");
  button.disabled = true;
  status.textContent = "Launching…";
  try {
    const exp = await api("/api/experiments", { method: "POST", json: out });
    status.textContent = `Experiment ${exp.id} queued with ${exp.runs.length} runs.`;
    location.assign(
      Object.keys(out.grid).length ? `/experiments/${exp.id}` : `/runs?experiment_id=${exp.id}`,
    );
  } catch (e) {
    status.textContent = "";
    let first = null;
    const detail = e.body?.detail;
    if (Array.isArray(detail)) {
      for (const d of detail) {
        const loc = (d.loc || []).filter((x) => x !== "body" && typeof x === "string");
        const node = showError(loc.join("."), d.msg);
        first = first || node;
      }
    } else if (/^grid\./.test(e.message)) {
      // a grid's value: shown at its field
      const m = /^grid\.([\w.]+)(\[\d+\])?: (.*)$/s.exec(e.message);
      first = m ? showError(`settings.${m[1]}`, m[3]) : showError("", e.message);
    } else {
      const m = /^([\w. x]+): (.*)$/s.exec(e.message);
      first = m && !m[1].includes(" ") ? showError(m[1], m[2]) : showError("", e.message);
    }
    if (first?.focus) first.focus();
  } finally {
    button.disabled = false;
  }
});

form.addEventListener("reset", () => setTimeout(clearErrors, 0));
