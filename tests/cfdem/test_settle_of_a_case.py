"""`granuflow settle` on a CFDEM case's frames: here LIGGGHTS writes them, running the case's own DEM deck
without CFDEM (Debian's couple/cfd leaves the fluid forces zero), so the frames are real engine output."""

from __future__ import annotations

import json
import shutil

import pytest
from conftest import SMOKE_FILL, SMOKE_LIQUID

from granuflow import config
from granuflow.analysis import settle
from granuflow.cli import main
from granuflow.engine.launch import run_blocking
from granuflow.errors import DeckError
from granuflow.scenes.render import Point, render


@pytest.mark.engine
def test_settle_gsd_of_a_case_that_ran(smoke_study, granulate_run, tmp_path):
    raw = json.loads(json.dumps(smoke_study.cfg))
    raw["settle"].update(end_time=0.04, dump_interval=0.01)
    study = config.Study(config.validate(raw))
    case = render(study, "settle", Point(SMOKE_FILL, SMOKE_LIQUID), tmp_path / "case", source=granulate_run,
                  backend="cfdem")
    with pytest.raises(DeckError, match="wrote no settling frame yet.*Allrun.sh"):
        settle.analyse(case)
    deck = case / "DEM/in.liggghts_run"
    deck.write_text(deck.read_text() + "run 4000\n")  # what cfdemSolverPiso's couplings would run
    (case / "DEM/post").mkdir(exist_ok=True)
    run_blocking("in.liggghts_run", case / "DEM")
    assert main(["settle", str(case), "--out", str(tmp_path / "gsd.csv")]) == 0
    rec = json.loads((tmp_path / "gsd.json").read_text())
    assert rec["method"] == "settle" and rec["param"] == "cfdem" and rec["frame"] == "final"
    assert rec["point"] == {"fill": SMOKE_FILL, "liquid": SMOKE_LIQUID} and rec["measurement"]["step"] >= 1000
    shutil.rmtree(case)
