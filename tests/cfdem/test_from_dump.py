"""A user's own drum state (an atom dump) as the start of the settle and sieve scenes."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from conftest import SMOKE_FILL, SMOKE_LIQUID

from granuflow.cfdem.check import check_case
from granuflow.errors import DeckError, DumpError
from granuflow.io.datafile import read_data
from granuflow.io.dump import AtomDumpReader, write_dump
from granuflow.scenes.dump_source import drum_state, render_from_dump
from granuflow.scenes.render import Point

POINT = Point(SMOKE_FILL, SMOKE_LIQUID)


def _rewrite(src, dst, drop=(), rename=None, periodic=None):
    """The last frame of atom dump `src` written to `dst` without the columns `drop`."""
    fr = AtomDumpReader(src)[-1]
    keep = [i for i, c in enumerate(fr.header) if c not in drop]
    cols = [(rename or {}).get(fr.header[i], fr.header[i]) for i in keep]
    box = fr.box if periodic is None else type(fr.box)(fr.box.lo, fr.box.hi, periodic)
    write_dump(dst, "ATOMS", [(fr.timestep, box, cols, fr.data[:, keep])], fmt="%.17g")
    return dst


def test_state_from_the_granulate_dump_matches_its_data_file(granulate_run):
    state = drum_state(granulate_run / "post/final.atoms")
    data = read_data(granulate_run / "post/final.data")
    assert np.array_equal(state.data.ids, data.ids) and np.array_equal(state.data.types, data.types)
    assert np.allclose(state.data.x, data.x, rtol=0, atol=1e-12)
    assert np.allclose(state.data.mass, data.mass, rtol=1e-12)
    assert state.period == pytest.approx(5e-3) and np.all(state.liquid[data.types == 2] > 0)
    assert state.record["step"] > 0 and len(state.record["sha256"]) == 64


def test_settle_case_from_a_dump_passes_check_case(smoke_study, granulate_run, tmp_path):
    dump = _rewrite(granulate_run / "post/final.atoms", tmp_path / "mine.atoms", drop=("mass",),
                    rename={"radius": "diameter"})  # diameter for radius, no mass: density missing -> error below
    with pytest.raises(DumpError, match=r"has no mass or density column \(particle masses\)"):
        drum_state(dump)
    dump = _rewrite(granulate_run / "post/final.atoms", tmp_path / "mine.atoms", drop=("vx", "vy", "vz"))
    out = render_from_dump(smoke_study, "settle", POINT, tmp_path / "settle", dump, backend="cfdem")
    info = json.loads((out / "manifest.json").read_text())["info"]
    assert info["source_dump"]["dump"] == str(dump.resolve())
    report = check_case(out)
    assert report.ok, "\n".join(map(str, report.problems))


def test_sieve_deck_from_a_dump(smoke_study, granulate_run, tmp_path):
    out = render_from_dump(smoke_study, "sieve", POINT, tmp_path / "sieve", granulate_run / "post/final.atoms")
    assert (out / "inputs/state.data").exists() and (out / "in.liggghts").exists()


@pytest.mark.parametrize("drop, periodic, expected", [
    (("f_surfaceLiquidContent[0]",), None, r"has no liquid column \(each particle's liquid content, restored exactly"),
    (("radius",), None, r"has no radius or diameter column \(particle sizes\)"),
    (("type",), None, r"has no type column"),
    ((), (False, False, False), r"the box is not periodic in z"),
])
def test_missing_columns_named(granulate_run, tmp_path, drop, periodic, expected):
    dump = _rewrite(granulate_run / "post/final.atoms", tmp_path / "x.atoms", drop=drop, periodic=periodic)
    with pytest.raises(DumpError, match=expected) as exc:
        drum_state(dump)
    assert re.match(r"--from-dump \S+x.atoms: frame 0 \(step \d+\)", str(exc.value))


def test_only_scenes_that_start_from_a_granulate_run(smoke_study, granulate_run, tmp_path):
    with pytest.raises(DeckError, match=r"scene 'granulate' \(liggghts\) cannot start from a dump"):
        render_from_dump(smoke_study, "granulate", POINT, tmp_path / "g", granulate_run / "post/final.atoms")
    assert not (tmp_path / "g").exists()


def test_frame_out_of_range(granulate_run):
    with pytest.raises(DumpError, match=r"no frame 5; it has 1 frame"):
        drum_state(granulate_run / "post/final.atoms", frame=5)


def test_render_from_dump_on_the_command_line(granulate_run, tmp_path):
    from conftest import SMOKE

    from granuflow.cli import main
    from granuflow.rundir import read_manifest

    args = ["render", str(SMOKE), "--scene", "sieve", "--fill", str(SMOKE_FILL), "--liquid", str(SMOKE_LIQUID)]
    assert main([*args, "--from-dump", str(granulate_run / "post/final.atoms"), "--out", str(tmp_path / "s")]) == 0
    assert read_manifest(tmp_path / "s").scene == "sieve"
    both = [*args, "--from", str(granulate_run), "--from-dump", str(granulate_run / "post/final.atoms")]
    assert main([*both, "--out", str(tmp_path / "t")]) == 2


def test_from_a_dump_written_by_a_hand_made_deck(smoke_study, tmp_path):
    """Not a granuflow run: the atom dump of tests/analysis/test_bridges.py's own LIGGGHTS deck (a loose wet
    cluster in a 6 mm periodic box) is sieved as it is."""
    import importlib.util

    from conftest import ROOT

    from granuflow.engine.launch import run_blocking
    from granuflow.rundir import read_manifest

    spec = importlib.util.spec_from_file_location("hand_deck", ROOT / "tests/analysis/test_bridges.py")
    hand = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hand)
    hand.write_scene(tmp_path, np.random.default_rng(3))
    run_blocking("in.bridges", tmp_path, variables={"theta": 0.0})
    out = render_from_dump(smoke_study, "sieve", POINT, tmp_path / "sieve", tmp_path / "atoms.dump")
    m = read_manifest(out)
    assert m.scene == "sieve" and m.info["source_dump"]["dump"].endswith("atoms.dump")
    assert m.info["particles"] % 40 == 0  # the 40 particles, tiled along the slab's period
