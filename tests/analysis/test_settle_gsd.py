"""`granuflow settle DIR`: the settling GSD of a real (smoke) settle run, its record and tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from granuflow import config
from granuflow.analysis import settle as settling
from granuflow.cli import main
from granuflow.engine.runner import run
from granuflow.errors import DeckError
from granuflow.io.tables import read_csv
from granuflow.scenes.render import Point, render

pytestmark = pytest.mark.engine


@pytest.fixture(scope="module")
def settle_run(granulate_run, tmp_path_factory):
    raw = config.read_yaml((Path(__file__).parents[2] / "config" / "smoke.yaml").read_text())
    raw["settle"].update(end_time=0.04, dump_interval=0.01)
    out = tmp_path_factory.mktemp("settle") / "settle"
    render(config.Study(config.validate(raw)), "settle", Point(0.1, 0.12), out, source=granulate_run)
    run(out)
    return out


def test_cli_writes_gsd_record_tables_and_plot(settle_run, tmp_path):
    out = tmp_path / "res" / "gsd.csv"
    assert main(["settle", str(settle_run), "--out", str(out)]) == 0
    gsd = read_csv(out)
    assert list(gsd) == ["method", "param", "size_mm", "s_over_df", "cum_mass_fraction"]
    assert set(gsd["method"]) == {"settle"} and set(gsd["param"]) == {"liggghts"}
    assert np.all(np.diff(gsd["cum_mass_fraction"]) >= 0) and gsd["cum_mass_fraction"][-1] == 1.0
    assert np.allclose(gsd["s_over_df"], gsd["size_mm"] / 1.0)  # smoke fines: 1 mm
    rec = json.loads(out.with_suffix(".json").read_text())
    assert rec["method"] == "settle" and rec["scene"] == "settle" and rec["backend"] == "liggghts"
    assert rec["point"] == {"fill": 0.1, "liquid": 0.12} and rec["sieve_series_mm"][0] == 0.0
    m = rec["measurement"]
    # 0.04 s is far from the floor: the last frame, said so
    assert m["reason"] == "end_of_run" and m["time_s"] == pytest.approx(0.04) and rec["end_reason"] == "time_limit"
    gr = read_csv(out.with_name("granules.csv"))
    for col in ("granule", "n_particles", "mass", "size_mm", *settling.GRANULE_COLUMNS):
        assert col in gr
    assert gr["n_particles"].sum() == 227 and np.all(gr["v_settle"] > 0) and np.all(gr["v_mean"] > 0)
    assert np.all(gr["bottom_m"] <= gr["height_m"])
    tc = read_csv(out.with_name("gsd_time.csv"))
    assert list(tc) == list(settling.TIME_COLUMNS) and list(tc["time"]) == pytest.approx([0, 0.01, 0.02, 0.03, 0.04])
    assert np.all(np.diff(tc["bottom_m"]) < 0)  # the bed sinks frame by frame
    assert out.with_name("settle.png").stat().st_size > 0


def test_measures_the_last_frame_before_the_floor(settle_run, tmp_path):
    """A frame index whose last frames touch the floor: the measurement is the frame before them."""
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(settle_run, copy)
    res = settling.analyse(copy)
    clearance = json.loads((copy / "manifest.json").read_text())["info"]["measurement"]["floor_clearance"]
    # pretend the floor is where the bed is at t = 0.03 s: patch the manifest's clearance
    bottom_03 = res.frames[3].bottom
    man = json.loads((copy / "manifest.json").read_text())
    man["info"]["measurement"]["floor_clearance"] = bottom_03 + 1e-9
    (copy / "manifest.json").write_text(json.dumps(man))
    res2 = settling.analyse(copy)
    assert clearance < bottom_03 and res2.reason == "before_floor" and res2.frame.step == 2000


def test_refuses_other_scenes(granulate_run):
    with pytest.raises(DeckError, match="needs a settle run"):
        settling.analyse(granulate_run)
