"""The paper's five reported results (docs/model.md, "The claims check"), checked against an
experiment's summary.

Each check returns whether the claim holds here and the numbers it rests on, so that
``docs/results.md`` can state them claim by claim. "Lower" compares means over seeds; the numbers
(with their standard deviations in the summary table) let a reader judge the margins.
"""

from __future__ import annotations

from typing import Any

import numpy as np

PROCEDURAL = ("Random-PB", "IM-PB")
PLAIN = ("RandomPolicy", "SAGG-RIAC")


def _final(summary: dict[str, Any], algorithm: str, key: str) -> tuple[float, float]:
    v = summary["final"][algorithm][key]
    return v["mean"], v["std"]


def check_claims(summary: dict[str, Any]) -> list[dict[str, Any]]:
    algorithms = summary["algorithms"]
    if not all(a in algorithms for a in (*PROCEDURAL, *PLAIN)):
        return []
    spaces = [k for k in summary["final"]["IM-PB"] if k != "global"]
    out = []

    # 1. Procedures give lower global error, from the beginning to the end.
    curves = summary["curves"]
    its = np.asarray(curves["IM-PB"]["iterations"])
    g = {a: np.asarray(curves[a]["series"]["global"]["mean"]) for a in algorithms}
    worst_proc = np.maximum(g["Random-PB"], g["IM-PB"])
    best_plain = np.minimum(g["RandomPolicy"], g["SAGG-RIAC"])
    later = its > 0  # at iteration 0 every learner scores 5 everywhere
    lower = worst_proc[later] < best_plain[later]
    out.append(
        {
            "claim": "Random-PB and IM-PB have lower global error than RandomPolicy and SAGG-RIAC, "
            "from the beginning to the end",
            "holds": bool(lower.all()),
            "detail": f"lower at {int(lower.sum())} of {int(later.sum())} evaluations after 0; "
            f"first evaluation where not: "
            f"{int(its[later][~lower][0]) if (~lower).any() else None}",
            "final": {a: _final(summary, a, "global") for a in algorithms},
        }
    )

    # 2. IM-PB has the lowest error on every space.
    per_space = {}
    for s in spaces:
        means = {a: _final(summary, a, s)[0] for a in algorithms}
        per_space[s] = min(means, key=means.__getitem__)
    out.append(
        {
            "claim": "IM-PB has the lowest error on every space",
            "holds": all(v == "IM-PB" for v in per_space.values()),
            "detail": "lowest final mean per space: "
            + ", ".join(f"{s}: {a}" for s, a in per_space.items()),
        }
    )

    # 3. Without procedures the learners learn less on every space but Omega0.
    rows = {}
    for s in spaces[1:]:
        plain = min(_final(summary, a, s)[0] for a in PLAIN)
        proc = max(_final(summary, a, s)[0] for a in PROCEDURAL)
        rows[s] = {"best plain": plain, "worst procedural": proc, "ratio": plain / proc}
    out.append(
        {
            "claim": "the learners without procedures learn less on every space but Omega0, most "
            "visibly on Omega1, Omega2 and Omega5",
            "holds": all(r["best plain"] > r["worst procedural"] for r in rows.values()),
            "detail": "; ".join(
                f"{s}: best plain {r['best plain']:.4f} vs worst procedural "
                f"{r['worst procedural']:.4f} (x{r['ratio']:.2f})"
                for s, r in rows.items()
            ),
        }
    )

    # 4. On Omega0 the four are about the same.
    o0 = {a: _final(summary, a, spaces[0]) for a in algorithms}
    means = [m for m, _ in o0.values()]
    spread = (max(means) - min(means)) / float(np.mean(means))
    out.append(
        {
            "claim": "on Omega0 the four are about the same",
            "holds": spread < 0.25,
            "detail": f"final means {', '.join(f'{a} {m:.4f}' for a, (m, _) in o0.items())}; "
            f"range {spread:.0%} of their mean (we call <25% about the same)",
        }
    )

    # 5. IM-PB's policy sizes: mostly 1 for Omega0, 3-4 for Omega1 and Omega2, no growth 1 -> 2.
    hist = summary.get("analysis", {}).get("IM-PB")
    if hist:
        modes, means_size = {}, {}
        for name in ("Omega0", "Omega1", "Omega2"):
            sizes = np.asarray(hist[name]["sizes"])
            counts = np.asarray(hist[name]["counts"], dtype=float)
            modes[name] = int(sizes[counts.argmax()]) if counts.sum() else None
            means_size[name] = (
                float((sizes * counts).sum() / counts.sum()) if counts.sum() else None
            )
        # Read on the most chosen size, as the paper's figure is read: 1 for Omega0, 3 or 4 for
        # Omega1 and Omega2, and no larger for Omega2 than for Omega1. Mean sizes are reported.
        holds = None not in modes.values() and (
            modes["Omega0"] == 1
            and modes["Omega1"] in (3, 4)
            and modes["Omega2"] in (3, 4)
            and modes["Omega2"] <= modes["Omega1"]
        )
        out.append(
            {
                "claim": "IM-PB chooses policies of size 1 mostly for Omega0 and longer ones "
                "(3 and 4) for Omega1 and Omega2, without growing from Omega1 to Omega2",
                "holds": bool(holds),
                "detail": "most chosen size: "
                + ", ".join(f"{k} {v}" for k, v in modes.items())
                + "; mean size: "
                + ", ".join(
                    f"{k} {'-' if v is None else f'{v:.2f}'}" for k, v in means_size.items()
                ),
            }
        )
    return out
