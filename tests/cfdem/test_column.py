"""Drum slab -> settling column: tiled along z, relative positions kept, at rest, below the surface."""

from __future__ import annotations

import numpy as np
import pytest

from granuflow.errors import ConfigError
from granuflow.geometry import column as geom
from granuflow.io.datafile import GranularData

T = 5e-3


def slab() -> GranularData:
    rng = np.random.default_rng(3)
    n = 40
    x = np.column_stack([rng.uniform(-0.01, 0.01, n), rng.uniform(-0.015, -0.005, n), rng.uniform(0, T, n)])
    return GranularData(box=np.array([[-0.02, 0.02], [-0.02, 0.02], [0.0, T]]), n_types=3, ids=np.arange(1, n + 1) * 2,
                        types=np.where(np.arange(n) % 5 == 0, 2, 1), diameter=np.where(np.arange(n) % 5 == 0, 2e-3, 1e-3),
                        density=np.full(n, 2900.0), x=x, image=np.zeros((n, 3), np.int64),
                        v=rng.normal(size=(n, 3)), omega=rng.normal(size=(n, 3)))


def test_tiles_keeps_relative_positions_zeroes_velocities():
    data, liquid = slab(), np.linspace(0, 0.3, 40)
    col = geom.column(0.05, 0.2, 0.012, T)
    assert (col.copies, col.depth) == (3, pytest.approx(0.015))
    p = geom.drum_to_column(data, liquid, col, period=T, clearance=2e-3, gap=1e-3)
    n = data.n
    assert p.data.n == 3 * n and np.array_equal(p.data.ids[:n], data.ids)
    assert np.array_equal(p.data.ids[n:2 * n], data.ids + data.ids.max())
    assert np.array_equal(p.liquid, np.tile(liquid, 3)) and np.array_equal(p.data.mass, np.tile(data.mass, 3))
    assert not p.data.v.any() and not p.data.omega.any()
    for c in range(3):  # each copy: the slab translated by one common vector (z shifted by c T)
        shift = p.data.x[c * n:(c + 1) * n] - data.x
        assert np.allclose(shift, shift[0], atol=1e-15) and shift[0, 2] == pytest.approx(c * T)
    top = (p.data.x[:, 1] + p.data.radius).max()
    assert top == pytest.approx(0.2 - 1e-3) == p.bed_top
    lo, hi = (p.data.x[:, 0] - p.data.radius).min(), (p.data.x[:, 0] + p.data.radius).max()
    assert lo == pytest.approx(0.05 - hi)  # centred in x
    assert np.array_equal(p.data.box, [[0, 0.05], [0, 0.2], [0, 0.015]])


def test_bed_that_does_not_fit_is_refused_naming_the_key():
    data = slab()
    ext_x, ext_y = geom.bed_extent(data)
    with pytest.raises(ConfigError, match=r"settle.width = 0.02 m: narrower than the bed .* allowed: >= "):
        geom.drum_to_column(data, np.zeros(40), geom.column(0.02, 0.2, T, T), period=T, clearance=2e-3, gap=1e-3)
    with pytest.raises(ConfigError, match=r"settle.height = 0.01 m: the water level is below the top of the placed bed"):
        geom.drum_to_column(data, np.zeros(40), geom.column(0.05, 0.01, T, T), period=T, clearance=2e-3, gap=1e-3)
    assert geom.fit_problems(data, geom.column(ext_x + 2e-3, ext_y + 1e-3, T, T), clearance=2e-3, gap=1e-3) == []
