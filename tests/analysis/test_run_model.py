"""An analysis given only a dump inside a run uses the model the run was rendered with (its manifest)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from conftest import SMOKE_FILL

from granuflow import config
from granuflow.analysis.bridges import pair_forces
from granuflow.analysis.pipeline import frame_input, load_frame
from granuflow.cli import main
from granuflow.engine.runner import run
from granuflow.physics import BridgeModel
from granuflow.scenes.render import Point, render

OTHER_LIQUID = {"surface_tension": 0.05, "viscosity": 0.02, "contact_angle": 20.0, "min_separation_ratio": 0.04,
                "max_separation_ratio": 1.2, "bridge_volume_fraction": 0.08}


@pytest.fixture(scope="module")
def other_liquid_run(smoke_raw_module, fill_run, tmp_path_factory):
    raw = copy.deepcopy(smoke_raw_module)
    raw["liquid"] = dict(OTHER_LIQUID)
    raw["drum"]["revolutions"] = 0.02
    study = config.Study(config.validate(raw))
    out = tmp_path_factory.mktemp("other") / "granulate"
    render(study, "granulate", Point(SMOKE_FILL, 0.3), out, source=fill_run)
    run(out)
    return out


@pytest.fixture(scope="module")
def smoke_raw_module():
    from conftest import SMOKE

    return config.read_yaml(SMOKE.read_text())


@pytest.mark.engine
def test_dump_path_alone_recomputes_liggghts_forces_with_the_run_s_model(other_liquid_run, capsys):
    post = other_liquid_run / "post"
    deck = (other_liquid_run / "in.liggghts").read_text()
    assert "surfaceTension scalar 0.05" in deck and "modifyLbVolume on" in deck  # rendered from that model
    inp = frame_input(post / "final.atoms", pairs=post / "final.pairs")
    assert inp.model == BridgeModel(**OTHER_LIQUID) and inp.frame_name == "final"
    assert "study's defaults" not in capsys.readouterr().err
    state, frame = load_frame(inp.atoms, inp.pairs)
    i, j = state.rows_of(frame.column("id_i").astype(int)), state.rows_of(frame.column("id_j").astype(int))
    gap = -frame.column("delta")  # LIGGGHTS's own gap (the atom dump's positions are rounded)
    bridge_only = (frame.column("delta") < 0) & (frame.column("periodic") == 0)
    liggghts = frame.columns3(("fx", "fy", "fz"))[bridge_only]
    assert bridge_only.sum() >= 20

    def worst(model):
        f = pair_forces(state, i, j, model, gap)["force"][bridge_only]
        return np.max(np.linalg.norm(f - liggghts, axis=1) / np.linalg.norm(liggghts, axis=1))

    assert worst(inp.model) < 1e-6  # LIGGGHTS's own numbers, from the dump path alone
    assert worst(BridgeModel.study()) > 0.1  # the built-in model would be wrong here


@pytest.mark.engine
def test_cli_takes_the_run_s_model_and_flags_override_it(other_liquid_run, tmp_path):
    post = other_liquid_run / "post"
    assert main(["granules", str(other_liquid_run), "--frame", "final", "--method", "component", "--param", "0.6",
                 "--out", str(tmp_path / "g")]) == 0
    summary = json.loads((tmp_path / "g/summary.json").read_text())
    assert summary["parameters"]["bridge_model"] == OTHER_LIQUID
    assert summary["source"]["point"] == {"fill": SMOKE_FILL, "liquid": 0.3}
    record = json.loads((tmp_path / "g/gsd.json").read_text())
    assert record["sieve_series_mm"] == [0.0, 1.41, 2.0, 2.83, 4.0] and record["frame"] == "final"
    assert main(["bridges", str(post / "final.atoms"), "--surface-tension", "0.07", "--out", str(tmp_path / "e.csv")]) == 0
    model = json.loads((tmp_path / "e.csv.json").read_text())["parameters"]["bridge_model"]
    assert model == {**OTHER_LIQUID, "surface_tension": 0.07}


def test_dump_outside_any_run_uses_the_study_defaults_and_says_so(tmp_path, capsys):
    from granuflow.io.dump import write_dump
    from granuflow.state import Box

    atoms = tmp_path / "mine.atoms"
    cols = "id type radius mass x y z vx vy vz omegax omegay omegaz f_surfaceLiquidContent[0]".split()
    write_dump(atoms, "ATOMS", [(0, Box([0, 0, 0], [1e-2] * 3), cols, np.zeros((0, len(cols))))])
    inp = frame_input(atoms)
    assert inp.model == BridgeModel.study() and inp.manifest is None
    assert "not inside a granuflow run: bridge model = the study's defaults" in capsys.readouterr().err
    with pytest.raises(Exception, match="liquid.contact_angle = 120"):
        frame_input(atoms, overrides={"contact_angle": 120.0})
