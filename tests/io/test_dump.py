"""Dump reader: round trips, column maps, multi-frame/gz/periodic, and failure messages."""

import re

import numpy as np
import pytest

from granuflow.errors import DumpError
from granuflow.io.dump import (
    DEFAULT_PAIR_KEYWORDS,
    AtomDumpReader,
    PairDumpReader,
    open_dump,
    pair_column_names,
    read_state,
    write_dump,
)
from granuflow.state import Box

BOX = Box([-0.05, -0.05, 0.0], [0.05, 0.05, 0.005], (False, False, True))
LIGGGHTS_COLUMNS = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz",
                    "omegax", "omegay", "omegaz", "f_surfaceLiquidContent[0]"]


def atom_table(n, rng):
    data = rng.random((n, len(LIGGGHTS_COLUMNS)))
    data[:, 0] = rng.permutation(n) + 1
    data[:, 1] = rng.integers(1, 3, n)
    data[:, 6] *= BOX.length[2]  # z is periodic: inside the box (atoms outside it are refused)
    return data


def test_atom_round_trip_any_column_order(tmp_path):
    rng = np.random.default_rng(1)
    data = atom_table(50, rng)
    order = rng.permutation(len(LIGGGHTS_COLUMNS))
    path = tmp_path / "atoms.dump"
    write_dump(path, "ATOMS", [(100, BOX, [LIGGGHTS_COLUMNS[i] for i in order], data[:, order])], fmt="%.17g")
    state = read_state(path)
    assert state.timestep == 100
    np.testing.assert_array_equal(state.id, data[:, 0].astype(int))
    np.testing.assert_array_equal(state.liquid, data[:, 13])  # alias f_surfaceLiquidContent[0] -> liquid
    np.testing.assert_array_equal(state.x, data[:, 4:7])
    np.testing.assert_array_equal(state.omega, data[:, 10:13])
    assert state.box.periodic == (False, False, True)
    np.testing.assert_array_equal(state.box.lo, BOX.lo)


def test_multi_frame_variable_count_gz(tmp_path):
    rng = np.random.default_rng(2)
    frames = [(step, BOX, LIGGGHTS_COLUMNS, atom_table(n, rng)) for step, n in ((0, 30), (500, 27), (1000, 0))]
    for name in ("multi.dump", "multi.dump.gz"):
        write_dump(tmp_path / name, "ATOMS", frames)
        reader = open_dump(tmp_path / name)
        assert isinstance(reader, AtomDumpReader)
        assert len(reader) == 3
        assert reader.timesteps() == [0, 500, 1000]
        assert [len(f) for f in reader] == [30, 27, 0]
        np.testing.assert_allclose(reader.frame_at_step(500).column("radius"), frames[1][3][:, 2], rtol=1e-9)
        assert len(read_state(tmp_path / name, frame=1)) == 27


def test_truncated_file_names_file_frame_and_line(tmp_path):
    rng = np.random.default_rng(3)
    path = tmp_path / "cut.dump"
    write_dump(path, "ATOMS", [(0, BOX, LIGGGHTS_COLUMNS, atom_table(10, rng)),
                               (10, BOX, LIGGGHTS_COLUMNS, atom_table(10, rng))])
    text = path.read_text().splitlines(keepends=True)
    path.write_text("".join(text[:-3]))  # frame 1 loses its last three rows
    reader = AtomDumpReader(path)
    assert len(reader[0]) == 10  # the intact frame still reads
    with pytest.raises(DumpError, match=re.escape(f"{path}: frame 1 (step 10), line {len(text) - 2}: truncated")):
        reader[1]
    # a row cut in the middle of a line
    path.write_text("".join(text[:-1]) + " ".join(text[-1].split()[:5]) + "\n")
    with pytest.raises(DumpError, match=rf"frame 1 \(step 10\), line {len(text)}: row 10 has 5 values, expected 14"):
        AtomDumpReader(path)[1]


def test_wrong_column_count_and_bad_value(tmp_path):
    rng = np.random.default_rng(4)
    path = tmp_path / "bad.dump"
    write_dump(path, "ATOMS", [(0, BOX, LIGGGHTS_COLUMNS, atom_table(5, rng))])
    lines = path.read_text().splitlines(keepends=True)
    extra = lines[:11] + [lines[11].rstrip("\n") + " 7\n"] + lines[12:]  # row 3 (line 12) has 15 values
    path.write_text("".join(extra))
    with pytest.raises(DumpError, match=r"frame 0 \(step 0\), line 12: row 3 has 15 values, expected 14"):
        AtomDumpReader(path)[0]
    path.write_text("".join(lines[:10] + ["1 2 abc" + lines[10][7:]] + lines[11:]))
    with pytest.raises(DumpError, match=r"line 11: row 2 holds a value that is not a number"):
        AtomDumpReader(path)[0]
    path.write_text("".join(lines[:3] + ["6\n"] + lines[4:]))  # header claims one atom more
    with pytest.raises(DumpError, match=r"line 15: truncated: header announces 6 rows, found 5"):
        AtomDumpReader(path)[0]


def test_not_a_dump_and_wrong_kind(tmp_path):
    path = tmp_path / "x.txt"
    path.write_text("hello\n")
    with pytest.raises(DumpError, match="no 'ITEM: TIMESTEP' found"):
        len(AtomDumpReader(path))
    write_dump(path, "ENTRIES", [(0, BOX, ["c_p[1]"], np.ones((2, 1)))])
    with pytest.raises(DumpError, match=r"expected 'ITEM: ATOMS \.\.\.'"):
        AtomDumpReader(path)[0]


def test_pair_columns_decoded_from_keywords(tmp_path):
    names = pair_column_names(DEFAULT_PAIR_KEYWORDS, 33)
    assert len(names) == 33
    assert names[12:15] == ["id_i", "id_j", "periodic"]
    assert names[-2:] == ["contact_area", "delta"]
    assert names[27:31] == [f"history_{h}" for h in range(4)]
    # user keyword lists are put into LIGGGHTS's fixed output order
    assert pair_column_names("delta id pos", 10) == ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j",
                                                     "id_i", "id_j", "periodic", "delta"]
    with pytest.raises(DumpError, match="12 pair columns do not fit keywords 'pos id delta'"):
        pair_column_names("pos id delta", 12)
    with pytest.raises(DumpError, match=r"unknown pair/gran/local keyword\(s\) \['forces'\]"):
        pair_column_names("pos forces", 9)

    rng = np.random.default_rng(5)
    data = rng.random((7, 33))
    path = tmp_path / "pairs.dump"
    write_dump(path, "ENTRIES", [(0, BOX, [f"c_pairs[{k}]" for k in range(1, 34)], data)], fmt="%.17g")
    reader = open_dump(path)
    assert isinstance(reader, PairDumpReader)
    frame = reader[0]
    np.testing.assert_array_equal(frame.column("delta"), data[:, 32])
    np.testing.assert_array_equal(frame.column("id_j"), data[:, 13])
    with pytest.raises(DumpError, match="33 pair columns do not fit keywords 'pos id delta'"):
        open_dump(path, keywords="pos id delta")[0]
