"""Formulas against hand-computed values and LIGGGHTS's own numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granuflow import physics


def test_rayleigh_time_matches_liggghts_check_timestep():
    # LIGGGHTS 3.8.0, fix check/timestep/gran at dt = 2e-5 on 0.5 mm fines (Table 3 material):
    # "time-step is 64.801099 % of rayleigh time"
    t_r = physics.rayleigh_time(0.25e-3, 2900, 5.7e6, 0.3)
    assert t_r == pytest.approx(2e-5 / 0.64801099, rel=1e-6)


def test_rayleigh_time_by_hand_and_vectorised():
    g = 5.7e6 / 2.6
    by_hand = math.pi * 1e-3 * math.sqrt(2900 / g) / (0.1631 * 0.3 + 0.8766)
    got = physics.rayleigh_time(np.array([0.25e-3, 1e-3]), 2900, 5.7e6, 0.3)
    assert got.shape == (2,) and got[1] == pytest.approx(by_hand, rel=1e-12)
    assert got[1] / got[0] == pytest.approx(4.0)


def test_bridge_volume_and_rupture_distance():
    ri, rj, li, lj = 0.25e-3, 1e-3, 0.0, 0.12
    vb = physics.bridge_volume(ri, rj, li, lj)
    assert vb == pytest.approx(0.05 * 4 / 3 * math.pi * 1e-9 * 0.12)
    # Lian: Vb^(1/3) = 0.29 mm; the maxSep = 1.1 cutoff 0.125 mm governs (shared notes)
    assert np.cbrt(vb) == pytest.approx(0.2932e-3, rel=1e-3)
    assert physics.rupture_distance(ri, rj, vb, 0.0, 1.1) == pytest.approx(0.125e-3)
    assert physics.rupture_distance(ri, rj, vb, 0.0, 1.5) == pytest.approx(np.cbrt(vb))
    active = physics.bridge_active(np.array([-1e-5, 0.1e-3, 0.13e-3]), ri, rj, vb, 0.0, 1.1)
    assert active.tolist() == [True, True, False]
    assert not physics.bridge_active(0.0, ri, rj, 1e-18, 0.0, 1.1)  # below LIGGGHTS's 1e-17 m^3 threshold


def test_capillary_force_touching_and_separated_by_hand():
    r_eff, vb, gamma = physics.effective_radius(1e-3, 1e-3), 1e-11, 0.073
    assert r_eff == 0.5e-3
    touching = physics.capillary_force(0.0, r_eff, vb, gamma)
    assert touching == pytest.approx(-2 * math.pi * 0.5e-3 * 0.073)
    overlap = physics.capillary_force(-1e-6, r_eff, vb, gamma)
    assert overlap == pytest.approx(touching * (1 + 1e-6 * math.sqrt(math.pi * r_eff / (2 * vb))))
    h = 50e-6
    k = -1 + math.sqrt(1 + 2 * vb / (math.pi * r_eff * h * h))
    alpha = math.sqrt(h / r_eff * k)
    by_hand = -2 * math.pi * r_eff * gamma * (1 / (1 + h / (h * k)) + math.sin(alpha) ** 2)
    assert physics.capillary_force(h, r_eff, vb, gamma) == pytest.approx(by_hand, rel=1e-12)
    # As gap -> 0 the separated form keeps its half-filling-angle term, so LIGGGHTS's force
    # jumps at contact (here by 21 %); beyond contact it weakens with distance
    f = physics.capillary_force(np.array([1e-9, 1e-5, 5e-5, 1e-4]), r_eff, vb, gamma)
    assert f[0] / touching == pytest.approx(1.2092, rel=1e-3) and np.all(np.diff(f) > 0)


def test_viscous_forces_by_hand():
    mu, r_eff = 1e-3, 0.5e-3
    # gap/rEff = 0.1 > minSep: Nase with the real gap
    c_n, c_t = physics.nase_coefficients(0.1 * r_eff, r_eff, mu, 0.02)
    assert c_n * -0.01 == pytest.approx(6 * math.pi * mu * r_eff * 0.01 / 0.1)
    # gap below minSep*rEff and touching pairs use minSep
    assert physics.nase_coefficients(0.001 * r_eff, r_eff, mu, 0.02)[0] == pytest.approx(
        physics.nase_coefficients(-1e-6, r_eff, mu, 0.02)[0])
    assert c_t == pytest.approx(-6 * math.pi * mu * r_eff * (0.5333333 * math.log(10) + 0.9588))


def test_bridge_forces_pair_geometry():
    # two seeds 0.1 mm apart along x, i approaching j, no spin
    out = physics.bridge_forces(
        delta=np.array([[-2.1e-3, 0, 0]]), ri=[1e-3], rj=[1e-3], li=[0.12], lj=[0.12],
        vi=[[0.01, 0, 0]], vj=[[0, 0, 0]], omega_i=[[0, 0, 0]], omega_j=[[0, 0, 0]],
        surface_tension=0.073, viscosity=1e-3, theta=0.0, min_sep_ratio=0.02, max_sep_ratio=1.1, volume_fraction=0.05)
    assert out["gap"][0] == pytest.approx(0.1e-3) and out["active"][0]
    # capillary pulls i towards j (+x), viscous resists the approach (-x... i.e. also along n = -x)
    n = np.array([-1.0, 0, 0])
    assert out["force"][0] @ n < 0
    assert out["f_bridge"][0] == pytest.approx(abs(out["f_cap"][0] + out["f_visc_n"][0]))
    assert out["f_visc_t"][0] == pytest.approx(0.0, abs=1e-18)


def test_froude_numbers():
    assert physics.drum_froude(0.1, 36) == pytest.approx(0.0725, rel=1e-3)  # study: Fr ~ 0.07
    assert physics.sieve_froude(0.01, math.sqrt(1.5 * 9.81 / 0.01) / (2 * math.pi)) == pytest.approx(1.5)


def test_hertz_by_hand():
    y_eff = physics.effective_youngs_modulus(5.7e6, 0.3)
    assert y_eff == pytest.approx(5.7e6 / (2 * 0.91))  # two bodies of the same material
    assert physics.effective_radius(0.25e-3, 1e-3) == pytest.approx(0.2e-3)
    m_eff = 2900 * 4 / 3 * math.pi * 0.25e-3**3 / 2
    t = physics.hertz_contact_time(0.125e-3, m_eff, y_eff, 0.1)
    assert t == pytest.approx(2.868 * (m_eff**2 / (0.125e-3 * y_eff**2 * 0.1)) ** 0.2)
    assert physics.sieve_angular_frequency(1.5, 1e-3) == pytest.approx(121.30539971, rel=1e-9)
