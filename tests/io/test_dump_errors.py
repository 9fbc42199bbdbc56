"""Dumps that would give a silently wrong result: non-finite values, atoms outside the periodic
box, a pair dump from another run, a corrupt gzip stream, a frame past the last. Each is a
one-line DumpError naming the file, the frame and the line, column, atom or key."""

from __future__ import annotations

import gzip
import re
import shutil

import numpy as np
import pytest
from parsers import use_parser

from granuflow.cli import main
from granuflow.errors import DumpError
from granuflow.io.dump import AtomDumpReader, PairDumpReader, check_pair_positions, read_state, write_dump
from granuflow.scenes.render import Point, render
from granuflow.state import Box

BOX = Box([0.0, 0.0, 0.0], [0.01, 0.01, 0.005], (False, False, True))
COLUMNS = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz",
           "omegax", "omegay", "omegaz", "f_surfaceLiquidContent[0]"]


def atom_table(n, rng):
    data = rng.random((n, len(COLUMNS)))
    data[:, 0] = rng.permutation(n) + 1
    data[:, 1] = rng.integers(1, 3, n)
    data[:, 2] = 2.5e-4
    data[:, 4:7] *= BOX.length  # inside the box
    return data


def one_line_error(capsys, argv) -> str:
    """The CLI's error for argv, checked to be one `error: ` line with a non-zero exit (after the
    notice that a dump outside any run is analysed with the study's defaults)."""
    rc = main([str(a) for a in argv])
    lines = [line for line in capsys.readouterr().err.splitlines() if "is not inside a granuflow run" not in line]
    assert rc != 0, lines
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    return lines[0]


def replace_value(path, line_no, column, token):
    """``path`` with the value in column ``column`` (0-based) of line ``line_no`` (1-based) replaced."""
    lines = path.read_text().splitlines(keepends=True)
    values = lines[line_no - 1].rstrip("\n").split(" ")  # LIGGGHTS ends rows with a space, np.savetxt not: kept
    values[column] = token
    lines[line_no - 1] = " ".join(values) + "\n"
    path.write_text("".join(lines))


@pytest.fixture(params=["fast", "numpy"])
def parser(request, monkeypatch):
    """Both table parsers: polars (forced on small frames) and the numpy fallback."""
    return use_parser(request.param, monkeypatch, "_fast_table")


# ---------------------------------------------------------------- 7. NaN / inf
@pytest.mark.parametrize("token", ["nan", "-nan", "inf", "-inf", "1e999"])
def test_non_finite_value_names_file_frame_line_and_column(tmp_path, parser, token):
    kind, used = parser
    rng = np.random.default_rng(1)
    path = tmp_path / "atoms.dump"
    write_dump(path, "ATOMS", [(0, BOX, COLUMNS, atom_table(20, rng)), (10, BOX, COLUMNS, atom_table(20, rng))])
    line = 9 + 20 + 9 + 4  # frame 1, row 4
    replace_value(path, line, 7, token)  # vx
    reader = AtomDumpReader(path)
    assert len(reader[0]) == 20  # the intact frame still reads
    with pytest.raises(DumpError, match=re.escape(f"{path}: frame 1 (step 10), line {line}, column 8 (vx): "
                                                  f"'{token}' is not a finite number")):
        reader[1]
    assert (bool(used) and used[-1]) == (kind == "fast")  # the frame went through the parser under test


def test_non_finite_value_in_pair_dump(tmp_path, parser):
    path = tmp_path / "pairs.dump"
    data = np.ones((6, 4))
    write_dump(path, "ENTRIES", [(5, BOX, ["id_i", "id_j", "periodic", "delta"], data)])
    replace_value(path, 9 + 6, 3, "nan")
    with pytest.raises(DumpError, match=re.escape(f"{path}: frame 0 (step 5), line 15, column 4 (delta): "
                                                  "'nan' is not a finite number")):
        PairDumpReader(path)[0]


def test_cli_nan_or_inf_atom_is_a_one_line_error(granulate_run, tmp_path, capsys):
    post = granulate_run / "post"
    atoms = tmp_path / "final.atoms"
    shutil.copy(post / "final.atoms", atoms)
    replace_value(atoms, 15, 4, "nan")  # x of the 6th atom
    for extra in (["--pairs", post / "final.pairs"], []):  # was LinAlgError / 'data must be finite'
        err = one_line_error(capsys, ["bridges", atoms, *extra, "--out", tmp_path / "e.csv"])
        assert f"{atoms}: frame 0 (step " in err and "line 15, column 5 (x): 'nan' is not a finite number" in err
    shutil.copy(post / "final.atoms", atoms)
    replace_value(atoms, 12, 7, "inf")  # vx of the 3rd atom: made every particle its own granule
    err = one_line_error(capsys, ["granules", atoms, "--method", "component", "--no-plot", "--out", tmp_path / "g"])
    assert "line 12, column 8 (vx): 'inf' is not a finite number" in err
    assert not (tmp_path / "g").exists()


# ---------------------------------------------------------------- 8. atoms outside the box
def _set_box_line(src, dst, line, text):
    lines = src.read_text().splitlines(keepends=True)
    lines[line - 1] = text + "\n"
    dst.write_text("".join(lines))


def test_periodic_box_smaller_than_the_atoms_is_refused(granulate_run, tmp_path, capsys):
    src = granulate_run / "post" / "final.atoms"
    state = read_state(src)
    top = int(np.argmax(state.x[:, 2]))
    cut = tmp_path / "cut.atoms"
    _set_box_line(src, cut, 8, "0 0.004")  # z: the slab is 5 mm thick (was 377 bridges instead of 322)
    msg = (f"{cut}: frame 0 (step {state.timestep}), line {10 + top}: atom id {state.id[top]} has z = "
           f"{state.x[top, 2]:.6g} m, outside the periodic z bounds [0, 0.004] by")
    with pytest.raises(DumpError, match=re.escape(msg)):
        read_state(cut)
    err = one_line_error(capsys, ["bridges", cut, "--out", tmp_path / "e.csv"])
    assert msg in err and "the box bounds are not this frame's" in err


def test_atoms_just_outside_a_periodic_face_are_wrapped(tmp_path):
    """LIGGGHTS wraps atoms at re-neighbouring: between two, they may lie outside a periodic face
    by up to half the largest radius (io.dump.WRAP_TOLERANCE); unwrapped xu/yu/zu any distance."""
    rng = np.random.default_rng(3)
    data = atom_table(10, rng)
    data[0, 6] = BOX.hi[2] + 0.45 * 2.5e-4  # within half a radius
    data[1, 6] = BOX.lo[2] - 0.45 * 2.5e-4
    data[2, 4] = BOX.hi[0] + 1e-3  # x is not periodic: not checked (the analysis does not use its bounds)
    path = tmp_path / "a.dump"
    write_dump(path, "ATOMS", [(0, BOX, COLUMNS, data)])
    assert len(read_state(path)) == 10
    data[0, 6] = BOX.hi[2] + 0.55 * 2.5e-4
    write_dump(path, "ATOMS", [(0, BOX, COLUMNS, data)])
    with pytest.raises(DumpError, match=r"frame 0 \(step 0\), line 10: atom id \d+ has z = 0.0051375 m, outside "
                                        r"the periodic z bounds \[0, 0.005\] by 0.00013[78] m \(allowed: 0.000125 m"):
        read_state(path)
    unwrapped = [{"x": "xu", "y": "yu", "z": "zu"}.get(c, c) for c in COLUMNS]
    data[0, 6] = BOX.hi[2] + 3 * BOX.length[2]
    write_dump(path, "ATOMS", [(0, BOX, unwrapped, data)])
    assert read_state(path).x[0, 2] == pytest.approx(data[0, 6])


# ---------------------------------------------------------------- 9. a pair dump from another run
@pytest.fixture(scope="module")
def other_run(smoke_study, fill_run, tmp_path_factory):
    """A second granulate run of the same bed (another liquid content): same steps, other positions."""
    from granuflow.engine.runner import run

    out = tmp_path_factory.mktemp("runs") / "other"
    render(smoke_study, "granulate", Point(0.1, 0.3), out, source=fill_run)
    run(out)
    return out


def test_pair_dump_of_the_same_run_matches(granulate_run):
    for name in ("start", "final"):  # atoms %.15g, pairs %.12g, periodic pairs included
        atoms = AtomDumpReader(granulate_run / "post" / f"{name}.atoms")[0]
        pairs = PairDumpReader(granulate_run / "post" / f"{name}.pairs")[0]
        assert np.any(pairs.column("periodic") > 0)
        check_pair_positions(pairs, atoms)


def test_pair_dump_from_another_run_at_the_same_step_is_refused(granulate_run, other_run, tmp_path, capsys):
    atoms, pairs = granulate_run / "post" / "final.atoms", other_run / "post" / "final.pairs"
    assert AtomDumpReader(atoms).timesteps() == PairDumpReader(pairs).timesteps()
    err = one_line_error(capsys, ["bridges", atoms, "--pairs", pairs, "--out", tmp_path / "e.csv"])
    assert re.search(rf"error: {re.escape(str(pairs))}: frame 0 \(step \d+\), line \d+: [xyz]_[ij] = \S+ m of atom id "
                     rf"\d+ is \S+ m from its position in {re.escape(str(atoms))} frame 0 \(\S+ m\)", err), err
    assert "not from the run of" in err
    assert not (tmp_path / "e.csv").exists()


@pytest.mark.parametrize("id_step", [1, 10**6], ids=["dense_ids", "sparse_ids"])
def test_pair_positions_tolerate_printed_precision_and_periodic_images(tmp_path, id_step):
    rng = np.random.default_rng(4)
    data = atom_table(30, rng)
    data[:, 0] *= id_step  # sparse ids take the sorted search instead of the lookup table
    box = Box([0.0, 0.0, 0.0], [0.01, 0.01, 0.0051234567], (False, False, True))
    data[:, 4:7] *= box.length / BOX.length
    atoms = tmp_path / "a.dump"

    def write(path, item, table, fmt):
        write_dump(path, item, [(7, box, names if item == "ENTRIES" else COLUMNS, table)], fmt=fmt)
        _set_box_line(path, path, 8, "0 0.00512346")  # LIGGGHTS prints box bounds with %g

    names = ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j", "periodic", "delta"]
    write(atoms, "ATOMS", data, ["%d", "%d"] + ["%.15g"] * 12)  # as the granulate scene writes them
    i, j = np.arange(0, 29), np.arange(1, 30)
    pos = np.column_stack([data[i, 4:7], data[j, 4:7]])
    # j as its periodic image above or below the slab: 3e-11 m off with the box length as printed
    pos[::3, 5] += box.length[2]
    pos[1::3, 5] -= box.length[2]
    table = np.column_stack([pos, data[i, 0], data[j, 0], np.ones(len(i)), np.zeros(len(i))])
    pairs, fmt = tmp_path / "p.dump", ["%.12g"] * 6 + ["%.0f"] * 3 + ["%.12g"]
    write(pairs, "ENTRIES", table, fmt)
    check_pair_positions(PairDumpReader(pairs)[0], AtomDumpReader(atoms)[0])
    table[17, 1] += 1e-6  # one coordinate 1 um off
    write(pairs, "ENTRIES", table, fmt)
    with pytest.raises(DumpError, match=rf"p.dump: frame 0 \(step 7\), line 27: y_i = \S+ m of atom id "
                                        rf"{int(data[17, 0])} is 1(\.0\d)?e-06 m from its position in \S+a.dump frame 0"):
        check_pair_positions(PairDumpReader(pairs)[0], AtomDumpReader(atoms)[0])
    table[17, 1] -= 1e-6
    table[3, 7] = 99  # an id the atom frame does not have
    write(pairs, "ENTRIES", table, fmt)
    with pytest.raises(DumpError, match=r"p.dump: frame 0 \(step 7\), line 13: atom id 99 is not in \S+a.dump frame 0"):
        check_pair_positions(PairDumpReader(pairs)[0], AtomDumpReader(atoms)[0])


# ---------------------------------------------------------------- 10. corrupt gzip, frame past the last
def _gz(tmp_path):
    rng = np.random.default_rng(5)
    plain = tmp_path / "a.dump"
    write_dump(plain, "ATOMS", [(0, BOX, COLUMNS, atom_table(400, rng))])
    raw = gzip.compress(plain.read_bytes())
    assert len(raw) > 2000
    return raw


@pytest.mark.parametrize("damage", ["flipped", "cut", "not_gzip"])
def test_corrupt_gzip_is_a_one_line_error(tmp_path, capsys, damage):
    raw = _gz(tmp_path)
    if damage == "flipped":  # zlib.error today
        raw = raw[:1000] + bytes(b ^ 0x5A for b in raw[1000:1100]) + raw[1100:]
    elif damage == "cut":  # EOFError today
        raw = raw[: len(raw) // 2]
    else:  # gzip.BadGzipFile today
        raw = b"this is not gzip" + raw
    path = tmp_path / "atoms.dump.gz"
    path.write_bytes(raw)
    with pytest.raises(DumpError, match=rf"^{re.escape(str(path))}: corrupt or cut gzip stream \(.+\); "
                                        "re-copy or re-run the step that wrote it$"):
        AtomDumpReader(path)[0]
    err = one_line_error(capsys, ["granules", path, "--method", "component", "--out", tmp_path / "g"])
    assert f"{path}: corrupt or cut gzip stream" in err


def test_frame_past_the_last_is_a_one_line_error(tmp_path, capsys):
    rng = np.random.default_rng(6)
    path = tmp_path / "a.dump"
    write_dump(path, "ATOMS", [(0, BOX, COLUMNS, atom_table(5, rng)), (10, BOX, COLUMNS, atom_table(5, rng))])
    with pytest.raises(DumpError, match=re.escape(f"{path}: no frame 2; it has 2 frames (0 to 1, or -2 to -1)")):
        AtomDumpReader(path)[2]
    with pytest.raises(DumpError, match=re.escape(f"{path}: no frame -3; it has 2 frames")):
        AtomDumpReader(path)[-3]
    assert AtomDumpReader(path)[-2].timestep == 0
    err = one_line_error(capsys, ["bridges", path, "--frame", "5", "--out", tmp_path / "e.csv"])  # IndexError today
    assert f"{path}: no frame 5; it has 2 frames" in err


def test_large_pair_frames_are_checked_on_an_even_sample(tmp_path, monkeypatch):
    from granuflow.io import dump

    rng = np.random.default_rng(5)
    data = atom_table(30, rng)
    atoms, pairs = tmp_path / "a.dump", tmp_path / "p.dump"
    write_dump(atoms, "ATOMS", [(7, BOX, COLUMNS, data)], fmt=["%d", "%d"] + ["%.15g"] * 12)
    names = ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j", "periodic", "delta"]
    i, j = np.arange(0, 29), np.arange(1, 30)
    table = np.column_stack([data[i, 4:7], data[j, 4:7], data[i, 0], data[j, 0], np.zeros(len(i)), np.zeros(len(i))])
    monkeypatch.setattr(dump, "POSITION_SAMPLE", 8)  # pairs 0, 4, 8, ..., 28
    table[5, 0] += 1e-3  # off, but not in the sample: left to the network's own id mapping
    write_dump(pairs, "ENTRIES", [(7, BOX, names, table)], fmt=["%.12g"] * 6 + ["%.0f"] * 3 + ["%.12g"])
    check_pair_positions(PairDumpReader(pairs)[0], AtomDumpReader(atoms)[0])
    table[:, 0] += 1e-3  # another run: every pair off, the sample finds it and names the pair's line
    write_dump(pairs, "ENTRIES", [(7, BOX, names, table)], fmt=["%.12g"] * 6 + ["%.0f"] * 3 + ["%.12g"])
    with pytest.raises(DumpError, match=r"p.dump: frame 0 \(step 7\), line 10: x_i = "):
        check_pair_positions(PairDumpReader(pairs)[0], AtomDumpReader(atoms)[0])
