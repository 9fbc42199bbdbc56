"""Reading only some columns of a frame (DumpReader.frame(k, columns), the pair path of the analysis):
the same values as reading all, chunk by chunk, and the same one-line errors."""

from __future__ import annotations

import re

import numpy as np
import pytest
from parsers import use_parser

from granuflow.analysis.bridges import PAIR_DUMP_COLUMNS, canonical_pairs
from granuflow.errors import DumpError
from granuflow.io import dump
from granuflow.io.dump import PairDumpReader, write_dump
from granuflow.state import Box, ParticleState

BOX = Box([0.0, 0.0, 0.0], [0.01, 0.01, 0.005], (True, True, False))
HEADER = [f"c_pairs[{k}]" for k in range(1, 34)]
FMT = ["%.12g"] * 12 + ["%.0f"] * 3 + ["%.12g"] * 18


def pair_table(n, rng):
    data = rng.normal(0, 1e-3, (n, 33))
    data[:, 12:14] = rng.integers(1, 500, (n, 2))
    data[:, 14] = rng.integers(0, 2, n)
    return data


@pytest.fixture(params=["fast", "numpy"])
def chunked(request, monkeypatch):
    """Small chunks (a frame spans many), through polars (forced on small chunks) or numpy."""
    monkeypatch.setattr(dump, "CHUNK_BYTES", 4096)
    return use_parser(request.param, monkeypatch, "_fast_columns")


def write(path, frames, trailing=False):
    write_dump(path, "ENTRIES", [(step, BOX, HEADER, data) for step, data in frames], fmt=FMT)
    if trailing:  # LIGGGHTS ends each row with a space
        lines = path.read_text().splitlines()
        path.write_text("".join(f"{line} \n" if not line.startswith("ITEM") and len(line.split()) == 33
                                else f"{line}\n" for line in lines))


@pytest.mark.parametrize("trailing", [False, True])
def test_some_columns_are_the_columns_of_the_whole_frame(tmp_path, chunked, trailing):
    rng = np.random.default_rng(3)
    path = tmp_path / "pairs.dump"
    write(path, [(0, pair_table(300, rng)), (10, pair_table(257, rng)), (20, pair_table(0, rng))], trailing)
    wanted = PAIR_DUMP_COLUMNS + ("fz", "no_such_column")
    for k, step in enumerate((0, 10, 20)):
        full = PairDumpReader(path)[k]
        part = PairDumpReader(path).frame_at_step(step, wanted)
        assert part.columns == ["x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "id_i", "id_j", "fz", "delta"]
        assert len(part) == len(full) and part.data.flags.f_contiguous
        for name in part.columns:
            np.testing.assert_array_equal(part.column(name), full.column(name))
            assert part.precision(name) == full.precision(name)
        assert not part.has("periodic")
        assert part.where(5) == full.where(5)
    kind, used = chunked
    assert (sum(used) > 10) == (kind == "fast")  # many chunks, each parsed by the parser under test


def read_both_ways(path):
    """Frame 0 (step 0) by index (the frames indexed first) and by step (its end found while reading it)."""
    for read in (lambda r: r.frame(0, PAIR_DUMP_COLUMNS), lambda r: r.frame_at_step(0, PAIR_DUMP_COLUMNS)):
        yield lambda: read(PairDumpReader(path))


def corrupt(path, line_no, edit):
    lines = path.read_text().splitlines(keepends=True)
    lines[line_no - 1] = edit(lines[line_no - 1])
    path.write_text("".join(lines))


@pytest.mark.parametrize("trailing", [False, True])
@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace(" ", " 7 ", 1), "row {row} has 34 values, expected 33"),  # an extra value
    (lambda s: s.split(" ", 1)[1], "row {row} has 32 values, expected 33"),  # a missing one
    (lambda s: s.replace(" ", "\n", 1), "row {row} has 1 values, expected 33"),  # a row broken in two
    (lambda s: "abc " + s.split(" ", 1)[1], "row {row} holds a value that is not a number"),  # in a column read
])
def test_ragged_rows_are_refused_wherever_the_chunks_end(tmp_path, chunked, trailing, edit, message):
    rng = np.random.default_rng(4)
    path = tmp_path / "pairs.dump"
    write(path, [(0, pair_table(300, rng)), (10, pair_table(20, rng))], trailing)
    line = 9 + 211  # row 211 of frame 0, past several chunk boundaries
    corrupt(path, line, edit)
    for read in read_both_ways(path):
        with pytest.raises(DumpError, match=re.escape(f"{path}: frame 0 (step 0), line {line}: "
                                                      + message.format(row=211))):
            read()


def test_runs_of_spaces_are_read_as_before(tmp_path, chunked):
    rng = np.random.default_rng(8)
    path = tmp_path / "pairs.dump"
    write(path, [(0, pair_table(300, rng))])
    corrupt(path, 9 + 150, lambda s: s.replace(" ", "   "))  # legal: the fast path hands the chunk to numpy
    full, part = PairDumpReader(path)[0], PairDumpReader(path).frame(0, PAIR_DUMP_COLUMNS)
    for name in part.columns:
        np.testing.assert_array_equal(part.column(name), full.column(name))


def test_row_count_and_non_finite_values_are_refused(tmp_path, chunked):
    rng = np.random.default_rng(5)
    path = tmp_path / "pairs.dump"
    write(path, [(0, pair_table(300, rng))])
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-2]))
    for read in read_both_ways(path):
        with pytest.raises(DumpError, match=re.escape(f"{path}: frame 0 (step 0), line {len(lines) - 1}: "
                                                      "truncated: header announces 300 rows, found 298")):
            read()
    path.write_text("".join(lines + lines[-2:] + lines[:9]))  # two rows too many, then another frame
    for read in read_both_ways(path):
        with pytest.raises(DumpError, match=re.escape(f"{path}: frame 0 (step 0), line {len(lines) + 1}: more rows "
                                                      "than the 300 the header announces")):
            read()
    write(path, [(0, pair_table(300, rng))])
    corrupt(path, 9 + 250, lambda s: " ".join(s.split()[:32] + ["nan"]) + "\n")
    for read in read_both_ways(path):
        with pytest.raises(DumpError, match=re.escape(f"{path}: frame 0 (step 0), line 259, column 33 "
                                                      "(c_pairs[33]): 'nan' is not a finite number")):
            read()


def test_canonical_pairs_keep_the_first_of_duplicates_in_any_order():
    rng = np.random.default_rng(6)
    i, j = rng.integers(0, 50, 400), rng.integers(0, 50, 400)
    extra = np.arange(400.0)

    def reference(i, j, e):  # the stable-sort definition
        a, b = np.minimum(i, j), np.maximum(i, j)
        keep = a != b
        key = (a * 64 + b)[keep]
        order = np.argsort(key, kind="stable")
        first = np.r_[True, np.diff(key[order]) != 0]
        return key[order][first] // 64, key[order][first] % 64, e[keep][order][first]

    for ii, jj in ((i, j), (np.sort(i), np.sort(i) + 1)):  # duplicates; sorted and unique
        for got, want in zip(canonical_pairs(ii, jj, extra), reference(ii, jj, extra)):
            np.testing.assert_array_equal(got, want)
        for got, want in zip(canonical_pairs(ii, jj), reference(ii, jj, extra)[:2]):
            np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("ids", [np.arange(1, 101), np.arange(1, 101) * 10**6])  # dense table, binary search
def test_rows_of_dense_and_sparse_ids(ids):
    rng = np.random.default_rng(7)
    ids = rng.permutation(ids)
    n = len(ids)
    state = ParticleState(id=ids, type=np.ones(n, int), radius=np.ones(n), mass=np.ones(n), x=np.zeros((n, 3)),
                          v=np.zeros((n, 3)), omega=np.zeros((n, 3)), liquid=np.zeros(n), box=BOX)
    want = rng.integers(0, n, 300)
    np.testing.assert_array_equal(state.rows_of(ids[want]), want)
    for bad in (-1, 0, int(ids.max()) + 1, 10**12):
        with pytest.raises(DumpError, match=rf"pair ids \[{bad}\] are not in the atom frame"):
            state.rows_of(np.r_[ids[want], bad])
