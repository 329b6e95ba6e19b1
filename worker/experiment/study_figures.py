"""The sensitivity study's figures, hand-written SVG like worker/evaluation/figures.py's.

- ``study_curves.svg``: small multiples, one panel per IM-PB cell, each with the global error of
  IM-PB at that cell and of the algorithms it is compared with there (SAGG-RIAC at the same
  shared factors, the two baselines), mean line and std band over seeds, log-x;
- ``study_final_errors.svg``: a heat map of the final errors, one row per (algorithm, cell), one
  column per space and global, each column coloured from its least (light) to its greatest
  (dark) mean, the mean written in the square.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import numpy as np

from worker.evaluation.figures import summarize_runs, write_learning_curves
from worker.experiment.study import COLUMNS, StudyRun, cell_label, comparators, groups


def write_study_curves(path: Path, runs: Sequence[StudyRun]) -> Path:
    panels: dict[str, dict[str, dict[str, list[float]]]] = {}
    for (algorithm, cell), members in groups(runs).items():
        if algorithm != "IM-PB":
            continue
        lines = {"IM-PB": summarize_runs([m.curves for m in members])}
        for other, rs in comparators(cell, runs).items():
            if rs:
                lines[other] = summarize_runs([r.curves for r in rs])
        panels[cell_label(cell)] = lines
    return write_learning_curves(path, panels, log_x=True, columns=2)


CELL_W, CELL_H, LABEL_W, HEAD_H = 78, 22, 330, 40


def _shade(t: float) -> str:
    """White-to-blue: 0 is the column's least error, 1 its greatest."""
    lo, hi = np.array([247, 251, 255]), np.array([8, 48, 107])
    r, g, b = (lo + (hi - lo) * min(max(t, 0.0), 1.0)).round().astype(int)
    return f"#{r:02x}{g:02x}{b:02x}"


def write_final_error_map(path: Path, table: Sequence[Mapping[str, Any]]) -> Path:
    width = LABEL_W + CELL_W * len(COLUMNS) + 10
    height = HEAD_H + CELL_H * len(table) + 10
    means = np.array([[row[c]["mean"] for c in COLUMNS] for row in table], dtype=float)
    lo, hi = means.min(axis=0), means.max(axis=0)
    body = []
    for k, c in enumerate(COLUMNS):
        x = LABEL_W + CELL_W * k + CELL_W / 2
        body.append(
            f'<text x="{x:.1f}" y="{HEAD_H - 12}" text-anchor="middle" font-size="12">{c}</text>'
        )
    for i, row in enumerate(table):
        y = HEAD_H + CELL_H * i
        label = escape(f"{row['algorithm']}  {row['label']}")
        body.append(
            f'<text x="{LABEL_W - 8}" y="{y + 15}" text-anchor="end" font-size="11">{label}</text>'
        )
        for k, _ in enumerate(COLUMNS):
            span = hi[k] - lo[k]
            t = (means[i, k] - lo[k]) / span if span > 0 else 0.0
            x = LABEL_W + CELL_W * k
            ink = "white" if t > 0.55 else "black"
            body.append(
                f'<rect class="cell" x="{x}" y="{y}" width="{CELL_W - 2}" height="{CELL_H - 2}" '
                f'fill="{_shade(t)}" data-mean="{means[i, k]:.6g}"/>'
            )
            body.append(
                f'<text x="{x + CELL_W / 2 - 1:.1f}" y="{y + 15}" text-anchor="middle" '
                f'font-size="11" fill="{ink}">{means[i, k]:.3f}</text>'
            )
    svg = "\n".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
            f'viewBox="0 0 {width} {height}" font-family="sans-serif">',
            f'<rect width="{width}" height="{height}" fill="white"/>',
            *body,
            "</svg>",
            "",
        ]
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(svg)
    return path
