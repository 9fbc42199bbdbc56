"""Outputs that claim no more than they measured: the sieve's open top class is censored, lower-bound
sizes are shown, every figure names its sweep point and frame, top-axis labels do not collide."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from granuflow.analysis import sieve as sieving  # noqa: E402
from granuflow.analysis.gsd import GSD, distances, write_gsd  # noqa: E402
from granuflow.report import comparison  # noqa: E402
from granuflow.report.figures import _spread, draw_gsd  # noqa: E402


def _sieve_result(skipped=()):
    return sieving.SieveResult(aperture_mm=np.array([4.0, 2.0, 1.0, 0.0]), z_plate=np.zeros(4),
                               mass=np.array([3.0, 3.0, 2.0, 2.0]), n_particles=np.ones(4, int),
                               n_fines=np.ones(4, int), n_seeds=np.zeros(4, int), end_reason="steady", end_time=1.0,
                               skipped_mm=list(skipped), fine_diameter_mm=0.5, sieve_series_mm=(0, 1, 2, 4),
                               mode="moving_mesh", record={})


def test_mass_above_the_top_sieve_is_censored_not_sized():
    g = _sieve_result().gsd()
    assert g.size_mm[-1] == math.inf and g.cum_mass_fraction[-2] == pytest.approx(0.7)
    q = g.quantiles()
    assert q["d50_mm"] == 4.0 and q["d90_mm"] == math.inf and g.censored_above_mm == 4.0
    # with a skipped sieve above, the network bound says everything passed it: a real size
    assert _sieve_result(skipped=[5.66]).gsd().size_mm[-1] == 5.66
    # distances never use the censored class
    net = GSD(np.array([1.0, 2.0, 4.0, 12.0]), np.array([0.2, 0.4, 0.7, 1.0]))
    assert distances(net, g) == {"ks": 0.0, "w1_log": 0.0}


def test_summary_flags_censored_quantiles(tmp_path):
    rec = {"frame": "final", "point": {"fill": 0.1, "liquid": 0.12}, "sieve_series_mm": [0, 1, 2, 4], "run": "r"}
    f = write_gsd(tmp_path / "s/gsd.csv", _sieve_result().gsd(), "sieve", "moving_mesh", 0.5, rec)
    assert "inf" in f.read_text().splitlines()[-1]
    s = comparison.summary(comparison.collect([f]))
    assert s["d90_mm"][0] == math.inf and s["censored_above_mm"][0] == 4.0


def test_lower_bound_and_censored_mass_are_drawn():
    fig, ax = plt.subplots()
    draw_gsd(ax, [("leiden gamma=1", GSD(np.array([0.5, 3.0]), np.array([0.4, 1.0]))),
                  ("sieve", _sieve_result().gsd())], 0.5, (0, 1, 2, 4), lower_bound=[0.63, float("nan")])
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts[0] == "leiden gamma=1 (63% wraps the slab: sizes >=)" and texts[1] == "sieve"
    assert any(t.get_text() == "30% > 4 mm" for t in ax.texts)
    assert min(line.get_xdata().min() for line in ax.lines) > 0  # no (0, 0) pan point
    plt.close(fig)


def test_top_axis_labels_have_room():
    ticks = _spread([0.5, 1.0, 1.41, 2.0, 2.83, 4.0, 5.66, 8.0], span=10.0)
    assert 8.0 in ticks and all(b - a >= 0.6 for a, b in zip(ticks, ticks[1:]))  # "1.001.41" no more
    assert ticks == [1.0, 2.0, 2.83, 4.0, 5.66, 8.0]


def _two_points_two_frames(tmp_path):
    """One Leiden curve at L = 0.12 and 0.3 (f = 0.1), in the final state and the control."""
    files = []
    for frame in ("final", "start"):
        for q in (0.12, 0.3):
            rec = {"frame": frame, "point": {"fill": 0.1, "liquid": q}, "sieve_series_mm": [0, 1, 2, 4], "run": "r"}
            files.append(write_gsd(tmp_path / f"{frame}{q}/gsd.csv", GSD(np.array([1.0, 3.0]), np.array([0.5, 1.0])),
                                   "leiden", "gamma=1", 0.5, rec))
    return files


def test_every_report_figure_names_its_point_and_frame(tmp_path, monkeypatch):
    files = _two_points_two_frames(tmp_path)
    titles = []
    monkeypatch.setattr(comparison, "plot_gsd", lambda curves, path, d_f, title, *a: titles.append(title) or path)
    comparison.figures(comparison.collect(files), tmp_path / "out")
    # each title names what it holds fixed (a sweep over L names f) and the frame(s) it shows
    assert len(titles) == 5 and all("f = 0.1" in t and "final" in t for t in titles)
    assert all("L = " in t for t in titles if "effect of liquid" not in t)


def test_effect_figures_draw_each_curves_control_dotted_in_its_colour(tmp_path, monkeypatch):
    files = _two_points_two_frames(tmp_path)
    drawn = {}
    monkeypatch.setattr(comparison, "plot_gsd", lambda curves, path, d_f, title, series, lb, reps, ctrl:
                        drawn.setdefault(Path(path).name, ([lab for lab, _ in curves], ctrl)) and path)
    comparison.figures(comparison.collect(files), tmp_path / "out")
    labels, ctrl = drawn["leiden_1_liquid_f0.1.png"]
    assert labels == ["L = 0.12", "L = 0.3", "L = 0.12", "L = 0.3"] and ctrl == [False, False, True, True]
    assert drawn["control_leiden_1_f0.1_L0.12.png"][1] == [False, False]  # the control figure has it already
    fig, ax = plt.subplots()
    g = GSD(np.array([1.0, 3.0]), np.array([0.5, 1.0]))
    draw_gsd(ax, [("L = 0.12", g), ("L = 0.12", g)], 0.5, controls=[False, True])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["L = 0.12", "L = 0.12, control (not rotated)"]
    assert ax.lines[-1].get_linestyle() == ":" and ax.lines[-1].get_color() == ax.lines[0].get_color()
    plt.close(fig)


@pytest.mark.parametrize("n, columns", [(12, 1), (26, 2)])
def test_a_long_legend_stays_inside_the_figure(tmp_path, monkeypatch, n, columns):
    """A resolution scan draws ~26 curves: the legend gets columns instead of running off the figure."""
    from granuflow.report import figures

    drawn = {}
    real_save = figures.save_figure

    def keep(fig, path, dpi=None):
        fig.tight_layout()
        fig.canvas.draw()
        drawn["fig"], drawn["legend"] = fig.bbox, fig.axes[0].get_legend()
        drawn["box"] = drawn["legend"].get_window_extent()
        drawn["columns"] = {round(t.get_window_extent().x0) for t in drawn["legend"].get_texts()}
        return real_save(fig, path, dpi)

    curves = [(f"leiden gamma={k}, replicate 1 (99% wraps the slab: sizes >=)",
               GSD(np.array([1.0, 2.0 + k]), np.array([0.3, 1.0]))) for k in range(n)]
    monkeypatch.setattr(figures, "save_figure", keep)
    figures.plot_gsd(curves, tmp_path / "f.png", 0.5, "scan", (0, 1, 2, 4))
    assert len(drawn["columns"]) == columns  # the labels' left edges: one per column
    box, fig = drawn["box"], drawn["fig"]
    assert box.x1 <= fig.x1 + 1 and box.y0 >= fig.y0 - 1, (box.bounds, fig.bounds)
