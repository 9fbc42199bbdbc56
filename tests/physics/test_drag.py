"""Drag laws against hand-computed numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granuflow.physics import drag

MU, RHO, G = 1e-3, 1000.0, 9.81


def test_reynolds_and_cd_by_hand():
    assert drag.particle_reynolds(5e-4, 0.08, RHO, MU) == pytest.approx(40.0)
    assert drag.particle_reynolds(5e-4, 0.08, RHO, MU, eps=0.5) == pytest.approx(20.0)
    assert drag.cd_schiller_naumann(40.0) == pytest.approx(24 / 40 * (1 + 0.15 * 40**0.687))
    assert drag.cd_schiller_naumann(2000.0) == 0.44
    assert drag.cd_dallavalle(100.0) == pytest.approx((0.63 + 0.48) ** 2)
    # chi: 3.7 - 0.65 exp(-(1.5 - 2)^2/2) at Re = 100; 3.05 at Re = 10^1.5; 3.7 at Re -> 0
    assert drag.difelice_chi(100.0) == pytest.approx(3.7 - 0.65 * math.exp(-0.125))
    assert drag.difelice_chi(10**1.5) == pytest.approx(3.05)
    assert drag.difelice_chi(0.0) == 3.7


def test_beta_laws_by_hand():
    d, s = 5e-4, 0.08
    assert drag.stokes_beta(d, MU) == pytest.approx(3 * math.pi * MU * d)
    re = RHO * d * s / MU
    sn = 0.5 * drag.cd_schiller_naumann(re) * RHO * math.pi * d**2 / 4 * s  # F = beta s = 1/2 Cd rho A s^2
    assert drag.schiller_naumann_beta(d, s) == pytest.approx(sn, rel=1e-12)
    eps = 0.8
    re_e = RHO * d * eps * s / MU
    chi = 3.7 - 0.65 * math.exp(-((1.5 - math.log10(re_e)) ** 2) / 2)
    by_hand = 0.125 * (0.63 + 4.8 / math.sqrt(re_e)) ** 2 * RHO * math.pi * d**2 * eps ** (2 - chi) * s / eps
    assert drag.difelice_beta(d, s, eps) == pytest.approx(by_hand, rel=1e-12)
    # zero slip: finite, the Stokes-like limit (pi/8) 4.8^2 mu d eps^-3.7
    assert drag.difelice_beta(d, 0.0, eps) == pytest.approx(math.pi / 8 * 4.8**2 * MU * d * eps**-3.7)
    got = drag.drag_beta("difelice", np.full(3, d), np.array([0.0, s, s]), np.array([1, eps, 1.0]))
    assert got.shape == (3,) and got[1] == pytest.approx(by_hand)
    with pytest.raises(ValueError, match="drag law 'ergun' unknown"):
        drag.drag_beta("ergun", d, s)


@pytest.mark.parametrize("d, rho_p, law, want", [
    (5e-4, 2900, "schiller_naumann", 0.086449457),  # LIGGGHTS fix addforce run: 0.08645 (shared notes)
    (2e-3, 2500, "schiller_naumann", 0.267392140),  # LIGGGHTS: 0.267392
    (5e-4, 2900, "difelice", 0.080353041),
    (2e-3, 2500, "difelice", 0.232314692),
])
def test_terminal_velocity_balances_weight(d, rho_p, law, want):
    v = drag.terminal_velocity(d, rho_p, law)
    assert v == pytest.approx(want, rel=1e-8)
    w = (rho_p - RHO) * math.pi / 6 * d**3 * G
    re = RHO * d * v / MU
    cd = drag.cd_dallavalle(re) if law == "difelice" else drag.cd_schiller_naumann(re)
    assert 0.5 * cd * RHO * math.pi * d**2 / 4 * v**2 == pytest.approx(w, rel=1e-10)


def test_stokes_terminal_velocity_closed_form():
    assert drag.terminal_velocity(1e-4, 2500, "stokes") == pytest.approx(1500 * G * 1e-8 / (18 * MU), rel=1e-10)
    with pytest.raises(ValueError, match="denser than the fluid"):
        drag.terminal_velocity(1e-3, 900)


def test_hindered_settling_richardson_zaki():
    # Rowe: n = 4.7 at Re -> 0, 2.34 in the Newton limit; Re_t = 40 of a fine: n = 2.964
    assert drag.richardson_zaki_exponent(0.0) == pytest.approx(4.7)
    assert drag.richardson_zaki_exponent(1e9) == pytest.approx(0.41 / 0.175, rel=1e-3)
    r = 40.0**0.75
    assert drag.richardson_zaki_exponent(40.0) == pytest.approx((4.7 + 0.41 * r) / (1 + 0.175 * r))
    assert drag.hindered_settling_velocity(0.1, 0.8, 3.0) == pytest.approx(0.1 * 0.512)
    # model B Di Felice, batch settling v = eps s(eps): in the suspension beta s = weight, and
    # within 2 % of Richardson-Zaki for the fines at eps 0.7-0.9
    d, rho_p = 5e-4, 2900
    vt = drag.terminal_velocity(d, rho_p)
    n = drag.richardson_zaki_exponent(drag.particle_reynolds(d, vt))
    eps = np.array([0.7, 0.8, 0.9])
    v = drag.difelice_batch_settling_velocity(d, rho_p, eps)
    s = v / eps
    assert drag.difelice_beta(d, s, eps) * s == pytest.approx(drag.apparent_weight(d, rho_p), rel=1e-10)
    assert v / (vt * eps**n) == pytest.approx(1.0, abs=0.025)


def test_cylinder_terminal_velocity_balances_whites_drag():
    d, m = 3.46e-3, 2.3e-3  # kg/m: the 93-fine cluster of tests/fluid per length of a 5 mm slab
    v = drag.cylinder_terminal_velocity(d, m)
    re = 1000.0 * d * v / 1e-3
    assert 0.5 * 1000.0 * (1 + 10 * re ** (-2 / 3)) * d * v**2 == pytest.approx(m * 9.81, rel=1e-9)
    assert 1 < re < 2e5  # inside White's range
    assert drag.cylinder_terminal_velocity(d, 4 * m) > 1.9 * v  # ~sqrt(4) in the form-drag regime
