// Light or dark: the page follows the system's prefers-color-scheme unless the header's switch
// pins one, remembered in this browser (localStorage) and set as html[data-theme], which the
// stylesheet's light-dark() colours follow. Charts cannot read CSS colours that way, so they
// ask isDark() and redraw on the "impb-theme" event this module sends on every change.

const KEY = "impb-theme";
const CHOICES = ["system", "light", "dark"];
const system = window.matchMedia("(prefers-color-scheme: dark)");

function stored() {
  try {
    const v = localStorage.getItem(KEY);
    return CHOICES.includes(v) ? v : "system";
  } catch {
    return "system"; // storage refused (a locked-down browser): the system's choice
  }
}

export function isDark() {
  const pinned = document.documentElement.dataset.theme;
  return pinned ? pinned === "dark" : system.matches;
}

function apply(choice) {
  if (choice === "system") delete document.documentElement.dataset.theme;
  else document.documentElement.dataset.theme = choice;
  window.dispatchEvent(new Event("impb-theme"));
}

apply(stored());
system.addEventListener("change", () => window.dispatchEvent(new Event("impb-theme")));

const select = document.getElementById("theme");
if (select) {
  select.value = stored();
  select.addEventListener("change", () => {
    try {
      localStorage.setItem(KEY, select.value);
    } catch {
      // not remembered: this page still switches
    }
    apply(select.value);
  });
}
