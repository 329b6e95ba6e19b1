"""Figures: the file is written, is valid SVG, and holds one series per algorithm per panel."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from worker.evaluation.figures import (
    curve_panels,
    summarize_runs,
    write_learning_curves,
    write_policy_size_histograms,
)

SVG = "{http://www.w3.org/2000/svg}"
ALGORITHMS = ("RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB")


def fake_runs(rng: np.random.Generator, n_runs: int = 5) -> list[dict]:
    iterations = [0, 10, 25, 50, 100, 250, 500, 1000, 1500]
    runs = []
    for _ in range(n_runs):
        spaces = {
            f"Omega{i}": (5.0 / (1 + np.arange(9)) + rng.uniform(0, 0.1, 9)).tolist()
            for i in range(6)
        }
        spaces = {k: [5.0, *v[1:]] for k, v in spaces.items()}
        glob = np.mean([spaces[f"Omega{i}"] for i in range(6)], axis=0).tolist()
        runs.append({"iterations": iterations, "spaces": spaces, "global": glob})
    return runs


def test_summarize_runs_mean_and_std() -> None:
    runs = fake_runs(np.random.default_rng(0))
    summary = summarize_runs(runs, "Omega3")
    values = np.array([r["spaces"]["Omega3"] for r in runs])
    np.testing.assert_allclose(summary["mean"], values.mean(axis=0))
    np.testing.assert_allclose(summary["std"], values.std(axis=0, ddof=1))
    with pytest.raises(ValueError, match="same evaluation iterations"):
        summarize_runs([runs[0], {**runs[1], "iterations": runs[1]["iterations"][:-1]}])


@pytest.mark.parametrize("log_x", [False, True])
def test_learning_curves_one_series_per_algorithm(tmp_path, log_x: bool) -> None:
    rng = np.random.default_rng(1)
    panels = curve_panels({a: fake_runs(rng) for a in ALGORITHMS})
    path = write_learning_curves(tmp_path / "docs" / "curves.svg", panels, log_x=log_x)
    assert path.exists()
    root = ET.parse(path).getroot()  # well-formed XML
    assert root.tag == f"{SVG}svg"
    series = root.findall(f".//{SVG}g[@class='series']")
    assert len(series) == len(ALGORITHMS) * 7  # global + six spaces
    for panel in ("Global", "Omega0", "Omega5"):
        names = [g.get("data-name") for g in series if g.get("data-panel") == panel]
        assert names == list(ALGORITHMS)
    for g in series:
        assert g.find(f"{SVG}polyline").get("class") == "mean"
        assert g.find(f"{SVG}polygon").get("class") == "band"
        points = g.find(f"{SVG}polyline").get("points").split()
        assert len(points) == (8 if log_x else 9)  # iteration 0 is not drawn on a log axis
    texts = [t.text for t in root.iter(f"{SVG}text")]
    assert "Iterations (complex policies executed)" in texts
    assert "Mean distance to benchmark (raw units)" in texts
    assert [t.text for t in root.find(f"{SVG}g[@class='legend']").iter(f"{SVG}text")] == list(
        ALGORITHMS
    )


def test_policy_size_histograms(tmp_path) -> None:
    analysis = {
        "gamma": 1.2,
        "goals": 100,
        "spaces": {
            "Omega0": {"sizes": [1, 2, 3, 4], "counts": [70, 20, 10, 0]},
            "Omega1": {"sizes": [1, 2, 3, 4], "counts": [10, 20, 40, 30]},
            "Omega2": {"sizes": [1, 2, 3, 4], "counts": [0, 0, 0, 0]},
        },
    }
    path = write_policy_size_histograms(tmp_path / "sizes.svg", analysis)
    root = ET.parse(path).getroot()
    groups = root.findall(f".//{SVG}g[@class='bars']")
    assert [g.get("data-space") for g in groups] == ["Omega0", "Omega1", "Omega2"]
    for g, name in zip(groups, ("Omega0", "Omega1", "Omega2"), strict=True):
        bars = g.findall(f"{SVG}rect")
        assert [int(b.get("data-count")) for b in bars] == analysis["spaces"][name]["counts"]
        heights = [float(b.get("height")) for b in bars]
        assert all(h >= 0 for h in heights)
    omega0 = [float(b.get("height")) for b in groups[0].findall(f"{SVG}rect")]
    assert omega0[0] > omega0[1] > omega0[2] > omega0[3] == 0
    shares = write_policy_size_histograms(tmp_path / "shares.svg", analysis, fraction=True)
    assert "Share of goals" in shares.read_text()


def test_pooled_histograms_draw_their_per_run_spread(tmp_path) -> None:
    """A whisker of +/- the std over runs of each size's share, centred on the bar's top, in
    the bars' units (a share of the pool; counts: that share of the pooled goals)."""
    hist = {"sizes": [1, 2, 3], "counts": [60, 30, 10], "share_std": [0.1, 0.05, 0.0]}
    analysis = {"gamma": 1.0, "goals": 100, "spaces": {"Omega0": hist}}
    for fraction in (False, True):
        path = write_policy_size_histograms(tmp_path / "s.svg", analysis, fraction=fraction)
        group = ET.parse(path).getroot().find(f".//{SVG}g[@class='bars']")
        bars = {int(b.get("data-size")): b for b in group.findall(f"{SVG}rect")}
        lines = {int(w.get("data-size")): w for w in group.findall(f"{SVG}line")}
        assert sorted(lines) == [1, 2]  # no whisker where the runs agree
        per_unit = float(bars[1].get("height")) / (0.6 if fraction else 60)
        for size, std in ((1, 0.1), (2, 0.05)):
            w, bar = lines[size], bars[size]
            length = float(w.get("y1")) - float(w.get("y2"))
            assert length == pytest.approx(2 * std * (1 if fraction else 100) * per_unit, abs=0.2)
            middle = (float(w.get("y1")) + float(w.get("y2"))) / 2
            assert middle == pytest.approx(float(bar.get("y")), abs=0.2)
