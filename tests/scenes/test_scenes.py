"""Real LIGGGHTS runs of the smoke case: fill, then granulate."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import SMOKE, SMOKE_FILL, SMOKE_LIQUID

from granuflow.errors import DeckError
from granuflow.engine.runner import run
from granuflow.io.dump import open_dump, read_state
from granuflow.scenes.render import Point, render


def test_fill_counts_match_config_and_bed_settles(fill_run, smoke_study):
    want = smoke_study.counts(SMOKE_FILL)
    s = read_state(fill_run / "post" / "final.atoms")
    assert abs(np.sum(s.type == 1) - want.fines) <= 1
    assert abs(np.sum(s.type == 2) - want.seeds) <= 1
    done = json.loads((fill_run / "run.complete.json").read_text())
    assert done["markers"]["end"]["reason"] in ("steady", "time_limit")
    assert float(done["markers"]["end"]["vrms"]) < 0.05
    # a settled bed lies in the drum's lower half, inside the wall
    r = np.hypot(s.x[:, 0], s.x[:, 1])
    assert np.all(r + s.radius <= smoke_study.radius * 1.001)
    assert np.mean(s.x[:, 1]) < -0.3 * smoke_study.radius
    # radii from the config
    assert set(np.round(s.radius * 2e3, 6)) == {1.0, 2.0}


def test_granulate_wets_only_the_seeds_with_L(granulate_run):
    s = read_state(granulate_run / "post" / "start.atoms")
    assert np.all(s.liquid[s.type == 2] == pytest.approx(SMOKE_LIQUID, rel=1e-12))
    assert np.all(s.liquid[s.type == 1] == 0.0)


def test_wall_particles_move_with_the_drum(granulate_run, smoke_study):
    s = read_state(granulate_run / "post" / "final.atoms")
    r = np.hypot(s.x[:, 0], s.x[:, 1])
    near = r + s.radius > smoke_study.radius - 0.3e-3
    assert near.sum() >= 10
    v_t = (s.x[near, 0] * s.v[near, 1] - s.x[near, 1] * s.v[near, 0]) / r[near]  # > 0: counter-clockwise
    wall = smoke_study.omega * smoke_study.radius
    assert 0.4 * wall < v_t.mean() < 1.1 * wall


def test_dumps_have_the_columns_later_stages_need(granulate_run):
    atoms = open_dump(granulate_run / "post" / "final.atoms")[-1]
    for col in ("id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz",
                "liquid"):
        assert atoms.has(col), col
    pairs = open_dump(granulate_run / "post" / "final.pairs", "pair")[-1]
    assert pairs.data.shape[1] == 33
    ids = pairs.column("id_i")
    assert np.all(ids == np.round(ids)) and ids.min() >= 1
    assert (pairs.column("delta") < 0).any(), "bridge-only pairs are listed"
    state_ids = set(read_state(granulate_run / "post" / "final.atoms").id)
    assert set(ids.astype(int)) <= state_ids


def test_granulate_carries_state_for_later_scenes(granulate_run):
    data = (granulate_run / "post" / "final.data").read_text()
    assert "Atoms" in data and "Velocities" in data
    final = read_state(granulate_run / "post" / "final.atoms")
    assert data.count("\n") > len(final) and final.liquid.max() > 0  # the liquid travels in the atom dump
    # liquid is conserved by bridge rupture transfers (to the dump's printed precision)
    vol = 4 / 3 * np.pi * final.radius**3
    start = read_state(granulate_run / "post" / "start.atoms")
    assert np.sum(vol * final.liquid) == pytest.approx(np.sum(4 / 3 * np.pi * start.radius**3 * start.liquid),
                                                        rel=1e-4)


def test_manifest_records_what_was_rendered_from_what(granulate_run, fill_run, smoke_study):
    m = json.loads((granulate_run / "manifest.json").read_text())
    assert m["scene"] == "granulate" and m["point"] == {"fill": SMOKE_FILL, "liquid": SMOKE_LIQUID}
    assert m["config"]["hash"] == smoke_study.restrict(m["config"]["keys"]).hash
    assert m["bridge_model"] == smoke_study.bridge_model.as_dict() and m["seed_type"] == 2
    assert m["sieve_series_mm"] == [0.0, 1.41, 2.0, 2.83, 4.0]
    assert m["source"]["dir"] == str(fill_run.resolve())
    assert set(m["files"]) >= {"in.liggghts", "in.resume.liggghts", "meshes/drum.stl", "inputs/bed.data"}
    deck = (granulate_run / "in.liggghts").read_text()
    assert f"surfaceLiquidContent {SMOKE_LIQUID!r}" in deck
    assert "cohesion washino/capillary/viscous" in deck
    assert "cohesion" not in (fill_run / "in.liggghts").read_text()  # the dry fill skips the bridge model


def test_granulate_needs_a_completed_fill(smoke_study, fill_run, granulate_run, tmp_path):
    with pytest.raises(DeckError, match="pass --from DIR"):
        render(smoke_study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "g")
    with pytest.raises(DeckError, match="is a 'granulate' run; scene 'granulate' needs a 'fill' run"):
        render(smoke_study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "g", source=granulate_run)
    with pytest.raises(DeckError, match="needs --liquid"):
        render(smoke_study, "granulate", Point(SMOKE_FILL), tmp_path / "g", source=fill_run)
    fresh = tmp_path / "fill"
    render(smoke_study, "fill", Point(SMOKE_FILL), fresh)
    with pytest.raises(DeckError, match="has not completed"):
        render(smoke_study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "g", source=fresh)
    assert not (tmp_path / "g").exists()
    assert not list(tmp_path.glob(".g.*")), "no staging directory left behind"


def test_a_replicate_is_another_insertion_of_the_same_bed(smoke_study, fill_run, tmp_path):
    other = render(smoke_study, "fill", Point(SMOKE_FILL, None, 1), tmp_path / "fill_r1")
    m = json.loads((other / "manifest.json").read_text())
    assert m["point"] == {"fill": SMOKE_FILL, "liquid": None, "replicate": 1}
    assert "replicate" not in json.loads((fill_run / "manifest.json").read_text())["point"]  # replicate 0: as before
    run(other)
    a, b = read_state(fill_run / "post/final.atoms"), read_state(other / "post/final.atoms")
    assert len(a) == len(b) and (a.type == 2).sum() == (b.type == 2).sum()  # the same bed ...
    assert np.abs(a.x[np.argsort(a.id)] - b.x[np.argsort(b.id)]).max() > 1e-3  # ... inserted elsewhere
    with pytest.raises(DeckError, match="is replicate 0, not 1"):
        render(smoke_study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID, 1), tmp_path / "g", source=fill_run)
    g = render(smoke_study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID, 1), tmp_path / "g", source=other)
    assert json.loads((g / "manifest.json").read_text())["point"]["replicate"] == 1


def test_granulate_refuses_a_bed_filled_with_other_particles(fill_run, smoke_raw, tmp_path):
    from granuflow import config

    smoke_raw["particles"]["seeds"]["density"] = 1500
    other = config.Study(config.validate(smoke_raw))
    with pytest.raises(DeckError, match=r"was filled with other particles settings \(seeds\); re-run the fill"):
        render(other, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "g", source=fill_run)


def test_moving_mesh_rotation_turns_the_bed_too(fill_run, smoke_raw, tmp_path):
    from granuflow import config
    from granuflow.engine.runner import run

    smoke_raw["drum"]["rotation"] = "moving_mesh"
    study = config.Study(config.validate(smoke_raw))
    deck = tmp_path / "g"
    render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), deck, source=fill_run)
    text = (deck / "in.liggghts").read_text()
    assert "move/mesh mesh drum rotate origin 0. 0. 0. axis 0. 0. 1. period 1.0" in text
    assert "surface_ang_vel" not in text
    run(deck)
    s = read_state(deck / "post" / "final.atoms")
    r = np.hypot(s.x[:, 0], s.x[:, 1])
    near = r + s.radius > study.radius - 0.3e-3
    v_t = (s.x[near, 0] * s.v[near, 1] - s.x[near, 1] * s.v[near, 0]) / r[near]
    assert 0.4 * study.omega * study.radius < v_t.mean() < 1.1 * study.omega * study.radius


def test_render_takes_the_replicate_as_a_number_or_as_the_folder_suffix(tmp_path):
    from click.testing import CliRunner

    from granuflow.cli import _register, cli

    _register()
    for given, expected in (("_r2", 2), ("2", 2), ("", 0)):
        out = tmp_path / f"fill{given or 'none'}"
        res = CliRunner().invoke(cli, ["render", str(SMOKE), "--scene", "fill", "--fill", str(SMOKE_FILL),
                                       "--replicate", given, "--out", str(out)])
        assert res.exit_code == 0, res.output
        assert json.loads((out / "manifest.json").read_text())["point"].get("replicate", 0) == expected
    res = CliRunner().invoke(cli, ["render", str(SMOKE), "--scene", "fill", "--fill", str(SMOKE_FILL),
                                   "--replicate", "r2", "--out", str(tmp_path / "bad")])
    assert res.exit_code != 0 and "'r2': expected a replicate number" in res.output


def test_a_source_whose_completion_is_of_another_deck_is_refused(smoke_study, fill_run, tmp_path):
    """A run re-rendered (another config) after it completed: its run.complete.json describes the old
    deck's state, so nothing may start from it until it has run again."""
    import shutil

    src = tmp_path / "fill"
    shutil.copytree(fill_run, src)
    record = json.loads((src / "run.complete.json").read_text())
    (src / "run.complete.json").write_text(json.dumps({**record, "config_hash": "0123456789abcdef"}))
    with pytest.raises(DeckError, match="re-rendered since"):
        render(smoke_study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "gran", source=src)


def test_the_drum_wall_takes_its_own_rolling_friction_and_reuses_the_fill(fill_run, granulate_run, smoke_raw, tmp_path):
    from granuflow import config
    from granuflow.analysis.bed_motion import bed_motion
    from granuflow.engine.runner import run

    smoke_raw["drum"]["wall_rolling_friction"] = 0.5
    study = config.Study(config.validate(smoke_raw))
    deck = tmp_path / "g"
    render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), deck, source=fill_run)  # same fill accepted
    rolling = next(line for line in (deck / "in.liggghts").read_text().splitlines() if "RollingFriction" in line)
    r = smoke_raw["material"]["rolling_friction"]
    # pairs (1..3, 1..3) row by row: every pair with type 3 (the wall) takes the wall's value
    assert rolling.split()[-9:] == [repr(float(v)) for v in (r, r, 0.5, r, r, 0.5, 0.5, 0.5, 0.5)]
    run(deck)
    # a sphere that cannot spin on the wall spins less than the default one
    spin_wall = bed_motion(deck)["contact_spin"][-1]
    spin_default = bed_motion(granulate_run)["contact_spin"][-1]
    assert spin_wall < 0.5 * spin_default, (spin_wall, spin_default)  # measured 0.05 vs 0.23


def test_lifters_are_walls_the_bed_is_filled_between_and_carried_by(smoke_raw, fill_run, tmp_path):
    smooth_fill = fill_run
    from granuflow import config
    from granuflow.analysis.bed_motion import bed_motion
    from granuflow.engine.runner import run
    from granuflow.geometry.drum import profile_of, wall_nearest

    smoke_raw["drum"].update({"lifters": 6, "lifter_height": 2e-3, "lifter_width": 1e-3, "rotation": "moving_mesh"})
    study = config.Study(config.validate(smoke_raw))
    fill, gran = tmp_path / "fill", tmp_path / "g"
    render(study, "fill", Point(SMOKE_FILL), fill)
    run(fill)  # the runner checks the inserted counts
    render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), gran, source=fill)
    run(gran)
    profile = profile_of(study["drum"])
    for state, turned in ((fill / "post" / "final.atoms", 0.0),
                          (gran / "post" / "final.atoms", study.omega * study.granulate_steps() * study["simulation"]["timestep"])):
        s = read_state(state)
        gap = wall_nearest(s.x[:, 0], s.x[:, 1], profile, turned)[0] - s.radius
        assert gap.min() > -0.05 * s.radius.min(), state  # nothing inside a bar: they are walls to LIGGGHTS
        assert np.all(np.hypot(s.x[:, 0], s.x[:, 1]) < study.radius)
    t = bed_motion(gran)
    assert t["wall_contacts"][-1] > 0 and t["wall_omega"][-1] > 0.5
    # a drum with lifters does not start from a smooth drum's fill
    with pytest.raises(DeckError, match=r"was filled with other drum settings \(lifter_height, lifter_width, lifters\)"):
        render(study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "g2", source=smooth_fill)


def test_a_deck_rendered_before_an_optional_key_existed_is_still_the_same_deck(fill_run, smoke_study):
    import json

    from granuflow.rundir import read_manifest
    from granuflow.scenes import fill

    # what fills recorded before drum.lifters existed: READS without the lifter keys
    path = fill_run / "manifest.json"
    data = json.loads(path.read_text())
    assert not any("lifter" in k for k in data["config"]["keys"])  # absent keys are not recorded
    old = read_manifest(fill_run)
    record = render(smoke_study, "fill", Point(SMOKE_FILL), fill_run)  # an identical deck: kept as it is
    assert read_manifest(fill_run).same_deck(old) and record == fill_run
    assert any("lifter" in k for k in fill.READS)
