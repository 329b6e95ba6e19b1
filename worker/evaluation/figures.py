"""Figures of the paper's experiment as hand-written SVG (no plotting dependency).

matplotlib is on PyPI but is a large dependency for compute nodes and CI, and the two figures the
experiment needs (learning curves with a std band, policy-size bar charts) are a few dozen SVG
elements; writing them here keeps the output deterministic (same input, same bytes) and easy to
check in tests. Every algorithm's curve is one ``<g class="series" data-name="...">`` and every
histogram one ``<g class="bars" data-space="...">``.

Inputs are plain dicts and lists (the runner's JSON), never the learners' objects.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from worker.numerics.sample_std import sample_std

# Okabe-Ito, readable by colour-blind readers and in greyscale print.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")

PANEL_W, PANEL_H = 360, 260
MARGIN_L, MARGIN_R, MARGIN_T, MARGIN_B = 70, 16, 30, 46
LEGEND_H = 28

ITERATIONS_LABEL = "Iterations (complex policies executed)"
ERROR_LABEL = "Mean distance to benchmark (raw units)"


def summarize_runs(
    runs: Sequence[Mapping[str, Any]], key: str = "global"
) -> dict[str, list[float]]:
    """Mean and standard deviation over runs of one curve (``"global"`` or a space name).

    ``runs`` are Curves dicts with the same iterations. The std is the sample one (``ddof=1``)
    over several runs, as everywhere in the project (summary tables, the server's aggregates),
    and 0 for a single run.
    """
    if not runs:
        raise ValueError("runs must hold at least one curves dict")
    iterations = list(runs[0]["iterations"])
    rows = []
    for run in runs:
        if list(run["iterations"]) != iterations:
            raise ValueError("runs must share the same evaluation iterations")
        rows.append(run["global"] if key == "global" else run["spaces"][key])
    values = np.asarray(rows, dtype=float)
    return {
        "iterations": iterations,
        "mean": values.mean(axis=0).tolist(),
        "std": sample_std(values).tolist(),
    }


def curve_panels(
    runs_by_algorithm: Mapping[str, Sequence[Mapping[str, Any]]],
    keys: Sequence[str] = ("global", "Omega0", "Omega1", "Omega2", "Omega3", "Omega4", "Omega5"),
) -> dict[str, dict[str, dict[str, list[float]]]]:
    """``{panel: {algorithm: {"iterations", "mean", "std"}}}`` for ``write_learning_curves``."""
    return {
        ("Global" if key == "global" else key): {
            algorithm: summarize_runs(runs, key) for algorithm, runs in runs_by_algorithm.items()
        }
        for key in keys
    }


def _nice_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """Round tick values (1, 2 or 5 times a power of ten) covering ``[lo, hi]``."""
    if not hi > lo:
        hi = lo + 1.0
    raw = (hi - lo) / max(n, 1)
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1, 2, 5, 10) if m * power >= raw)
    first = math.floor(lo / step + 1e-9) * step
    ticks = []
    value = first
    while value <= hi + step * 1e-9:
        ticks.append(round(value, 12))
        value += step
    if ticks[-1] < hi:
        ticks.append(round(ticks[-1] + step, 12))
    return ticks


def _fmt(value: float) -> str:
    """Short tick labels: 25,000 stays readable; large counts become 600k or 1.2M."""
    if abs(value) >= 1e6:
        return f"{value / 1e6:.3g}M"
    if abs(value) >= 1e5:
        return f"{value / 1e3:.3g}k"
    if value == int(value) and abs(value) >= 1:
        return f"{int(value):,}"
    return f"{value:.3g}"


def _text(
    x: float, y: float, text: str, *, anchor: str = "middle", size: int = 11, **attrs: object
) -> str:
    extra = "".join(
        f" {k.rstrip('_').replace('_', '-')}={quoteattr(str(v))}" for k, v in attrs.items()
    )
    return (
        f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size}" text-anchor="{anchor}"{extra}>'
        f"{escape(text)}</text>"
    )


class _Axes:
    """Maps data to pixels inside one panel and draws its frame, ticks and labels."""

    def __init__(
        self,
        left: float,
        top: float,
        xr: tuple[float, float],
        yr: tuple[float, float],
        log_x: bool = False,
    ) -> None:
        self.x0, self.y0 = left + MARGIN_L, top + MARGIN_T
        self.w = PANEL_W - MARGIN_L - MARGIN_R
        self.h = PANEL_H - MARGIN_T - MARGIN_B
        self.log_x = log_x
        self.xr = (math.log10(xr[0]), math.log10(xr[1])) if log_x else xr
        self.yr = yr

    def px(self, x: np.ndarray) -> np.ndarray:
        x = np.log10(x) if self.log_x else np.asarray(x, dtype=float)
        span = (self.xr[1] - self.xr[0]) or 1.0
        out: np.ndarray = self.x0 + (x - self.xr[0]) / span * self.w
        return out

    def py(self, y: np.ndarray) -> np.ndarray:
        span = (self.yr[1] - self.yr[0]) or 1.0
        out: np.ndarray = (
            self.y0 + self.h - (np.asarray(y, dtype=float) - self.yr[0]) / span * self.h
        )
        return out

    def frame(
        self, title: str, xlabel: str, ylabel: str, xticks: Sequence[float], yticks: Sequence[float]
    ) -> list[str]:
        out = [
            f'<rect x="{self.x0:.1f}" y="{self.y0:.1f}" width="{self.w:.1f}" height="{self.h:.1f}"'
            ' fill="none" stroke="#444"/>',
            _text(self.x0 + self.w / 2, self.y0 - 10, title, size=13, font_weight="bold"),
            _text(self.x0 + self.w / 2, self.y0 + self.h + 36, xlabel, class_="xlabel"),
        ]
        cx, cy = self.x0 - 54, self.y0 + self.h / 2
        out.append(
            _text(cx, cy, ylabel, transform=f"rotate(-90 {cx:.1f} {cy:.1f})", class_="ylabel")
        )
        for t in xticks:
            x = float(self.px(np.array([t]))[0])
            out.append(
                f'<line x1="{x:.1f}" y1="{self.y0 + self.h:.1f}" x2="{x:.1f}" '
                f'y2="{self.y0 + self.h + 4:.1f}" stroke="#444"/>'
            )
            out.append(_text(x, self.y0 + self.h + 16, _fmt(t), size=10))
        for t in yticks:
            y = float(self.py(np.array([t]))[0])
            out.append(
                f'<line x1="{self.x0 - 4:.1f}" y1="{y:.1f}" x2="{self.x0 + self.w:.1f}" '
                f'y2="{y:.1f}" stroke="#ddd"/>'
            )
            out.append(_text(self.x0 - 7, y + 3.5, _fmt(t), anchor="end", size=10))
        return out


def _document(width: float, height: float, body: list[str]) -> str:
    return "\n".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
            f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="sans-serif">',
            f'<rect width="{width:.0f}" height="{height:.0f}" fill="white"/>',
            *body,
            "</svg>",
            "",
        ]
    )


def _legend(names: Sequence[str], width: float) -> list[str]:
    out = ['<g class="legend">']
    x = 12.0
    for k, name in enumerate(names):
        color = PALETTE[k % len(PALETTE)]
        out.append(f'<rect x="{x:.1f}" y="9" width="14" height="10" fill="{color}"/>')
        out.append(_text(x + 19, 18, name, anchor="start"))
        x += 30 + 7 * len(name)
    out.append("</g>")
    return out


def _grid(n: int, columns: int | None) -> tuple[int, int]:
    cols = columns or min(n, 4)
    return cols, math.ceil(n / cols)


def write_learning_curves(
    path: str | Path,
    panels: Mapping[str, Mapping[str, Mapping[str, Sequence[float]]]],
    *,
    log_x: bool = False,
    xlabel: str = ITERATIONS_LABEL,
    ylabel: str = ERROR_LABEL,
    columns: int | None = None,
) -> Path:
    """Mean line and mean +/- std band per algorithm against iterations, one panel per title.

    ``panels``: ``{title: {algorithm: {"iterations": [...], "mean": [...], "std": [...]}}}``
    (``std`` optional). With ``log_x``, iterations <= 0 (the empty memory) are not drawn.
    Algorithms keep one colour across panels, in order of first appearance.
    """
    if not panels:
        raise ValueError("panels must hold at least one panel")
    names: list[str] = []
    for series in panels.values():
        names.extend(n for n in series if n not in names)
    cols, rows = _grid(len(panels), columns)
    width, height = cols * PANEL_W, rows * PANEL_H + LEGEND_H
    body = _legend(names, width)
    for p, (title, series) in enumerate(panels.items()):
        prepared = _prepared_series(title, series, log_x)
        xticks, yticks = _curve_ticks(prepared, log_x)
        axes = _Axes(
            (p % cols) * PANEL_W,
            LEGEND_H + (p // cols) * PANEL_H,
            (xticks[0], xticks[-1]),
            (yticks[0], yticks[-1]),
            log_x,
        )
        body.extend(axes.frame(title, xlabel, ylabel, xticks, yticks))
        for name, (x, mean, std) in prepared.items():
            color = PALETTE[names.index(name) % len(PALETTE)]
            body.extend(_series_svg(axes, title, name, color, x, mean, std))
    return _write(path, _document(width, height, body))


_Series = tuple[np.ndarray, np.ndarray, np.ndarray]  # iterations, mean, std


def _prepared_series(
    title: str, series: Mapping[str, Mapping[str, Sequence[float]]], log_x: bool
) -> dict[str, _Series]:
    """A panel's series as arrays, checked; with ``log_x`` without iterations <= 0."""
    prepared = {}
    for name, s in series.items():
        x = np.asarray(s["iterations"], dtype=float)
        mean = np.asarray(s["mean"], dtype=float)
        std = np.asarray(s.get("std", np.zeros_like(mean)), dtype=float)
        if not (len(x) == len(mean) == len(std)):
            raise ValueError(f"panel {title!r}, series {name!r}: lengths differ")
        keep = x > 0 if log_x else np.ones(len(x), dtype=bool)
        prepared[name] = (x[keep], mean[keep], std[keep])
    return prepared


def _curve_ticks(prepared: Mapping[str, _Series], log_x: bool) -> tuple[list[float], list[float]]:
    """A panel's x and y ticks: its iterations, and its bands with 0 (powers of 10 on log x)."""
    xs = np.concatenate([v[0] for v in prepared.values()] or [np.array([1.0])])
    lows = np.concatenate([v[1] - v[2] for v in prepared.values()] or [np.array([0.0])])
    highs = np.concatenate([v[1] + v[2] for v in prepared.values()] or [np.array([1.0])])
    yticks = _nice_ticks(min(0.0, float(lows.min(initial=0.0))), float(highs.max(initial=1.0)))
    if log_x:
        lo_exp = math.floor(math.log10(max(xs.min(initial=1.0), 1e-12)))
        hi_exp = math.ceil(math.log10(max(xs.max(initial=10.0), 10.0)))
        xticks = [10.0**e for e in range(lo_exp, max(hi_exp, lo_exp + 1) + 1)]
    else:
        xticks = _nice_ticks(min(0.0, float(xs.min(initial=0.0))), float(xs.max(initial=1.0)))
    return xticks, yticks


def _series_svg(
    axes: _Axes,
    title: str,
    name: str,
    color: str,
    x: np.ndarray,
    mean: np.ndarray,
    std: np.ndarray,
) -> list[str]:
    """One algorithm's band (mean +/- std) and mean line in a panel, as SVG elements."""
    body = [f'<g class="series" data-name={quoteattr(name)} data-panel={quoteattr(title)}>']
    if len(x):
        px, upper, lower = axes.px(x), axes.py(mean + std), axes.py(mean - std)
        band = [*zip(px, upper, strict=True), *zip(px[::-1], lower[::-1], strict=True)]
        line = zip(px, axes.py(mean), strict=True)
        body.append(
            f'<polygon class="band" fill="{color}" fill-opacity="0.2" stroke="none" '
            f'points="{" ".join(f"{a:.1f},{b:.1f}" for a, b in band)}"/>'
        )
        body.append(
            f'<polyline class="mean" fill="none" stroke="{color}" stroke-width="1.6" '
            f'points="{" ".join(f"{a:.1f},{b:.1f}" for a, b in line)}"/>'
        )
    body.append("</g>")
    return body


def write_policy_size_histograms(
    path: str | Path,
    analysis: Mapping[str, Any],
    *,
    spaces: Sequence[str] | None = None,
    fraction: bool = False,
    columns: int | None = None,
) -> Path:
    """One bar chart per space of how many goals choose each policy size (``analyse`` output).

    With ``fraction`` the bars are shares of the goals instead of counts. A histogram pooled
    over runs may carry ``share_std`` (the std over runs of each size's share): it is drawn as
    a whisker of +/- that spread, in the bars' units.
    """
    hists = analysis["spaces"]
    names = list(hists) if spaces is None else list(spaces)
    if not names:
        raise ValueError("analysis has no space to draw")
    cols, rows = _grid(len(names), columns)
    width, height = cols * PANEL_W, rows * PANEL_H + LEGEND_H
    goals = int(analysis.get("goals", 0))
    body = [
        _text(12, 18, f"gamma = {analysis.get('gamma')}, {goals:,} goals per space", anchor="start")
    ]
    ylabel = "Share of goals" if fraction else "Goals choosing that size"
    for p, name in enumerate(names):
        sizes = np.asarray(hists[name]["sizes"], dtype=float)
        counts = np.asarray(hists[name]["counts"], dtype=float)
        if len(sizes) != len(counts):
            raise ValueError(f"space {name!r}: sizes and counts differ in length")
        values = counts / max(counts.sum(), 1.0) if fraction else counts
        yticks = _nice_ticks(0.0, float(values.max(initial=0.0)) or 1.0)
        top = max(len(sizes), 1)
        axes = _Axes(
            (p % cols) * PANEL_W,
            LEGEND_H + (p // cols) * PANEL_H,
            (0.5, top + 0.5),
            (yticks[0], yticks[-1]),
        )
        body.extend(
            axes.frame(
                name,
                "Policy size (primitives)",
                ylabel,
                list(range(1, top + 1)) if len(sizes) else [],
                yticks,
            )
        )
        bar_w = axes.w / top * 0.7
        body.append(f'<g class="bars" data-space={quoteattr(name)}>')
        for size, count, value in zip(sizes, counts, values, strict=True):
            x = float(axes.px(np.array([size]))[0]) - bar_w / 2
            y = float(axes.py(np.array([value]))[0])
            body.append(
                f'<rect class="bar" data-size="{int(size)}" data-count="{int(count)}" '
                f'x="{x:.1f}" y="{y:.1f}" width="{bar_w:.1f}" '
                f'height="{axes.y0 + axes.h - y:.1f}" fill="{PALETTE[0]}"/>'
            )
        spread = hists[name].get("share_std")
        if spread is not None and len(spread) == len(sizes):
            scale = 1.0 if fraction else max(counts.sum(), 1.0)
            body.extend(_whiskers(axes, sizes, values, np.asarray(spread) * scale))
        body.append("</g>")
    return _write(path, _document(width, height, body))


def _whiskers(axes: _Axes, sizes: np.ndarray, values: np.ndarray, half: np.ndarray) -> list[str]:
    """Vertical lines from ``values - half`` to ``values + half`` over each bar."""
    out = []
    for size, value, h in zip(sizes, values, half, strict=True):
        if not h > 0:
            continue
        x = float(axes.px(np.array([size]))[0])
        lo, hi = axes.py(np.array([max(value - h, 0.0), value + h]))
        out.append(
            f'<line class="spread" data-size="{int(size)}" x1="{x:.1f}" x2="{x:.1f}" '
            f'y1="{float(lo):.1f}" y2="{float(hi):.1f}" stroke="#333" stroke-width="1.2"/>'
        )
    return out


def _write(path: str | Path, text: str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path
