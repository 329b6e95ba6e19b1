// Rename, tag, annotate and delete, for experiments and runs: one dialog (a <dialog>, no
// inline handlers), and deletion behind an explicit confirmation naming what goes.

import { api, el, showBanner } from "./common.js";

function field(label, input) {
  return el("div", { class: "field" }, el("label", { for: input.id }, label), input);
}

// Opens the editor; resolves with the saved object, or null when dismissed.
export function edit({ title, url, name, description, tags, notes, nameRequired }) {
  return new Promise((resolve) => {
    const nameIn = el("input", { id: "ed-name", maxlength: "200", value: name || "" });
    const descIn =
      description === undefined ? null : el("textarea", { id: "ed-description", rows: "2" });
    if (descIn) descIn.value = description || "";
    const tagsIn = el("input", {
      id: "ed-tags",
      value: (tags || []).join(", "),
      "aria-describedby": "ed-tags-h",
    });
    const notesIn = el("textarea", { id: "ed-notes", rows: "5" });
    notesIn.value = notes || "";
    const err = el("p", { class: "error", role: "alert", hidden: true });
    const save = el("button", { type: "submit" }, "Save");
    const cancel = el("button", { type: "button", class: "secondary" }, "Cancel");
    const form = el(
      "form",
      { method: "dialog" },
      el("h2", {}, title),
      field("Name", nameIn),
      descIn ? field("Description", descIn) : null,
      field("Tags", tagsIn),
      el("p", { class: "hint", id: "ed-tags-h" }, "comma-separated"),
      field("Notes", notesIn),
      err,
      el("div", { class: "actions" }, save, cancel),
    );
    const dlg = el("dialog", { class: "editor", "aria-label": title }, form);
    document.body.append(dlg);
    const close = (value) => {
      dlg.close();
      dlg.remove();
      resolve(value);
    };
    cancel.addEventListener("click", () => close(null));
    dlg.addEventListener("cancel", () => close(null));
    form.addEventListener("submit", async (ev) => {
      ev.preventDefault();
      const body = {
        tags: tagsIn.value
          .split(",")
          .map((t) => t.trim())
          .filter(Boolean),
        notes: notesIn.value,
      };
      const n = nameIn.value.trim();
      if (n || !nameRequired) body.name = n || null;
      if (descIn) body.description = descIn.value;
      save.disabled = true;
      try {
        close(await api(url, { method: "PATCH", json: body }));
      } catch (e) {
        err.textContent = e.message;
        err.hidden = false;
        save.disabled = false;
      }
    });
    dlg.showModal();
    nameIn.focus();
  });
}

// Asks first (window.confirm: modal, keyboard-reachable, testable); true once deleted.
export async function remove(url, what) {
  if (!window.confirm(`Delete ${what}? Its episode log and results are removed for good.`))
    return false;
  try {
    await api(url, { method: "DELETE" });
    return true;
  } catch (e) {
    showBanner(`Could not delete ${what}: ${e.message}`, true);
    return false;
  }
}

export function tagList(tags) {
  return el("span", { class: "tags" }, ...(tags || []).map((t) => el("span", { class: "tag" }, t)));
}

// What cancelling or re-queueing a run does, asked before either (the Runs page and a run's
// page ask the same).
export const RUN_QUESTIONS = {
  cancel: (id) =>
    `Cancel run ${id}? A running run stops at its worker's next heartbeat; ` +
    "what it stored so far is kept.",
  requeue: (id) =>
    `Re-queue run ${id}? Its stored episodes, curves and results are deleted ` +
    "and it runs again from the start.",
};
