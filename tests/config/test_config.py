"""Config validation: every kind of bad input names the key, the value and what is allowed."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml
from conftest import SMOKE, STUDY

from granuflow import config
from granuflow.errors import ConfigError


def write(tmp_path, raw, name="c.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw))
    return p


def check_cli(path):
    return subprocess.run([sys.executable, "-m", "granuflow.cli.__main__", "check", str(path)],
                          capture_output=True, text=True)


def test_study_config_is_table_3():
    s = config.load(STUDY)
    assert s["drum"] == {"diameter": 0.1, "thickness": 0.005, "rpm": 36, "revolutions": 10,
                         "chord_tolerance": 5e-5, "rotation": "surface_velocity"}
    assert s["material"]["youngs_modulus"] == 5.7e6 and s["simulation"]["timestep"] == 5e-6
    assert s["sweep"] == {"fill_levels": [0.04, 0.08, 0.16], "liquid_contents": [0.12, 0.30], "replicates": 1}
    # the shared notes measured 7199 fines + 113 seeds at f = 4 % with the same assumptions
    c = s.counts(0.04)
    assert abs(c.fines - 7199) <= 1 and c.seeds == 113


def test_smoke_and_study_pass_check_cli():
    for path in (SMOKE, STUDY):
        res = check_cli(path)
        assert res.returncode == 0, res.stderr
        assert "ok (config hash" in res.stdout


def test_every_shipped_config_loads():
    shipped = sorted((SMOKE.parent).glob("*.yaml"))
    assert len(shipped) >= 8  # smoke, study, its variants and diagnostics
    for path in shipped:
        config.load(path)  # raises ConfigError naming the key


def test_defaults_are_filled(smoke_raw):
    smoke_raw["liquid"].pop("min_separation_ratio")
    cfg = config.validate(smoke_raw)
    assert cfg["liquid"]["min_separation_ratio"] == 0.02
    assert cfg["liquid"]["bridge_volume_fraction"] == 0.05


def test_yaml_exponents_without_dot_sign_are_floats():
    assert config.read_yaml("a: 5.7e6\nb: 1e-5\nc: 12") == {"a": 5.7e6, "b": 1e-5, "c": 12}


@pytest.mark.parametrize("edit, expect", [
    (lambda c: c["drum"].update(rpmm=3), r"drum\.rpmm: unknown key; allowed keys here: .*rpm"),
    (lambda c: c.update(colour="red"), r"colour: unknown key"),
    (lambda c: c["drum"].update(rpm="fast"), r'drum\.rpm = "fast" rev/min: not allowed; allowed: a value of type number'),
    (lambda c: c["drum"].update(rpm=-3), r"drum\.rpm = -3 rev/min: not allowed; allowed: > 0 rev/min"),
    (lambda c: c["material"].update(poisson_ratio=0.7), r"material\.poisson_ratio = 0\.7: not allowed; allowed: <= 0\.5"),
    (lambda c: c["sweep"].update(fill_levels=[0.1, 0.9]), r"sweep\.fill_levels\[1\] = 0\.9: not allowed; allowed: <= 0\.4"),
    (lambda c: c["drum"].update(rotation="spin"), r"drum\.rotation = \"spin\": not allowed; allowed: one of surface_velocity, moving_mesh"),
    (lambda c: c.pop("material"), r"material: required key is missing"),
])
def test_schema_errors_name_key_value_and_range(tmp_path, smoke_raw, edit, expect):
    edit(smoke_raw)
    path = write(tmp_path, smoke_raw)
    with pytest.raises(ConfigError, match=expect):
        config.load(path)
    res = check_cli(path)
    assert res.returncode == 2
    assert str(path) in res.stderr


def test_timestep_above_rayleigh_fraction(tmp_path, smoke_raw):
    smoke_raw["simulation"]["timestep"] = 4e-5
    with pytest.raises(ConfigError, match=r"simulation\.timestep = 4e-05 s is 0\.65 of the smallest particle's "
                                          r"Rayleigh time \(6\.17e-05 s\); allowed: <= 0\.2 x T_R = 1\.23e-05 s"):
        config.load(write(tmp_path, smoke_raw))


def test_drum_too_small_for_particles(tmp_path, smoke_raw):
    smoke_raw["drum"]["diameter"] = 0.015
    with pytest.raises(ConfigError, match=r"drum\.diameter = 0\.015 m: too small for 0\.002 m particles; "
                                          r"allowed: >= 10 particle diameters = 0\.02 m"):
        config.load(write(tmp_path, smoke_raw))


def test_slice_too_thin_for_periodic_images(tmp_path, smoke_raw):
    smoke_raw["drum"]["thickness"] = 0.003
    with pytest.raises(ConfigError, match=r"drum\.thickness = 0\.003 m: a particle would meet its own periodic image"):
        config.load(write(tmp_path, smoke_raw))


@pytest.mark.parametrize("drum, expect", [
    ({"lifters": 4}, r"drum\.lifters = 4: needs drum\.lifter_height, drum\.lifter_width"),
    ({"lifters": 4, "lifter_height": 1e-3, "lifter_width": 1e-3},
     r"drum\.rotation = surface_velocity: not allowed with drum\.lifters; allowed: moving_mesh"),
    ({"lifters": 4, "lifter_height": 5e-3, "lifter_width": 1e-3, "rotation": "moving_mesh"},
     r"drum\.lifter_height = 0\.005 m: not allowed; allowed: <= a quarter of the radius = 0\.00375 m"),
    ({"lifters": 32, "lifter_height": 1e-3, "lifter_width": 2e-3, "rotation": "moving_mesh"},
     r"drum\.lifter_width = 0\.002 m: 32 bars this wide would touch; allowed: < half the chord"),
    ({"lifters": 1, "lifter_height": 1e-3, "lifter_width": 1e-3, "rotation": "moving_mesh"},
     r"drum\.lifters = 1: not allowed; allowed: >= 2"),
    ({"lifters": 4, "lifter_height": 3.75e-3, "lifter_width": 1e-3, "rotation": "moving_mesh"},
     r"fill_levels\[0\] = 0\.3: the loose bed to insert would fill .* of the circle inside the lifters' tips "
     r"\(drum\.lifter_height\); allowed: fill level <= 0\.211"),
])
def test_lifters_need_their_size_a_turning_mesh_and_room(tmp_path, smoke_raw, drum, expect):
    smoke_raw["drum"].update(drum)
    smoke_raw["sweep"]["fill_levels"] = [0.3]  # fits the smooth drum (<= 0.375)
    with pytest.raises(ConfigError, match=expect):
        config.load(write(tmp_path, smoke_raw))


def test_optional_keys_left_out_leave_the_scene_hash_alone(smoke_raw):
    plain = config.Study(config.validate(smoke_raw))
    smoke_raw["drum"].update({"lifters": 4, "lifter_height": 1e-3, "lifter_width": 1e-3, "rotation": "moving_mesh"})
    barred = config.Study(config.validate(smoke_raw))
    keys = ("drum.diameter", "drum.lifters", "drum.lifter_height")
    assert plain.restrict(keys).cfg == {"drum": {"diameter": 0.03}}
    assert barred.restrict(keys).cfg["drum"]["lifters"] == 4
    with pytest.raises(KeyError):
        plain.restrict(("drum.no_such_key",))


def test_fill_level_that_does_not_fit(tmp_path, smoke_raw):
    smoke_raw["sweep"]["fill_levels"] = [0.1, 0.39]
    with pytest.raises(ConfigError, match=r"sweep\.fill_levels\[1\] = 0\.39: the loose bed to insert would fill "
                                          r"94% of the drum; allowed: fill level <= 0\.375"):
        config.load(write(tmp_path, smoke_raw))


def test_fill_level_with_no_seeds(tmp_path, smoke_raw):
    smoke_raw["sweep"]["fill_levels"] = [0.005]
    smoke_raw["particles"]["seed_mass_fraction"] = 0.01
    with pytest.raises(ConfigError, match=r"gives 0 seeds and .* fines in this drum"):
        config.load(write(tmp_path, smoke_raw))


def test_fines_not_smaller_than_seeds(tmp_path, smoke_raw):
    smoke_raw["particles"]["fines"]["diameter"] = 0.002
    with pytest.raises(ConfigError, match=r"particles\.fines\.diameter = 0\.002 m: not allowed; allowed: < particles\.seeds\.diameter"):
        config.load(write(tmp_path, smoke_raw))


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config"):
        config.load(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("drum: [1, 2\n")
    with pytest.raises(ConfigError, match=r"not valid YAML at line \d"):
        config.load(bad)
    res = check_cli(bad)
    assert res.returncode == 2 and res.stderr.startswith("error: ") and len(res.stderr.strip().splitlines()) == 1


def test_all_problems_reported_at_once(tmp_path, smoke_raw):
    smoke_raw["drum"]["rpm"] = 0
    smoke_raw["liquid"]["viscosity"] = -1
    with pytest.raises(ConfigError) as err:
        config.load(write(tmp_path, smoke_raw))
    assert len(str(err.value).splitlines()) == 2
