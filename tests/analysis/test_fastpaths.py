"""The analysis fast paths give exactly what the plain code they replace gives."""

import re

import numpy as np
import pytest

import granuflow.io.dump as dump_module
from granuflow.analysis.bridges import pairs_from_state
from granuflow.analysis.granules import morton_order, strongest_edges
from granuflow.analysis.gsd import unwrap_periodic
from granuflow.errors import DumpError
from granuflow.io.dump import AtomDumpReader, write_dump
from granuflow.io.tables import write_csv
from granuflow.physics import BridgeModel
from granuflow.state import Box, ParticleState

COLUMNS = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz",
           "omegax", "omegay", "omegaz", "f_surfaceLiquidContent[0]"]
BOX = Box([0, 0, 0], [0.01, 0.01, 0.01], (True, True, False))


def _table(n, rng):
    data = rng.normal(0, 1e-3, (n, len(COLUMNS)))
    data[:, 0] = rng.permutation(n) + 1
    data[:, 1] = rng.integers(1, 3, n)
    return data


def _both_parsers(path, k=0):
    fast = AtomDumpReader(path)[k]
    dump_module.FAST_PARSER = False
    try:
        slow = AtomDumpReader(path)[k]
    finally:
        dump_module.FAST_PARSER = True
    return fast, slow


@pytest.mark.parametrize("trailing_space", [False, True])
def test_fast_parser_matches_numpy(tmp_path, trailing_space):
    pytest.importorskip("polars")
    rng = np.random.default_rng(7)
    data = _table(3000, rng)  # > FAST_PARSER_MIN_BYTES
    path = tmp_path / "atoms.dump"
    write_dump(path, "ATOMS", [(5, BOX, COLUMNS, data), (9, BOX, COLUMNS, data[:2500])],
               fmt=["%d", "%d"] + ["%g"] * 12)
    if trailing_space:  # LIGGGHTS ends each row with a space
        lines = path.read_text().splitlines()
        path.write_text("".join(f"{line} \n" if len(line.split()) == len(COLUMNS) and not line.startswith("ITEM")
                                else f"{line}\n" for line in lines))
    for k, n in ((0, 3000), (1, 2500)):
        fast, slow = _both_parsers(path, k)
        assert fast.data.shape == (n, len(COLUMNS))
        np.testing.assert_array_equal(fast.data, slow.data)
        assert fast.columns == slow.columns


def test_fast_parser_failures_keep_the_messages(tmp_path):
    rng = np.random.default_rng(8)
    path = tmp_path / "bad.dump"
    write_dump(path, "ATOMS", [(0, BOX, COLUMNS, _table(3000, rng))], fmt=["%d", "%d"] + ["%g"] * 12)
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-3]))
    with pytest.raises(DumpError, match=re.escape(f"{path}: frame 0 (step 0), line {len(lines) - 2}: truncated")):
        AtomDumpReader(path)[0]
    path.write_text("".join(lines[:100] + [lines[100].rstrip("\n") + " 7\n"] + lines[101:]))
    with pytest.raises(DumpError, match=r"frame 0 \(step 0\), line 101: row 92 has 15 values, expected 14"):
        AtomDumpReader(path)[0]
    path.write_text("".join(lines[:100] + ["1 2 abc" + lines[100][7:]] + lines[101:]))
    with pytest.raises(DumpError, match=r"line 101: row 92 holds a value that is not a number"):
        AtomDumpReader(path)[0]
    # runs of spaces are legal for numpy: the fast path hands them over
    path.write_text("".join(lines[:100] + [lines[100].replace(" ", "  ")] + lines[101:]))
    fast, slow = _both_parsers(path)
    np.testing.assert_array_equal(fast.data, slow.data)


def _brute_pairs(x, radius, box, ratio):
    d = box.minimum_image(x[:, None, :] - x[None, :, :])
    close = np.linalg.norm(d, axis=-1) < ratio * (radius.max() + radius.max())
    i, j = np.nonzero(np.triu(close, 1))
    return i, j


@pytest.mark.parametrize("periodic, side, n", [((True, True, True), 0.02, 1500), ((True, False, True), 0.02, 1500),
                                               ((False, False, False), 0.02, 1500),
                                               ((True, True, True), 0.004, 60)])  # < 4 reach: boxsize trees
def test_pairs_with_periodic_images_match_brute_force(periodic, side, n):
    rng = np.random.default_rng(9)
    box = Box([0, 0, 0], [side, 0.75 * side, side], periodic)
    radius = np.full(n, 5e-4)
    x = rng.random((n, 3)) * box.length
    state = ParticleState(id=np.arange(1, n + 1), type=np.ones(n, int), radius=radius, mass=np.ones(n), x=x,
                          v=np.zeros((n, 3)), omega=np.zeros((n, 3)), liquid=np.zeros(n), box=box)
    i, j = pairs_from_state(state, BridgeModel.study())
    bi, bj = _brute_pairs(x, radius, box, 1.1)
    assert len(i) > 10
    np.testing.assert_array_equal(i, bi)
    np.testing.assert_array_equal(j, bj)


def test_pairs_two_size_classes_match_periodic_trees():
    rng = np.random.default_rng(10)
    n = 2000
    box = Box([-0.01, 0, 0], [0.01, 0.02, 0.02], (True, True, True))
    radius = np.where(rng.random(n) < 0.1, 1e-3, 2.5e-4)
    x = box.lo + rng.random((n, 3)) * box.length
    state = ParticleState(id=np.arange(1, n + 1), type=np.ones(n, int), radius=radius, mass=np.ones(n), x=x,
                          v=np.zeros((n, 3)), omega=np.zeros((n, 3)), liquid=np.zeros(n), box=box)
    i, j = pairs_from_state(state, BridgeModel.study())
    d = np.linalg.norm(box.minimum_image(x[i] - x[j]), axis=1)
    rmax = np.where(radius[i] > 5e-4, 1e-3, 2.5e-4) + np.where(radius[j] > 5e-4, 1e-3, 2.5e-4)
    assert np.all(d < 1.1 * rmax) and np.all(i < j)
    # every class pair closer than its cutoff is found
    dd = np.linalg.norm(box.minimum_image(x[:, None] - x[None]), axis=-1)
    cut = 1.1 * (np.where(radius > 5e-4, 1e-3, 2.5e-4)[:, None] + np.where(radius > 5e-4, 1e-3, 2.5e-4)[None])
    bi, bj = np.nonzero(np.triu(dd < cut, 1))
    np.testing.assert_array_equal(i, bi)
    np.testing.assert_array_equal(j, bj)


def test_strongest_edges_and_morton_match_the_plain_forms():
    rng = np.random.default_rng(11)
    for _ in range(300):
        w = rng.integers(0, 5, rng.integers(1, 50)).astype(float)
        zeta = rng.random() * 0.99
        drop = int(np.floor(zeta * len(w)))
        np.testing.assert_array_equal(strongest_edges(w, zeta), np.sort(np.argsort(w, kind="stable")[drop:]))
    x = rng.random((5000, 3))
    x[:100] = x[100:200]  # equal codes: ties keep row order
    lo, hi = x.min(axis=0), x.max(axis=0)
    q = ((x - lo) / (hi - lo) * 1023).astype(np.uint64)
    code = np.zeros(len(x), np.uint64)
    for b in range(10):
        for axis in range(3):
            code |= ((q[:, axis] >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b + axis)
    np.testing.assert_array_equal(morton_order(x), np.argsort(code, kind="stable"))


def test_integer_csv_matches_str_format(tmp_path):
    rng = np.random.default_rng(12)
    for k in range(50):
        cols = {f"c{m}": rng.integers(-10 ** rng.integers(1, 18), 10 ** rng.integers(1, 18), rng.integers(1, 40))
                for m in range(1)}
        n = len(cols["c0"])
        cols["b"] = rng.random(n) < 0.5
        cols["u"] = rng.integers(0, 2**31, n).astype(np.uint32)
        path = write_csv(tmp_path / f"t{k}.csv", cols)
        rows = zip(*(v.tolist() for v in cols.values()))
        want = "c0,b,u\n" + "".join(f"{a:d},{int(b):d},{c:d}\n" for a, b, c in rows)
        assert path.read_text() == want


def _unwrap_reference(x, labels, box, radius):
    """The lexsort form of gsd.unwrap_periodic."""
    x = np.array(x, float, copy=True)
    spans = np.zeros(int(labels.max(initial=-1)) + 1, bool)
    for axis in np.flatnonzero(box.periodic_mask):
        period = box.length[axis]
        c = box.lo[axis] + np.mod(x[:, axis] - box.lo[axis], period)
        order = np.lexsort((c, labels))
        cs, ls = c[order], labels[order]
        starts = np.flatnonzero(np.r_[True, ls[1:] != ls[:-1]])
        group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(ls)]))
        last = np.r_[starts[1:], len(ls)] - 1
        gap = np.empty(len(cs))
        gap[:-1] = cs[1:] - cs[:-1]
        gap[last] = cs[starts] + period - cs[last]
        biggest = np.maximum.reduceat(gap, starts)
        idx = np.arange(len(cs))
        cut = np.minimum.reduceat(np.where(gap == biggest[group], idx, len(cs)), starts)
        x[order, axis] = cs + period * ((idx <= cut[group]) & (cut[group] != last[group]))
        spans[ls[starts]] |= biggest < 2.2 * np.maximum.reduceat(radius[order], starts)
    return x, spans


def test_unwrap_matches_lexsort_form():
    rng = np.random.default_rng(13)
    for _ in range(200):
        n = int(rng.integers(1, 80))
        box = Box([0, -1, 0.5], [1, 1, 0.7], tuple(rng.random(3) < 0.6))
        x = rng.random((n, 3)) * [1, 2, 0.2] + [0, -1, 0.5] + rng.normal(0, 0.05, (n, 3))
        x[rng.random(n) < 0.2, 0] = 0.3  # equal coordinates
        labels = np.unique(rng.integers(0, rng.integers(1, 12), n), return_inverse=True)[1]
        radius = rng.random(n) * 0.2
        got, want = unwrap_periodic(x, labels, box, radius), _unwrap_reference(x, labels, box, radius)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


def test_long_mixed_csv_matches_row_format(tmp_path):
    rng = np.random.default_rng(14)
    n = 12_000  # above the distinct-value path's threshold
    cols = {"k": np.arange(n), "flag": rng.random(n) < 0.3, "name": np.full(n, "leiden"),
            "few": rng.choice([0.5, -0.0, 0.0, 1e-7, np.nan, np.inf, 1 / 3], n),
            "many": rng.normal(0, 1e-3, n), "u": rng.integers(0, 9, n).astype(np.uint64)}
    path = write_csv(tmp_path / "t.csv", cols)
    lists = [v.astype(np.int64).tolist() if v.dtype.kind == "b" else v.tolist() for v in cols.values()]
    want = "k,flag,name,few,many,u\n" + "\n".join(map("{:d},{:d},{},{:.9g},{:.9g},{:d}".format, *lists)) + "\n"
    assert path.read_text() == want


def test_unwrap_compact_granules_match_lexsort_form():
    """Compact granules (cut at the wrap-around gap without a sort) mixed with ones across a face."""
    rng = np.random.default_rng(15)
    box = Box([0, -1, 0.5], [1, 1, 0.7], (True, True, True))
    for _ in range(100):
        g = int(rng.integers(1, 15))
        labels = rng.integers(0, g, 200)
        centre = rng.random((g, 3)) * [1, 2, 0.2] + [0, -1, 0.5]
        x = centre[labels] + rng.normal(0, rng.choice([0.001, 0.01, 0.2]), (200, 3))
        labels = np.unique(labels, return_inverse=True)[1]
        radius = rng.random(200) * 0.01
        got, want = unwrap_periodic(x, labels, box, radius), _unwrap_reference(x, labels, box, radius)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


def test_stable_label_order_matches_stable_argsort():
    from granuflow.analysis.gsd import stable_label_order

    rng = np.random.default_rng(16)
    for n, g in ((0, 1), (1, 1), (1000, 3), (5000, 4000)):
        labels = rng.integers(0, g, n)
        np.testing.assert_array_equal(stable_label_order(labels), np.argsort(labels, kind="stable"))


def test_integer_csv_numpy_path_matches_polars_path(tmp_path, monkeypatch):
    import granuflow.io.tables as tables

    rng = np.random.default_rng(17)
    cols = {"a": rng.integers(-10**15, 10**15, 500), "b": rng.random(500) < 0.5,
            "c": rng.integers(0, 2**31, 500).astype(np.uint32)}
    fast = write_csv(tmp_path / "fast.csv", cols).read_bytes()
    monkeypatch.setattr(tables, "_int_rows_polars", lambda arrays: None)
    assert write_csv(tmp_path / "plain.csv", cols).read_bytes() == fast
