"""Sweep comparison: curves identified by their own records, compared with sieving on the sieve run's apertures."""

from __future__ import annotations

import numpy as np
import pytest

from granuflow.analysis.gsd import GSD, write_gsd
from granuflow.errors import GranuflowError
from granuflow.io.tables import read_csv
from granuflow.report import comparison

SERIES = [0.0, 1.0, 2.0, 4.0]  # the sieve run's apertures


def _write(path, sizes, cum, method, param, frame, fill, liquid, spanning=None, replicate=None):
    point = {"fill": fill, "liquid": liquid, **({"replicate": replicate} if replicate is not None else {})}
    record = {"frame": frame, "point": point, "sieve_series_mm": SERIES, "run": "r"}
    if spanning is not None:
        record["spanning_mass_fraction"] = spanning
    return write_gsd(path, GSD(np.array(sizes, float), np.array(cum, float)), method, param, 0.5, record)


def _tree(res):
    files = []
    for f, q in [(0.04, 0.12), (0.04, 0.3)]:
        pt = f"p{f:g}-{q:g}"  # paths say nothing: the records do
        files.append(_write(res / f"a/{pt}/gsd.csv", [0, 1, 2, 4, 5.66], [0, 0.1, 0.3, 0.8, 1.0], "sieve",
                            "moving_mesh", "final", f, q))
        for frame in ("final", "start"):
            files.append(_write(res / f"b/{frame}{pt}/gsd.csv", [0.5, 1.5, 3.0], [0.1, 0.5, 1.0], "leiden",
                                "gamma=1", frame, f, q, spanning=0.75))
            files.append(_write(res / f"c/{frame}{pt}/gsd.csv", [0.5, 9.0], [0.2, 1.0], "component", "zeta=0.6",
                                frame, f, q))
    return files


def test_report_reads_each_result_s_record(tmp_path):
    files = _tree(tmp_path / "results")
    table, figs = comparison.report(files, tmp_path / "out")
    t = read_csv(table)
    assert len(t["method"]) == 2 * (1 + 2 * 2)
    row = (t["method"] == "component") & (t["frame"] == "final") & (t["liquid"] == 0.12)
    assert t["d50_mm"][row][0] == 9.0 and t["param"][row][0] == "0.6"
    # on the sieve run's apertures (1, 2, 4 mm): component has 20 % below 4 mm, sieving 80 %
    assert t["ks_vs_sieve"][row][0] == pytest.approx(0.6)
    assert np.isnan(t["ks_vs_sieve"][t["method"] == "sieve"]).all()
    leiden = (t["method"] == "leiden") & (t["frame"] == "final") & (t["liquid"] == 0.12)
    assert t["spanning_mass_fraction"][leiden][0] == 0.75
    names = {p.name for p in figs}
    assert {"methods_f0.04_L0.12.png", "leiden_1_liquid_f0.04.png", "control_leiden_1_f0.04_L0.3.png"} <= names
    assert all(p.stat().st_size > 5000 for p in figs)


def test_only_the_listed_results_are_reported(tmp_path):
    files = _tree(tmp_path / "results")
    t = read_csv(comparison.report(files[:5], tmp_path / "out")[0])  # the first point only
    assert set(t["liquid"]) == {0.12}
    # the same file twice is one result; a different result for the same curve is refused, naming both
    assert len(comparison.collect([files[0], tmp_path / "results"])) == len(files)
    other = _write(tmp_path / "other/gsd.csv", [0, 1, 2, 4, 5.66], [0, 0.2, 0.3, 0.8, 1.0], "sieve", "moving_mesh",
                   "final", 0.04, 0.12)
    with pytest.raises(GranuflowError, match=r"other/gsd.csv and .*hold different results for the same curve"):
        comparison.collect([tmp_path / "results", other])


def test_network_gsd_is_compared_on_the_sieve_grid_not_its_own(tmp_path):
    # a network GSD that matches the sieve exactly at 1, 2, 4 mm but has points between them
    sieve = _write(tmp_path / "s/gsd.csv", [0, 1, 2, 4], [0, 0.2, 0.5, 1.0], "sieve", "moving_mesh", "final", 0.1, 0.12)
    net = _write(tmp_path / "n/gsd.csv", [0.8, 1.0, 1.9, 2.0, 3.5, 4.0], [0.1, 0.2, 0.4, 0.5, 0.7, 1.0], "leiden",
                 "gamma=1", "final", 0.1, 0.12)
    t = read_csv(comparison.report([sieve, net], tmp_path / "out")[0])
    assert t["ks_vs_sieve"][t["method"] == "leiden"][0] == 0.0


def test_missing_record_and_empty_tree_are_errors(tmp_path):
    with pytest.raises(GranuflowError, match="no gsd.csv in"):
        comparison.collect([tmp_path])
    f = _write(tmp_path / "x/gsd.csv", [1.0], [1.0], "leiden", "gamma=1", "final", 0.1, 0.12)
    f.with_suffix(".json").unlink()
    with pytest.raises(GranuflowError, match=r"gsd.csv: no record gsd.json beside it"):
        comparison.collect([f])


def test_replicates_are_their_own_rows_and_drawn_beside_their_curve(tmp_path):
    files = _tree(tmp_path / "results")
    other = _write(tmp_path / "results/r1/gsd.csv", [0.5, 1.5, 3.0], [0.2, 0.6, 1.0], "leiden", "gamma=1", "final",
                   0.04, 0.12, replicate=1)
    table, figs = comparison.report(files + [other], tmp_path / "out")
    t = read_csv(table)
    leiden = (t["method"] == "leiden") & (t["frame"] == "final") & (t["liquid"] == 0.12)
    assert sorted(t["replicate"][leiden]) == [0, 1]  # the record without a replicate is replicate 0
    assert t["d50_mm"][leiden & (t["replicate"] == 1)][0] == 1.5
    plain = comparison.report(files, tmp_path / "plain")[1]
    size = {p.name: p.stat().st_size for p in plain}
    with_rep = {p.name: p.stat().st_size for p in figs}
    assert with_rep["leiden_1_liquid_f0.04.png"] != size["leiden_1_liquid_f0.04.png"]  # the dashed replicate
    bad = _write(tmp_path / "bad/gsd.csv", [1.0], [1.0], "leiden", "gamma=1", "final", 0.1, 0.12, replicate="one")
    with pytest.raises(GranuflowError, match="point.replicate = 'one' is not a replicate number"):
        comparison.collect([bad])


def test_best_fit_names_the_resolution_closest_to_sieving(tmp_path):
    files = _tree(tmp_path / "results")  # sieve: 10 % < 1 mm, 30 % < 2 mm, 80 % < 4 mm
    close = _write(tmp_path / "results/g05/gsd.csv", [1.0, 2.0, 4.0, 5.0], [0.1, 0.3, 0.8, 1.0], "leiden",
                   "gamma=0.5", "final", 0.04, 0.12)
    comparison.report(files + [close], tmp_path / "out")
    t = read_csv(tmp_path / "out/best_fit.csv")
    row = (t["liquid"] == 0.12) & (t["reference"] == "sieve") & (t["objective"] == "leiden")
    assert t["best_param"][row][0] == 0.5 and t["w1_log"][row][0] == pytest.approx(0.0)
    assert t["params_tried"][row][0] == "0.5 1"
    other = (t["liquid"] == 0.3) & (t["objective"] == "leiden")
    assert t["best_param"][other][0] == 1 and t["w1_log"][other][0] > 0.1  # the only candidate, far off


def test_best_fit_keeps_each_settling_backend_and_breaks_ties_by_resolution(tmp_path):
    files = _tree(tmp_path / "results")
    files += [_write(tmp_path / f"results/settle_{b}/gsd.csv", [0.5, 1.5, 3.0], [0.1, 0.5, 1.0], "settle", b,
                     "final", 0.04, 0.12) for b in ("liggghts", "cfdem")]
    files.append(_write(tmp_path / "results/g05/gsd.csv", [0.5, 1.5, 3.0], [0.1, 0.5, 1.0], "leiden", "gamma=0.5",
                        "final", 0.04, 0.12))  # the same curve as gamma 1: a tie
    comparison.report(files, tmp_path / "out")
    t = read_csv(tmp_path / "out/best_fit.csv")
    row = (t["liquid"] == 0.12) & (t["objective"] == "leiden")
    assert sorted(t["reference"][row]) == ["settle cfdem", "settle liggghts", "sieve"]
    settle = row & (t["reference"] == "settle cfdem")
    assert t["best_param"][settle][0] == 0.5 and t["w1_log"][settle][0] == pytest.approx(0.0)
    comparison.report(files[:1], tmp_path / "out")  # no network curves: the old rows must not stay
    assert len(read_csv(tmp_path / "out/best_fit.csv")["fill"]) == 0


def test_every_method_is_set_against_sieving_and_settling_at_its_point(tmp_path):
    files = _tree(tmp_path / "results")  # sieve at f 0.04 L 0.12: 10 % < 1 mm, 30 % < 2 mm, 80 % < 4 mm
    files.append(_write(tmp_path / "results/settle/gsd.csv", [1.0, 2.0, 4.0, 5.0], [0.1, 0.3, 0.8, 1.0], "settle",
                        "liggghts", "final", 0.04, 0.12))  # the sieve's curve: no distance
    comparison.report(files, tmp_path / "out")
    t = read_csv(tmp_path / "out/against_references.csv")
    here = t["liquid"] == 0.12
    assert sorted(set(t["reference"][here])) == ["settle liggghts", "sieve"]
    pair = here & (t["reference"] == "sieve") & (t["method"] == "settle liggghts")
    assert t["w1_log"][pair][0] == pytest.approx(0.0) and t["ks"][pair][0] == pytest.approx(0.0)
    comp = here & (t["reference"] == "settle liggghts") & (t["method"] == "component zeta=0.6")
    # component: 20 % below 4 mm against settling's 80 %; on the apertures the curves cross (no net shift)
    assert t["ks"][comp][0] == pytest.approx(0.6) and t["shift_log"][comp][0] == pytest.approx(0.0, abs=1e-12)
    leiden = here & (t["reference"] == "sieve") & (t["method"] == "leiden gamma=1")
    # 50 % below 2 mm against the sieve's 30 %: finer, by 0.2 ln 2, and nowhere coarser
    assert t["shift_log"][leiden][0] == pytest.approx(-0.2 * np.log(2)) == -t["w1_log"][leiden][0]
    assert set(t["reference"][~here]) == {"sieve"} and not (t["method"] == t["reference"]).any()
    assert (t["method"] == "leiden gamma=1").sum() == 3  # final frames only: the control has no rows


def test_shifts_set_each_effect_against_the_replicate_scatter(tmp_path):
    files = _tree(tmp_path / "results")  # leiden gamma 1: the same curve at both points and frames
    coarser = _write(tmp_path / "results/L03r1/gsd.csv", [0.5, 1.5, 3.0], [0.05, 0.4, 1.0], "leiden", "gamma=1",
                     "final", 0.04, 0.3, replicate=1)
    comparison.report(files + [coarser], tmp_path / "out")
    t = read_csv(tmp_path / "out/shifts.csv")
    leiden = t["method"] == "leiden gamma=1"
    liquid = leiden & (t["factor"] == "liquid") & (t["frame_to"] == "final")
    assert t["shift_log"][liquid][0] == pytest.approx(0.0) and t["replicates"][liquid][0] == 1
    # the control's own effect of L (network size and wetting alone), frame start at both points
    control = leiden & (t["factor"] == "liquid") & (t["frame_from"] == "start")
    assert len(t["method"][control]) == 1 and t["frame_to"][control][0] == "start"
    # the scatter: replicate 1 at L = 0.3 is coarser (on the 1, 2, 4 mm sieves F 0.05 / 0.4 vs 0.1 / 0.5)
    assert t["scatter_log"][liquid][0] == pytest.approx(0.15 * np.log(2))
    rotation = leiden & (t["factor"] == "rotation")
    assert len(t["method"][rotation]) == 2 and set(t["frame_from"][rotation]) == {"start"}
    sieve = t["method"] == "sieve"
    assert np.isnan(t["scatter_log"][sieve]).all() and t["shift_log"][sieve][0] == pytest.approx(0.0)
    # on the curves' own sizes (0.5, 1.5, 3 mm) the replicate's F 0.05 / 0.4 vs 0.1 / 0.5 weigh ln 3 and ln 2
    assert t["scatter_log_full"][liquid][0] == pytest.approx(0.05 * np.log(3) + 0.1 * np.log(2))
    assert t["full_over_scatter"][liquid][0] == pytest.approx(0.0)


def test_a_shift_above_the_top_sieve_is_seen_only_on_the_curves_own_sizes(tmp_path):
    # settling: 20 % seeds at 3 mm, the rest one granule of 9 mm at L 12 % and of 18 mm at L 30 %
    files = [_write(tmp_path / f"settle{q}/gsd.csv", [3.0, big], [0.2, 1.0], "settle", "liggghts", "final", 0.16, q)
             for q, big in [(0.12, 9.0), (0.3, 18.0)]]
    comparison.report(files, tmp_path / "out")
    t = read_csv(tmp_path / "out/shifts.csv")
    liquid = t["factor"] == "liquid"
    assert t["shift_log"][liquid][0] == pytest.approx(0.0)  # the sieves (top 4 mm) see 20 % below 4 mm twice
    assert t["shift_log_full"][liquid][0] == pytest.approx(0.8 * np.log(2))
    assert np.isnan(t["scatter_log_full"][liquid][0])  # one insertion


def test_summary_reads_the_study_s_landmarks_off_each_curve(tmp_path):
    # d_f 0.5 mm: 4 d_f = 2 mm; sieves 1, 2, 4 mm (top 4 mm)
    f = _write(tmp_path / "c/gsd.csv", [0.5, 1.5, 3.0, 9.0], [0.1, 0.25, 0.3, 1.0], "component", "zeta=0.6", "final",
               0.04, 0.12)
    t = read_csv(comparison.report([f], tmp_path / "out")[0])
    assert t["pan"][0] == pytest.approx(0.1) and t["below_4df"][0] == pytest.approx(0.25)
    assert t["4df_to_top_sieve"][0] == pytest.approx(0.05) and t["above_top_sieve"][0] == pytest.approx(0.7)


def test_summary_says_whether_the_drum_turned_the_bed(tmp_path, smoke_study):
    """A granulate run whose completion warns that the bed did not follow the drum (it rocked on the
    slipping wall) marks every GSD of it, and of a sieve run started from it; unknown runs stay blank."""
    import json

    from conftest import fake_run

    from granuflow.engine.runner import BED_NOT_FOLLOWING
    from granuflow.rundir import Point

    runs = {}
    for name, warn in (("slipped", True), ("turned", False)):
        (tmp_path / name).mkdir()
        run = fake_run(tmp_path / name, "granulate", smoke_study, Point(0.1, 0.12), {})
        if warn:
            done = json.loads((run / "run.complete.json").read_text())
            done["warnings"] = [f"GRANUFLOW WARNING: {BED_NOT_FOLLOWING}: its mean angular velocity is 0.004"]
            (run / "run.complete.json").write_text(json.dumps(done))
        runs[name] = run
    assert comparison.bed_follows_drum(str(runs["slipped"])) == "no"
    assert comparison.bed_follows_drum(str(runs["turned"])) == "yes"
    assert comparison.bed_follows_drum(str(tmp_path / "nowhere")) == "" and comparison.bed_follows_drum(None) == ""
    files = []
    for name, q in (("slipped", 0.12), ("turned", 0.3)):
        record = {"frame": "final", "point": {"fill": 0.04, "liquid": q}, "sieve_series_mm": SERIES,
                  "run": str(runs[name])}
        files.append(write_gsd(tmp_path / f"g{q}/gsd.csv", GSD(np.array([0.5, 3.0]), np.array([0.2, 1.0])),
                               "leiden", "gamma=1", 0.5, record))
    t = read_csv(comparison.report(files, tmp_path / "out")[0])
    assert list(t["bed_follows_drum"][np.argsort(t["liquid"])]) == ["no", "yes"]
    # once the runs are gone, the report's archive still knows
    for run in runs.values():
        (run / "run.complete.json").unlink()
    t = read_csv(comparison.report([tmp_path / "out/curves"], tmp_path / "again")[0])
    assert list(t["bed_follows_drum"][np.argsort(t["liquid"])]) == ["no", "yes"]
    archived = json.loads((tmp_path / "out/curves/final/leiden_1/f0.04_L0.12/gsd.json").read_text())["archived"]
    assert archived["run"]["config_hash"] and archived["from"] == str(files[0])


def test_the_archive_alone_reproduces_the_report_and_grows_with_new_runs(tmp_path):
    files = _tree(tmp_path / "results")
    out = tmp_path / "docs"
    comparison.report(files[:5], out)  # the first point
    first = {n: (out / n).read_text() for n in ("summary.csv", "shifts.csv", "best_fit.csv")}
    assert len(list((out / "curves").rglob("gsd.csv"))) == 5
    assert (out / "curves/final/sieve_moving_mesh/f0.04_L0.12/gsd.csv").read_bytes() == files[0].read_bytes()
    # from the archive alone, into the same directory: the same tables
    comparison.report([out / "curves"], out)
    assert {n: (out / n).read_text() for n in first} == first
    # the archive plus the second point's runs (the first point's too: the same results, kept once)
    t = read_csv(comparison.report([out / "curves", tmp_path / "results"], out)[0])
    assert set(t["liquid"]) == {0.12, 0.3} and len(t["method"]) == len(files)
    assert len(list((out / "curves").rglob("gsd.csv"))) == len(files)
    # the archive holds the last report's curves, no more
    comparison.report(files[5:], out)
    assert {float(p.parent.name.split("_L")[1]) for p in (out / "curves").rglob("gsd.csv")} == {0.3}
    assert not list(out.glob(".curves*"))


def test_a_rerun_replaces_its_archived_curve_and_the_archive_keeps_what_a_gone_run_knew(tmp_path):
    import json

    files = _tree(tmp_path / "results")
    out = tmp_path / "docs"
    comparison.report(files, out)
    rec = out / "curves/final/leiden_1/f0.04_L0.12/gsd.json"
    record = json.loads(rec.read_text())
    record["archived"]["bed_follows_drum"] = "no"  # what the run said before it was deleted
    rec.write_text(json.dumps(record))
    # the same result from a run that is gone (it knows nothing of the bed): the archive's copy wins, either order
    for inputs in ([tmp_path / "results", out / "curves"], [out / "curves", tmp_path / "results"]):
        t = read_csv(comparison.report(inputs, out)[0])
        row = (t["method"] == "leiden") & (t["frame"] == "final") & (t["liquid"] == 0.12)
        assert list(t["bed_follows_drum"][row]) == ["no"]
    # a point re-run with another result replaces its archived curve, and says so
    rerun = _write(tmp_path / "rerun/gsd.csv", [0.5, 1.5, 3.0], [0.2, 0.6, 1.0], "leiden", "gamma=1", "final",
                   0.04, 0.12, spanning=0.75)
    notes: list = []
    t = read_csv(comparison.report([out / "curves", rerun], out, notes)[0])
    row = (t["method"] == "leiden") & (t["frame"] == "final") & (t["liquid"] == 0.12)
    assert t["d50_mm"][row][0] == 1.5 and len(t["method"]) == len(files)
    assert len(notes) == 1 and "rerun/gsd.csv replaces the archived" in notes[0]
    # two runs that disagree: refused, both named
    other = _write(tmp_path / "other/gsd.csv", [0.5, 3.0], [0.5, 1.0], "leiden", "gamma=1", "final", 0.04, 0.12)
    with pytest.raises(GranuflowError, match=r"other/gsd.csv and .*rerun/gsd.csv hold different results"):
        comparison.collect([rerun, other])


def test_a_report_inside_its_results_does_not_read_its_own_archive(tmp_path):
    files = _tree(tmp_path / "results")
    out = tmp_path / "results/report"
    comparison.report([tmp_path / "results"], out)
    (out / ".curves.new/x").mkdir(parents=True)  # a half-written archive
    (out / ".curves.new/x/gsd.csv").write_bytes(files[0].read_bytes())
    files[-1].unlink()  # a point dropped since: it must not come back from the archive
    t = read_csv(comparison.report([tmp_path / "results"], out)[0])
    assert len(t["method"]) == len(files) - 1
    assert len(list((out / "curves").rglob("gsd.csv"))) == len(files) - 1


def test_curves_that_cannot_name_their_own_archive_directory_are_refused(tmp_path):
    a = _write(tmp_path / "a/gsd.csv", [1.0], [1.0], "settle", "x/../../escape", "final", 0.04, 0.12)
    with pytest.raises(GranuflowError, match="cannot name a directory of the archive"):
        comparison.report([a], tmp_path / "out")
    assert not (tmp_path / "escape").exists() and not (tmp_path / "out").exists()
    b = _write(tmp_path / "b/gsd.csv", [1.0], [1.0], "settle", "liggghts", "final", 0.04, 0.12)
    c = _write(tmp_path / "c/gsd.csv", [2.0], [1.0], "settle", "backend=liggghts", "final", 0.04, 0.12)
    with pytest.raises(GranuflowError, match="would share the archive's"):
        comparison.report([b, c], tmp_path / "out")


def test_a_run_wins_over_every_stale_archive_whatever_the_order(tmp_path):
    files = _tree(tmp_path / "results")
    comparison.report(files, tmp_path / "results/claims")  # an older report, left stale below
    rerun = _write(files[1], [0.5, 1.5, 3.0], [0.3, 0.6, 1.0], "leiden", "gamma=1", "final", 0.04, 0.12,
                   spanning=0.75)  # the point re-run in place
    comparison.report([tmp_path / "results"], tmp_path / "results/report")  # claims/ is an archive: skipped
    archives = [tmp_path / "results/claims/curves", tmp_path / "results/report/curves"]
    for inputs in ([*archives, rerun], [rerun, *reversed(archives)]):
        notes: list = []
        t = read_csv(comparison.report(inputs, tmp_path / "out", notes)[0])
        row = (t["method"] == "leiden") & (t["frame"] == "final") & (t["liquid"] == 0.12)
        assert t["d10_mm"][row][0] == 0.5 and t["d50_mm"][row][0] == 1.5
        assert len(notes) == 1 and "claims/curves" in notes[0]  # the stale archive, said; the fresh one agrees
    with pytest.raises(GranuflowError, match="two archives disagree"):
        comparison.collect(archives)


def test_a_resolution_scan_gets_its_fit_figure_and_a_short_list_none(tmp_path):
    files = _tree(tmp_path / "results")
    for g, hi in ((0.5, 5.0), (2.0, 2.5)):  # with gamma 1: three resolutions at f 0.04, L 0.12 only
        files.append(_write(tmp_path / f"results/g{g}/gsd.csv", [1.0, 2.0, hi], [0.2, 0.6, 1.0], "leiden",
                            f"gamma={g:g}", "final", 0.04, 0.12))
    _, figs = comparison.report(files, tmp_path / "out")
    fits = sorted(p.name for p in figs if p.name.startswith("fit_"))
    assert fits == ["fit_f0.04_L0.12.png"] and (tmp_path / "out" / fits[0]).stat().st_size > 10_000
    assert not list((tmp_path / "out").glob("fit_f0.04_L0.3*.png"))  # one resolution there: no scan
