"""The settle scene's CFDEM case, rendered from a real granulate run and checked with the real tools
(OpenFOAM v1912, LIGGGHTS): it passes; each deliberately broken copy is rejected with its reason;
bad settle settings are refused before any file is written."""

from __future__ import annotations

import copy
import hashlib
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import SMOKE_FILL, SMOKE_LIQUID

from granuflow import config
from granuflow.cfdem.check import check_case
from granuflow.cli import main
from granuflow.errors import ConfigError, DeckError
from granuflow.io.datafile import read_atomfile, read_data
from granuflow.io.dump import read_state
from granuflow.scenes.render import Point, render

POINT = Point(SMOKE_FILL, SMOKE_LIQUID)


@pytest.fixture(scope="module")
def settle_case(smoke_study, granulate_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("cfdem") / "settle"
    render(smoke_study, "settle", POINT, out, source=granulate_run, backend="cfdem")
    return out


def _digest(root: Path) -> dict:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_case_layout_and_manifest(settle_case):
    for rel in ("CFD/0/U", "CFD/0/p", "CFD/0/rho", "CFD/0/Us", "CFD/0/voidfraction", "CFD/0/Ksl",
                "CFD/constant/couplingProperties", "CFD/constant/liggghtsCommands", "CFD/constant/transportProperties",
                "CFD/constant/g", "CFD/constant/turbulenceProperties", "CFD/system/blockMeshDict",
                "CFD/system/controlDict", "CFD/system/fvSchemes", "CFD/system/fvSolution",
                "CFD/system/decomposeParDict", "DEM/in.liggghts_run", "Allrun.sh", "parCFDDEMrun.sh"):
        assert (settle_case / rel).is_file(), rel
    assert (settle_case / "Allrun.sh").stat().st_mode & 0o111
    m = json.loads((settle_case / "manifest.json").read_text())
    assert m["backend"] == "cfdem" and m["bridge_model"] is not None
    assert m["run"]["frames"]["start"] == {"atoms": "DEM/post/settle.0.atoms", "pairs": "DEM/post/settle.0.pairs"}
    last = m["run"]["max_steps"]
    assert m["run"]["frames"]["final"]["atoms"] == f"DEM/post/settle.{last}.atoms"
    assert m["run"]["outputs"][-1] == "CFD/0.2/voidfraction"  # smoke: end_time 0.2 s
    deck = (settle_case / "DEM/in.liggghts_run").read_text()
    assert (settle_case / "in.liggghts").read_text() == deck
    # production timestep set last, then the coupling with explicit drag
    assert re.findall(r"^timestep\s+(\S+)", deck, flags=re.M)[-1] == "1e-05"
    assert "fix             cfd2 all couple/cfd/force\n" in deck and "couple_every 100 mpi" in deck
    assert "cohesion washino/capillary/viscous" in deck


def test_smoke_case_passes_check_case_and_dir_is_untouched(settle_case, tmp_path):
    before = _digest(settle_case)
    scratch = tmp_path / "scratch"
    report = check_case(settle_case, keep=scratch)
    assert report.ok, "\n".join(map(str, report.problems))
    passed = "\n".join(report.passed)
    assert "checkMesh: Mesh OK." in passed and "pisoFoam -dry-run: ok" in passed
    assert "runs standalone in LIGGGHTS" in passed and "all 681 placed particles inside it" in passed
    assert _digest(settle_case) == before

    # The deck's zero-step run wrote the declared start frame: the placed state, at rest, liquid exact.
    frame = read_state(scratch / "DEM/post/settle.0.atoms")
    ids, liquid = read_atomfile(settle_case / "DEM/inputs/state.liquid")
    order = np.argsort(frame.id)
    assert np.array_equal(frame.id[order], ids)
    assert np.array_equal(frame.liquid[order], liquid)
    assert np.abs(frame.v).max() < 1e-6
    placed = read_data(settle_case / "DEM/inputs/state.data")
    assert np.allclose(frame.x[order], placed.x[np.argsort(placed.ids)], atol=1e-9)


def test_check_case_cli_exit_codes(settle_case, tmp_path, capsys):
    assert main(["check-case", str(settle_case), "--no-dem"]) == 0
    assert "CFDEM case ok" in capsys.readouterr().out
    broken = tmp_path / "broken"
    shutil.copytree(settle_case, broken)
    (broken / "CFD/0/rho").unlink()
    assert main(["check-case", str(broken), "--no-dem"]) == 1
    out = capsys.readouterr()
    assert out.out.splitlines() == ["CFD/0/rho: field: missing: cfdemSolverPiso reads it"]
    assert "1 problem(s)" in out.err


# (name, file, old, new, expected problem: "file: rule: message" regex)
BROKEN = [
    ("missing ;", "CFD/constant/couplingProperties", "modelType           B;", "modelType           B",
     r"CFD/constant/couplingProperties: modelType: reads back as 'B couplingInterval 100', written 'B'"),
    ("missing ; before }", "CFD/constant/couplingProperties", "alphaMin        0.3;", "alphaMin        0.3",
     r"couplingProperties: foamDictionary -expand: warning: .*Too many closing '}'"),
    ("duplicate key", "CFD/constant/couplingProperties", "couplingInterval    100;",
     "couplingInterval    100;\ncouplingInterval    50;",
     r"couplingProperties: couplingInterval: line \d+: repeated key \(first at line \d+\)"),
    ("misspelt model", "CFD/constant/couplingProperties", "    DiFeliceDrag\n", "    DiFeliceDarg\n",
     r"couplingProperties: forceModels: 'DiFeliceDarg' is not a CFDEM model name \(did you mean 'DiFeliceDrag'\?\)"),
    ("misspelt selector", "CFD/constant/couplingProperties", "voidFractionModel   divided;",
     "voidFractionModel   devided;", r"couplingProperties: voidFractionModel: 'devided' is not a CFDEM model name"),
    ("missing field", "CFD/0/Us", None, None, r"CFD/0/Us: field: missing: cfdemSolverPiso reads it"),
    ("deltaT > coupling time", "CFD/system/controlDict", "deltaT          0.001;", "deltaT          0.002;",
     r"controlDict: deltaT: 0.002 s is larger than the coupling time .* = 0.001 s"),
    ("deltaT not dividing", "CFD/system/controlDict", "deltaT          0.001;", "deltaT          0.0003;",
     r"controlDict: deltaT: 0.0003 s does not divide the coupling time 0.001 s"),
    ("subdomains", "CFD/system/decomposeParDict", "numberOfSubdomains 1;", "numberOfSubdomains 2;",
     r"decomposeParDict: decomposePar: decomposePar exited with 1: Wrong number of domain divisions"),
    ("wrong patch name", "CFD/0/U", "    top\n", "    tpo\n",
     r"CFD/0/U: foamToVTK \(reads every field\): foamToVTK exited with 1: Cannot find patchField entry for top"),
    ("wrong dimensions of p", "CFD/0/p", "[0 2 -2 0 0 0 0]", "[1 -1 -2 0 0 0 0]",
     r"CFD: pisoFoam -dry-run: pisoFoam exited with -?\d+: .*grad\(p\)"),
    ("BC type typo", "CFD/0/U", "pressureInletOutletVelocity", "pressureInletOutletVelocty",
     r"CFD/0/U: pisoFoam -dry-run: .*Unknown patchField type pressureInletOutletVelocty"),
    ("missing }", "CFD/system/fvSolution", "PISO\n{", "PISO\n",
     r"fvSolution: foamDictionary -expand: foamDictionary exited with 1: Unexpected '}'"),
    ("inside-out block", "CFD/system/blockMeshDict", "hex (0 1 2 3 4 5 6 7)", "hex (0 3 2 1 4 7 6 5)",
     r"blockMeshDict: blockMesh: blockMesh exited with 1: .*is inside-out"),
    ("g differs from DEM", "CFD/constant/g", "(0.0 -9.81 0.0)", "(0.0 -9.80665 0.0)",
     r"CFD/constant/g: value: \(0 -9.80665 0\) differs from the DEM gravity \(0 -9.81 0\)"),
    ("implForceDEM vs force fix", "CFD/constant/couplingProperties", "implForceDEM    false;", "implForceDEM    true;",
     r"DEM/in.liggghts_run: fix couple/cfd/force/implicit: missing: DiFeliceDragProps has implForceDEM true"),
    ("implForceDEM unset", "CFD/constant/couplingProperties", "    implForceDEM    false;\n", "",
     r"DiFeliceDragProps/implForceDEM: not set: its default changed"),
    ("modelType A without gradPForce", "CFD/constant/couplingProperties", "modelType           B;",
     "modelType           A;", r"couplingProperties: forceModels: modelType A needs gradPForce"),
    ("no Archimedes", "CFD/constant/couplingProperties", "    Archimedes\n", "",
     r"couplingProperties: forceModels: no Archimedes"),
    ("explicitCouple", "CFD/constant/couplingProperties", "    implicitCouple\n", "    explicitCouple\n",
     r"momCoupleModels: explicitCouple is rejected by cfdemSolverPiso"),
    ("adjustable deltaT", "CFD/system/controlDict", "adjustTimeStep  no;", "adjustTimeStep  yes;",
     r"controlDict: adjustTimeStep: must be no"),
    ("couple_every", "DEM/in.liggghts_run", "couple_every 100", "couple_every 50",
     r"DEM/in.liggghts_run: couple_every: 50 differs from couplingInterval 100"),
    ("DEM processors", "DEM/in.liggghts_run", "processors      1 1 1", "processors      2 1 1",
     r"DEM/in.liggghts_run: processors: 2 1 1 makes 2 DEM ranks, numberOfSubdomains is 1"),
    ("liggghtsPath", "CFD/constant/couplingProperties", '"../DEM/in.liggghts_run"', '"../DEM/in.liggghts"',
     r"twoWayMPIProps/liggghtsPath: '../DEM/in.liggghts' not found"),
    ("missing Props", "CFD/constant/couplingProperties", "engineProps\n", "engineProbs\n",
     r"couplingProperties: engineProps: missing: model engine reads it"),
]


def _broken(src: Path, tmp: Path, rel, old, new, count=1) -> Path:
    case = tmp / "case"
    shutil.copytree(src, case)
    if new is None:
        (case / rel).unlink()
    else:
        text = (case / rel).read_text()
        assert old in text, old
        (case / rel).write_text(text.replace(old, new, count))
    return case


@pytest.mark.parametrize("name, rel, old, new, expected", BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_case_is_rejected_with_its_reason(settle_case, tmp_path, name, rel, old, new, expected):
    case = _broken(settle_case, tmp_path, rel, old, new)
    report = check_case(case, dem=False)
    lines = [str(p) for p in report.problems]
    assert any(re.search(expected, ln) for ln in lines), "\n".join(lines) or "no problem found"


@pytest.mark.parametrize("name, rel, old, new, expected", [
    ("mesh above the DEM box", "CFD/system/blockMeshDict", " 0.08 ", " 0.1 ",
     r"DEM/in.liggghts_run: DEM box: y \[0, 0.08\] does not enclose the mesh y \[0, 0.1\]"),
    ("bed above the mesh", "CFD/system/blockMeshDict", " 0.08 ", " 0.06 ",
     r"DEM/in.liggghts_run: placed bed: 681 of 681 particles lie outside the mesh"),
    ("LIGGGHTS error", "DEM/in.liggghts_run", "all nve/sphere", "all nve/spher",
     r"DEM/in.liggghts_run: LIGGGHTS run \(standalone\): exit 1: ERROR: Invalid fix style"),
], ids=["mesh above the DEM box", "bed above the mesh", "LIGGGHTS error"])
def test_dem_deck_faults_found_by_the_standalone_run(settle_case, tmp_path, name, rel, old, new, expected):
    case = _broken(settle_case, tmp_path, rel, old, new, count=-1)  # blockMeshDict: every vertex at the top
    lines = [str(p) for p in check_case(case).problems]
    assert any(re.search(expected, ln) for ln in lines), "\n".join(lines) or "no problem found"


def test_two_ranks_decompose_and_run(smoke_raw, granulate_run, tmp_path):
    raw = copy.deepcopy(smoke_raw)
    raw["settle"]["ranks"] = 2
    out = tmp_path / "settle2"
    render(config.Study(config.validate(raw)), "settle", POINT, out, source=granulate_run, backend="cfdem")
    assert "processors      2 1 1" in (out / "DEM/in.liggghts_run").read_text()
    assert 'mpirun -np "$nrProcs" cfdemSolverPiso -parallel' in (out / "parCFDDEMrun.sh").read_text()
    report = check_case(out)
    assert report.ok, "\n".join(map(str, report.problems))
    assert any("decomposePar" in p for p in report.passed)
    assert any("(2 rank(s)" in p for p in report.passed)


@pytest.mark.parametrize("settle, expected", [
    ({"width": 0.015}, r"settle.width = 0.015 m: narrower than the bed \(0.0179\d* m wide\) plus settle.clearance"),
    ({"height": 0.011}, r"settle.height = 0.011 m: the water level is below the top of the placed bed"),
    ({"cell_size": 4.0e-3}, r"settle.cell_size = 0.004 m: below the `divided` void-fraction limit; allowed: >= 3 x "
                            r"the largest particle diameter \(0.002 m\) = 0.006 m"),
    ({"cfd_timestep": 3.0e-4}, r"settle.cfd_timestep = 0.0003 s: does not divide the coupling time"),
    ({"cfd_timestep": 2.0e-3}, r"settle.cfd_timestep = 0.002 s: does not divide the coupling time"),
    ({"ranks": 8}, r"settle.ranks = 8: .* has 5 cells along x; allowed: <= 5"),
    ({"depth": 0.001, "cell_size": 0.008}, r"settle.depth = 0.005 m \(as meshed\): holds no cell"),
], ids=["narrow column", "water below the bed", "cell below void-fraction limit", "deltaT not dividing",
        "deltaT above coupling time", "ranks above cells", "depth below a cell"])
def test_bad_settle_settings_refused_before_any_file_is_written(smoke_raw, granulate_run, tmp_path, settle, expected):
    raw = copy.deepcopy(smoke_raw)
    raw["settle"].update(settle)
    out = tmp_path / "deck" / "settle"
    with pytest.raises(ConfigError, match=expected):
        render(config.Study(config.validate(raw)), "settle", POINT, out, source=granulate_run, backend="cfdem")
    assert not out.exists() and list((tmp_path / "deck").iterdir()) == []  # nor a staging directory


def test_unknown_drag_model_is_a_schema_error(smoke_raw):
    raw = copy.deepcopy(smoke_raw)
    raw["settle"]["drag_model"] = "BeetstraDrag"
    with pytest.raises(ConfigError, match=r'settle.drag_model = "BeetstraDrag": not allowed; allowed: one of '
                                          r"DiFeliceDrag, SchillerNaumannDrag, KochHillDrag, GidaspowDrag"):
        config.validate(raw)


def test_source_from_other_settings_is_refused(smoke_raw, granulate_run, tmp_path):
    raw = copy.deepcopy(smoke_raw)
    raw["liquid"]["surface_tension"] = 0.05
    with pytest.raises(DeckError, match=r"granulated with other settings \(liquid.surface_tension\)"):
        render(config.Study(config.validate(raw)), "settle", POINT, tmp_path / "s", source=granulate_run,
               backend="cfdem")
