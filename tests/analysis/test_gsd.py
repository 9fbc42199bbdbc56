"""Granule sizes (unwrapped, principal extents), cumulative GSDs and distances, by hand."""

import numpy as np
import pytest

from granuflow.analysis.gsd import (
    GSD,
    continuous_gsd,
    distances,
    granule_table,
    seed_mask,
    sieve_gsd,
    unwrap_periodic,
)
from granuflow.config import sieve_series_mm
from granuflow.state import Box, ParticleState

RF, RS = 2.5e-4, 1e-3  # fine and seed radius [m]
BOX = Box([0, 0, 0], [0.1, 0.1, 0.005], (False, False, True))


def state(x, radius):
    x, radius = np.asarray(x, float), np.asarray(radius, float)
    n = len(radius)
    return ParticleState(id=np.arange(1, n + 1), type=np.where(radius > RF, 2, 1), radius=radius,
                         mass=2900 * 4 / 3 * np.pi * radius**3, x=x, v=np.zeros((n, 3)), omega=np.zeros((n, 3)),
                         liquid=np.full(n, 0.1), box=BOX)


def test_table_of_hand_made_granules():
    # granule 0: a seed with two fines along x; granule 1: a rod of 3 fines along y crossing z = 0;
    # granule 2: a lone fine
    x = [[0.05, 0.05, 0.0025], [0.05 + RS + RF, 0.05, 0.0025], [0.05 - RS - RF, 0.05, 0.0025],
         [0.02, 0.02, 0.0049], [0.02, 0.02 + 2 * RF, 0.0049], [0.02, 0.02 + 4 * RF, 0.0049],
         [0.08, 0.08, 0.001]]
    x[4][2] = 0.0049 + 0.0003 - 0.005  # the middle fine sits across the periodic face
    radius = [RS, RF, RF, RF, RF, RF, RF]
    s = state(x, radius)
    labels = np.array([0, 0, 0, 1, 1, 1, 2])
    t = granule_table(s, labels, seed_mask(s))
    np.testing.assert_array_equal(t.n_particles, [3, 3, 1])
    np.testing.assert_array_equal(t.n_seeds, [1, 0, 0])
    np.testing.assert_allclose(t.mass, [s.mass[:3].sum(), 3 * s.mass[3], s.mass[6]])
    # granule 0: e1 = 2 RS + 4 RF along x, e2 = e3 = 2 RS -> sieve size = seed diameter
    np.testing.assert_allclose(t.extents[0], [2 * RS + 4 * RF, 2 * RS, 2 * RS], rtol=1e-9)
    assert t.size[0] == pytest.approx(2 * RS)
    # granule 1 unwrapped across z: centres 0.3 mm apart in z, 0.5 mm in y; e2 = fine diameter
    d = np.hypot(4 * RF, 0.0)  # end-to-end along the rod's axis (the middle one is off-axis in z)
    assert t.extents[1, 0] > d and t.extents[1, 0] < d + 2 * RF + 3e-4
    assert not t.spans_period.any()
    assert t.size[2] == pytest.approx(2 * RF) and t.volume_diameter[2] == pytest.approx(2 * RF)
    np.testing.assert_allclose(t.volume_diameter[0], 2 * np.cbrt(RS**3 + 2 * RF**3))
    np.testing.assert_allclose(t.liquid_volume, 0.1 * 4 / 3 * np.pi * np.bincount(labels, np.array(radius) ** 3))


def test_unwrap_cuts_at_largest_gap_and_flags_wrapping():
    z = np.array([0.0001, 0.0046, 0.0049, 0.002, 0.0030, 0.0040, 0.0010, 0.0])
    x = np.column_stack([np.zeros(8), np.zeros(8), z])
    labels = np.array([0, 0, 0, 1, 1, 1, 2, 2])
    xu, spans = unwrap_periodic(x, labels, BOX, np.full(8, RF))
    np.testing.assert_allclose(np.sort(xu[:3, 2]), [0.0046, 0.0049, 0.0051])  # 0.0001 moved up one period
    np.testing.assert_allclose(xu[3:6, 2], z[3:6])  # nothing to cut
    assert not spans.any()
    ring = np.column_stack([np.zeros(10), np.zeros(10), np.arange(10) * 0.0005])  # a chain round the period
    _, spans = unwrap_periodic(ring, np.zeros(10, int), BOX, np.full(10, RF))
    assert spans[0]


def test_gsd_matches_hand_computed_values():
    size = np.array([0.5, 0.5, 2.0, 3.0, 9.0])
    mass = np.array([1.0, 1.0, 4.0, 2.0, 2.0])  # total 10
    g = continuous_gsd(size, mass)
    np.testing.assert_allclose(g.size_mm, [0.5, 2.0, 3.0, 9.0])
    np.testing.assert_allclose(g.cum_mass_fraction, [0.2, 0.6, 0.8, 1.0])
    assert np.all(np.diff(g.cum_mass_fraction) >= 0) and g.cum_mass_fraction[-1] == 1.0
    assert g.quantiles() == {"d10_mm": 0.5, "d50_mm": 2.0, "d90_mm": 9.0}
    series = sieve_series_mm()  # the study's: 0, 0.5, 1, 1.41, 2, 2.83, 4, 5.66, 8
    s = sieve_gsd(size, mass, series)
    np.testing.assert_allclose(s.size_mm, [0, 0.5, 1, 1.41, 2, 2.83, 4, 5.66, 8, 9.0])
    # passing fraction: pan 0; 0.5 mm sieve passes the fines (size <= aperture); 2 mm passes the 2 mm granule
    np.testing.assert_allclose(s.cum_mass_fraction, [0, 0.2, 0.2, 0.2, 0.6, 0.6, 0.8, 0.8, 0.8, 1.0])


def test_distances_ks_and_log_wasserstein():
    a = GSD(np.array([1.0, 2.0]), np.array([0.5, 1.0]))
    b = GSD(np.array([2.0, 4.0]), np.array([0.5, 1.0]))
    d = distances(a, b)
    assert d["ks"] == pytest.approx(0.5)
    # |Fa - Fb| = 0.5 on [1, 2) and 0.5 on [2, 4): 0.5 ln 2 + 0.5 ln 2
    assert d["w1_log"] == pytest.approx(np.log(2.0))
    # shifting a distribution by a factor k in size gives W1 = ln k
    c = GSD(a.size_mm * 3, a.cum_mass_fraction)
    assert distances(a, c)["w1_log"] == pytest.approx(np.log(3.0))
    assert distances(a, a) == {"ks": 0.0, "w1_log": 0.0}
