"""DEM sieving with real LIGGGHTS on tiny states: passing, retention, clumps, mass, Froude, the GSD, end to end."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import fake_run

from granuflow import config
from granuflow.analysis import sieve as sieving
from granuflow.cli import main
from granuflow.engine.runner import run
from granuflow.errors import DeckError
from granuflow.io.datafile import GranularData, write_data
from granuflow.io.dump import read_state, write_dump
from granuflow.scenes import registry
from granuflow.scenes import sieve as scene
from granuflow.scenes.deck import DeckWriter
from granuflow.scenes.granulate import ATOM_COLUMNS
from granuflow.scenes.render import Point, render, write_run

T = 5e-3
pytestmark = pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS not installed")


def study_with(smoke_raw, **sieve):
    raw = {**smoke_raw, "sieve": {**smoke_raw.get("sieve", {}), **sieve}}
    return config.Study(config.validate(raw))


def state(diameters, positions, types=None) -> GranularData:
    n = len(diameters)
    d = np.asarray(diameters, float)
    return GranularData(box=np.array([[-0.02, 0.02], [-0.02, 0.02], [0.0, T]]), n_types=3, ids=np.arange(1, n + 1),
                        types=np.asarray(types if types is not None else np.where(d > 1.5e-3, 2, 1)),
                        diameter=d, density=np.full(n, 2900.0), x=np.asarray(positions, float),
                        image=np.zeros((n, 3), int), v=np.zeros((n, 3)), omega=np.zeros((n, 3)))


def sieve_run(tmp_path: Path, study, data, liquid=None, clumps=()) -> sieving.SieveResult:
    """Plan + render + run a sieve deck for a hand-made drum state (no granulate run needed)."""
    out = tmp_path / "sieve"
    deck = DeckWriter(out)
    liquid = np.zeros(data.n) if liquid is None else np.asarray(liquid, float)
    plan = scene.plan(study, data, liquid, deck, period=T, rigid_clumps=clumps)
    write_run(study, registry.get("sieve"), Point(0.1, 0.12), plan, deck)
    run(out)
    return sieving.analyse(out)


def level(result, aperture_mm):
    return int(np.flatnonzero(np.isclose(result.aperture_mm, aperture_mm))[0])


@pytest.mark.parametrize("mode", ["inertial_force", "moving_mesh"])
def test_small_spheres_pass_and_large_ones_stay(tmp_path, smoke_raw, mode):
    study = study_with(smoke_raw, apertures=[2e-3], random_offset=False, min_time=0.7, time_limit=0.8, shaking=mode)
    xs = [[-0.008, 0.0, 0.0025], [-0.004, 0.001, 0.001], [0.0, 0.0, 0.0025], [0.004, 0.0, 0.004],
          [0.008, 0.0, 0.0025]]
    d = [1.0e-3, 3e-3, 1.0e-3, 2.6e-3, 1.0e-3]  # 3 smaller than 2 mm, 2 larger
    r = sieve_run(tmp_path, study, state(d, xs))
    copies = r.n_particles.sum() // len(d)
    assert r.n_particles[level(r, 0.0)] == 3 * copies  # every small sphere reached the pan
    assert r.n_particles[level(r, 2.0)] == 2 * copies  # no large one did
    assert r.n_seeds[level(r, 2.0)] == 2 * copies


def test_rigid_clump_larger_than_the_aperture_is_retained(tmp_path, smoke_raw):
    study = study_with(smoke_raw, apertures=[2e-3], random_offset=False, min_time=0.3, time_limit=0.4)
    cross = [[0, 0, 0], [1e-3, 0, 0], [-1e-3, 0, 0], [0, 1e-3, 0], [0, -1e-3, 0], [0, 0, 1e-3], [0, 0, -1e-3]]
    xs = [[x + 0.004, y, z + 0.0025] for x, y, z in cross] + [[-0.006, 0.0, 0.0025]]
    data = state([1e-3] * 8, xs)  # 7 x 1 mm spheres as one 3 mm rigid body + one loose 1 mm sphere
    r = sieve_run(tmp_path, study, data, clumps=[list(range(1, 8))])
    copies = r.n_particles.sum() // 8
    assert r.n_particles[level(r, 2.0)] == 7 * copies  # the clumps, each made of spheres that would pass
    assert r.n_particles[level(r, 0.0)] == copies  # the loose sphere passed
    # fix rigid has no restart in LIGGGHTS: a clumped bed starts over rather than resume wrongly
    from granuflow.rundir import read_manifest

    assert not read_manifest(tmp_path / "sieve").run.resumable and not (tmp_path / "sieve/in.resume.liggghts").exists()


@pytest.mark.parametrize("mode", ["inertial_force", "moving_mesh"])
def test_mass_is_conserved_with_violent_shaking(tmp_path, smoke_raw, mode):
    # Fr_s = 6: particles jump; nothing may leave through the lid or the periodic faces
    # a larger skin: at this shaking the smoke skin lets particles outrun the neighbour list
    smoke_raw["simulation"]["skin"] = 6e-4
    study = study_with(smoke_raw, apertures=[4e-3, 2e-3], froude=6.0, amplitude=2e-3, level_margin=6e-3,
                       min_time=0.2, time_limit=0.25, shaking=mode)
    rng = np.random.default_rng(5)
    n = 30
    d = rng.choice([1e-3, 2e-3, 3e-3, 5e-3], n)
    xs = np.column_stack([np.linspace(-0.012, 0.012, n), rng.uniform(0.0, 0.03, n) - 0.015,
                          rng.uniform(0, T, n)])
    data = state(d, xs)
    r = sieve_run(tmp_path, study, data)
    info = json.loads((tmp_path / "sieve/manifest.json").read_text())["info"]
    assert r.n_particles.sum() == info["particles"]
    assert r.total == pytest.approx(info["total_mass"], rel=1e-5)
    log = (tmp_path / "sieve/log.liggghts").read_text()
    assert "Lost atoms" not in log
    # and the plates stayed whole (also where they cross the periodic faces while moving):
    # nothing wider than an aperture is below that plate
    final = read_state(tmp_path / "sieve/post/final.atoms")
    for plate in info["plates"][:-1]:
        below = final.x[:, 2] < plate["z"]
        assert below.any() and (2 * final.radius[below]).max() <= plate["aperture"] * (1 + 1e-6)


def deck_numbers(deck: str) -> dict:
    inertial = re.search(r"variable\s+finert atom mass\*(\S+)\*sin\((\S+)\*v_tnow\)", deck)
    wiggle = re.findall(r"wiggle amplitude (\S+) (\S+) (\S+) period (\S+)", deck)
    v0 = re.search(r"velocity\s+all set (\S+) (\S+) (\S+) units box", deck)
    return {"inertial": inertial, "wiggle": wiggle, "v0": v0}


def fake_granulate(tmp_path: Path, study, data, liquid) -> Path:
    """A completed granulate run dir holding a given state (what `render --from` needs)."""
    src = tmp_path / "granulate"
    (src / "post").mkdir(parents=True)
    write_data(src / "post/final.data", data)
    s = data.state(liquid)
    write_dump(src / "post/final.atoms", "ATOMS", [(0, s.box, ATOM_COLUMNS.split(), np.column_stack(
        [s.id, s.type, s.radius, s.mass, s.x, s.v, s.omega, s.liquid]))], "%.17g")
    fake_run(src, "granulate", study, Point(0.1, 0.12), {"final": {"atoms": "post/final.atoms", "pairs": None}})
    return src


@pytest.mark.parametrize("mode", ["inertial_force", "moving_mesh"])
def test_rendered_deck_has_the_configured_froude_and_amplitude(tmp_path, smoke_raw, mode):
    study = study_with(smoke_raw, froude=1.5, amplitude=1.5e-3, shaking=mode)
    data = state([1e-3, 2e-3], [[0, 0, 0.001], [0.004, 0, 0.003]])
    src = fake_granulate(tmp_path, study, data, np.array([0.0, 0.12]))
    out = render(study, "sieve", Point(0.1, 0.12), tmp_path / "deck", source=src)
    deck = (out / "in.liggghts").read_text()
    n = deck_numbers(deck)
    g = 9.81
    if mode == "inertial_force":
        accel, omega = float(n["inertial"].group(1)), float(n["inertial"].group(2))
        a = accel / omega**2
        assert a == pytest.approx(1.5e-3, rel=1e-12)
        assert accel / g == pytest.approx(1.5, rel=1e-12)
        assert float(n["v0"].group(1)) == pytest.approx(-a * omega, rel=1e-12)
        assert not n["wiggle"]  # meshes static in this mode
    else:
        assert n["inertial"] is None and n["v0"] is None
        meshes = re.findall(r"fix\s+(\S+) all mesh/surface", deck)
        assert len(n["wiggle"]) == len(meshes)
        for ax, ay, az, per in n["wiggle"]:
            assert float(ax) == float(ay) == float(az) == pytest.approx(1.5e-3, rel=1e-12)
            assert float(ax) * (2 * math.pi / float(per)) ** 2 / g == pytest.approx(1.5, rel=1e-12)
    assert len(re.findall(r"wall/gran .* mesh n_meshes", deck)) == 1  # LIGGGHTS allows one
    assert "pair/gran/local" not in deck  # no pair dumps
    assert "zplane" in deck  # the lid


def test_sieves_the_material_cannot_reach_are_skipped(tmp_path, smoke_raw):
    study = study_with(smoke_raw, apertures=[8e-3, 4e-3, 2.8e-3, 2e-3, 1.4e-3])
    data = state([1e-3, 1e-3, 2e-3], [[0, 0, 0.001], [0.003, 0, 0.001], [0.006, 0, 0.003]])
    src = fake_granulate(tmp_path, study, data, np.zeros(3))  # dry: no granule above the 2 mm seed
    out = render(study, "sieve", Point(0.1, 0.12), tmp_path / "deck", source=src)
    info = json.loads((out / "manifest.json").read_text())["info"]
    assert info["apertures_kept_mm"] == [2.0, 1.4]  # 2 mm kept as the guard sieve
    assert info["apertures_skipped_mm"] == [8.0, 4.0, 2.8]
    assert "skipped" in info["skip_reason"]
    stls = sorted(p.name for p in (out / "meshes").iterdir())
    assert stls == ["pan.stl", "sieve_1p40mm.stl", "sieve_2p00mm.stl"]


def test_gsd_from_levels():
    r = sieving.SieveResult(aperture_mm=np.array([4.0, 2.0, 1.0, 0.0]), z_plate=np.zeros(4),
                            mass=np.array([1.0, 2.0, 3.0, 4.0]), n_particles=np.ones(4, int),
                            n_fines=np.ones(4, int), n_seeds=np.zeros(4, int), end_reason="steady", end_time=1.0,
                            skipped_mm=[8.0], fine_diameter_mm=0.5, sieve_series_mm=(0, 1, 1.41, 2, 2.83, 4, 8),
                            mode="moving_mesh", record={})
    g = r.gsd()
    assert list(g.size_mm) == [0.0, 1.0, 2.0, 4.0, 8.0]  # top retained mass -> next (skipped) size
    assert np.allclose(g.cum_mass_fraction, [0.0, 0.4, 0.7, 0.9, 1.0])
    r.aperture_mm = np.array([2 * math.sqrt(2), math.sqrt(2), 1.0, 0.0])  # exact sqrt(2) series
    assert list(r.gsd().size_mm) == [0.0, 1.0, 1.41, 2.83, 8.0]  # written as the design's labels
    r.aperture_mm = np.array([4.0, 2.0, 1.0, 0.0])
    r.mass = np.array([0.0, 2.0, 3.0, 5.0])  # nothing on the top sieve: ends there
    assert list(r.gsd().size_mm) == [0.0, 1.0, 2.0, 4.0]
    assert r.gsd().cum_mass_fraction[-1] == 1.0


def test_smoke_granulate_state_end_to_end(tmp_path, smoke_study, granulate_run):
    raw = json.loads(json.dumps(smoke_study.cfg))
    raw["sieve"].update(time_limit=0.05, min_time=0.02)
    study = config.Study(config.validate(raw))
    out = render(study, "sieve", Point(0.1, 0.12), tmp_path / "sieve", source=granulate_run)
    record = run(out)
    assert record.end_reason in ("steady", "time_limit") and record.end_time > 0
    assert not (out / "post/gsd.csv").exists()  # post-processing is the sieve verb's, not the runner's
    assert main(["sieve", str(out)]) == 0
    gsd_csv = (out / "post/gsd.csv").read_text().splitlines()
    assert gsd_csv[0] == "method,param,size_mm,s_over_df,cum_mass_fraction"
    assert gsd_csv[-1].endswith(",1")
    assert main(["sieve", str(out), "--out", str(tmp_path / "g.csv")]) == 0
    assert (tmp_path / "g.csv").read_text() == (out / "post/gsd.csv").read_text()
    assert (tmp_path / "levels.csv").exists() and (tmp_path / "gsd.png").stat().st_size > 0
    rec = json.loads((tmp_path / "g.json").read_text())
    assert rec["point"] == {"fill": 0.1, "liquid": 0.12} and rec["sieve_series_mm"] == [0.0, 1.41, 2.0, 2.83, 4.0]
    assert rec["end_reason"] == record.end_reason
    over_time = np.genfromtxt(tmp_path / "gsd_time.csv", delimiter=",", names=True)
    assert np.all(np.diff(over_time["time_s"]) > 0) and over_time["time_s"][-1] == pytest.approx(record.end_time)
    assert over_time["on_4mm"][0] > 0.9  # the bed starts on the top sieve
    assert over_time["ks_to_final"][0] > 0.02 and over_time["ks_to_final"][-1] < 1e-4  # the last check is the end
    assert np.allclose(over_time["counted_mass_fraction"], 1.0, atol=1e-4)


def test_inertial_force_reproduces_the_moving_stack_relative_motion(tmp_path, smoke_raw):
    """One 2 mm sphere bouncing on a 1 mm sieve: its motion relative to the plates is the same in
    both modes until impacts amplify round-off (checked over 3 cycles, 0.06 s)."""
    paths = {}
    for mode in ("inertial_force", "moving_mesh"):
        study = study_with(smoke_raw, apertures=[1e-3], random_offset=False, min_time=0.06, time_limit=0.06,
                           shaking=mode, dump_interval=100)
        sieve_run(tmp_path / mode, study, state([2e-3], [[0.0, 0.0, 0.0025]], types=[1]))
        snaps = sorted((tmp_path / mode / "sieve/dumps").glob("snap.*.atoms"), key=lambda p: int(p.name.split(".")[1]))
        paths[mode] = np.array([[int(p.name.split(".")[1]), *map(float, p.read_text().splitlines()[9].split()[3:6])]
                                for p in snaps])
    a, b = paths["inertial_force"], paths["moving_mesh"]
    assert len(a) == len(b) == 61 and np.array_equal(a[:, 0], b[:, 0])
    sh = scene.shaking(study["sieve"])
    stack = sh["amplitude"] * np.sin(sh["omega"] * b[:, 0] * study["simulation"]["timestep"])
    rel_moving = b[:, 1:] - stack[:, None]
    rel_inertial = a[:, 1:] - a[0, 1:] + b[0, 1:]
    assert np.ptp(rel_moving[:, 2]) > 5e-4  # it really bounced (~1 mm)
    assert np.abs(rel_inertial - rel_moving).max() < 2e-6  # dumps print 6 digits: ~1e-7 m here


def test_a_state_without_type_1_is_refused_before_liggghts(tmp_path, smoke_raw):
    study = study_with(smoke_raw, apertures=[2e-3])
    with pytest.raises(DeckError, match="no atom of type 1"):
        scene.plan(study, state([2e-3], [[0.0, 0.0, 0.0025]], types=[2]), np.zeros(1), DeckWriter(tmp_path / "d"),
                   period=T)


def _compare_progress_tables(table: Path, tmp_path: Path) -> None:
    """`granuflow sieve-compare` on a real progress table: against itself no shift; against a copy with every
    level's mass on the pan (finer) a negative shift at every check; a table without its record is refused."""
    assert main(["sieve-compare", str(table), str(table), "--out", str(tmp_path / "same.csv")]) == 0
    same = np.genfromtxt(tmp_path / "same.csv", delimiter=",", names=True)
    assert len(same) >= 2 and np.all(same["shift_log_b_vs_a"] == 0) and np.all(same["ks"] == 0)
    rows = table.read_text().splitlines()
    header = rows[0].split(",")
    on = [k for k, name in enumerate(header) if name.startswith("on_")]
    fine = [header]
    for line in rows[1:]:
        v = line.split(",")
        fine.append([("1" if header[k] == "on_pan" else "0") if k in on else x for k, x in enumerate(v)])
    finer = tmp_path / "finer.csv"
    finer.write_text("\n".join(",".join(r) for r in fine) + "\n")
    shutil.copy(table.with_suffix(".json"), finer.with_suffix(".json"))
    assert main(["sieve-compare", str(table), str(finer), "--out", str(tmp_path / "vs_finer.csv")]) == 0
    vs = np.genfromtxt(tmp_path / "vs_finer.csv", delimiter=",", names=True)
    assert len(vs) == len(same) and np.all(vs["shift_log_b_vs_a"] < 0) and np.all(vs["d50_b_mm"] < vs["d50_a_mm"])
    # two insertions per point, swapped at the second: the mean shift cancels, the scatter is the shift itself
    assert main(["sieve-compare", str(table), str(finer), "--replicate", str(finer), str(table),
                 "--out", str(tmp_path / "replicated.csv")]) == 0
    rep = np.genfromtxt(tmp_path / "replicated.csv", delimiter=",", names=True)
    assert np.allclose(rep["shift_log_r0"], vs["shift_log_b_vs_a"]) and np.allclose(rep["shift_log_r1"], -rep["shift_log_r0"])
    assert np.allclose(rep["shift_log_b_vs_a"], 0) and np.allclose(rep["scatter_log"], np.abs(vs["shift_log_b_vs_a"]))
    assert np.all(rep["shift_over_scatter"] < 1e-9)
    assert main(["sieve-compare", str(table), str(finer), "--replicate", str(finer), str(table)[:-4] + "_none.csv",
                 "--out", str(tmp_path / "x.csv")]) != 0  # a replicate table that is not there
    finer.with_suffix(".json").unlink()
    with pytest.raises(DeckError, match="no record finer.json"):
        sieving.read_progress(finer)


@pytest.mark.engine
def test_an_interrupted_sieve_resumes_from_its_restart_file(tmp_path, smoke_raw, granulate_run):
    """Long sieves run in pieces: killed after a restart file, run again, it carries on from it (the
    moving plates' phase comes from the restart) and ends at the same step as an uninterrupted run."""
    import signal
    import subprocess
    import sys
    import time

    from granuflow.engine.logwatch import LogWatcher

    raw = {**smoke_raw, "simulation": {**smoke_raw["simulation"], "restart_interval": 2000}}
    study = study_with(raw, min_time=0.1, time_limit=0.1, shaking="moving_mesh")
    out = render(study, "sieve", Point(0.1, 0.12), tmp_path / "sieve", source=granulate_run)
    resume = (out / "in.resume.liggghts").read_text()
    assert "read_restart" in resume and "restart         2000 restart/sieve.*.restart" in resume
    for fresh_only in ("read_data", "reset_timestep", "velocity  "):  # state, step and phase come from the restart
        assert fresh_only not in resume
    proc = subprocess.Popen([sys.executable, "-m", "granuflow.cli.__main__", "run", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "log.liggghts").exists() and LogWatcher(out / "log.liggghts").poll().last.get("Step", 0) >= 5000:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert (out / "run.failed.json").exists() and not (out / "post/final.atoms").exists()
    with pytest.raises(DeckError, match="has not completed"):
        sieving.analyse(out)  # no gsd.csv from an unfinished run ...
    assert main(["sieve", str(out), "--progress", "--out", str(tmp_path / "so_far.csv")]) == 0  # ... only its progress
    so_far = np.genfromtxt(tmp_path / "so_far.csv", delimiter=",", names=True)
    assert len(so_far) >= 2 and 0 < so_far["time_s"][-1] < 0.1 and np.all(np.diff(so_far["time_s"]) > 0)
    assert so_far["ks_to_latest"][-1] == 0 and so_far["on_4mm"][0] > 0.9
    assert not (tmp_path / "gsd.csv").exists() and not (out / "post/gsd.csv").exists()
    assert json.loads((tmp_path / "so_far.json").read_text())["finished"] is False
    _compare_progress_tables(tmp_path / "so_far.csv", tmp_path)
    assert (out / "restart" / f"forced.{LogWatcher(out / 'log.liggghts').poll().last['Step']:.0f}.restart").exists()
    record = run(out)  # from the restart LIGGGHTS wrote when signalled, between two checks
    assert record.resumed_from_step > 5000
    assert record.end_reason in ("steady", "time_limit") and (record.end_reason == "steady" or record.steps == 10000)
    # it runs on to the next check first: the checks and the end are the uninterrupted run's
    uninterrupted = shutil.copytree(out, tmp_path / "uninterrupted", ignore=shutil.ignore_patterns(
        "restart", "dumps", "post", "log.liggghts", "*.json", "pieces.jsonl", "screen.txt"))
    shutil.copy(out / "manifest.json", uninterrupted)
    again = run(uninterrupted)
    assert again.resumed_from_step == 0 and (again.end_reason, again.steps) == (record.end_reason, record.steps)
    (t_a, m_a), (t_b, m_b) = sieving.level_history(uninterrupted), sieving.level_history(out)
    assert np.array_equal(t_a, t_b)  # the masses agree to the last digit here; a resume need not (README)
    assert np.allclose(m_a, m_b, rtol=0, atol=0.02 * m_a[0].sum())
    levels = (out / "post/levels.txt").read_text()
    assert levels.startswith("t ") and f"# resumed at t = {record.resumed_from_step * 1e-5:g}" in levels
    result = sieving.analyse(out)  # mass conserved, every particle on a level
    assert result.n_particles.sum() == read_state(out / "post/final.atoms").id.size
    latest, _ = sieving.progress(out)  # the finished run's checks: its own end, not "unfinished"
    assert latest.end_reason == record.end_reason and sieving.progress_record(latest)["finished"] is True
    times, masses = sieving.level_history(out)  # the resumed run's checks replace the interrupted run's
    checks = round(record.end_time / study["sieve"]["check_interval"])
    assert len(times) == checks and np.all(np.diff(times) > 0)
    assert np.allclose(masses.sum(axis=1), result.total, rtol=1e-4)
