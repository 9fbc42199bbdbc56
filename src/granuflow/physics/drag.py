"""Fluid drag on spheres: the laws the coupled settling backend uses, vectorised.

Every law is written as a drag *coefficient* beta [kg/s] with F = beta (u_f - v_p), the form
LIGGGHTS evaluates every step (granuflow.fluid.coupling) and the fluid receives back. The
laws are written through Cd Re, which stays finite at zero slip, so beta never divides by 0.

Sources
-------
- Stokes: beta = 3 pi mu d.
- Schiller & Naumann, Z. Ver. Dtsch. Ing. 77 (1933) 318: Cd = 24/Re (1 + 0.15 Re^0.687),
  Re < 1000; Cd = 0.44 above (Clift, Grace & Weber, *Bubbles, Drops and Particles*, 1978).
- Dallavalle, *Micromeritics* (1948): Cd = (0.63 + 4.8 / sqrt(Re))^2, the single-particle law
  inside Di Felice's.
- Di Felice, Int. J. Multiphase Flow 20 (1994) 153: F = F0(superficial slip) eps^-chi,
  chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2), Re = rho d eps |u - v| / mu. As coded in
  CFDEMcoupling's ``DiFeliceDrag.C`` (modelType B divides by eps, so that it is the total
  fluid-particle force less Archimedes rho_f V g):
  beta = (pi/8) Cd rho d^2 eps^(2-chi) |u - v| / eps.
- Richardson & Zaki, Trans. Inst. Chem. Eng. 32 (1954) 35: batch settling speed v = v_t eps^n;
  the exponent n(Re_t) of Rowe, Chem. Eng. Sci. 42 (1987) 2795:
  n = (4.7 + 0.41 Re_t^0.75) / (1 + 0.175 Re_t^0.75).
"""

from __future__ import annotations

import numpy as np

from granuflow.physics.kinematics import GRAVITY

WATER_DENSITY = 1000.0  # kg/m^3
WATER_VISCOSITY = 1.0e-3  # Pa s (20 C)
#: The drag laws `drag_beta` and `terminal_velocity` know.
DRAG_LAWS = ("difelice", "schiller_naumann", "stokes")
#: Schiller-Naumann holds to Re = 1000; Cd = 0.44 (Newton regime) above.
_SN_RE_MAX = 1000.0


def particle_reynolds(diameter, slip, rho_f=WATER_DENSITY, mu=WATER_VISCOSITY, eps=1.0):
    """Re = rho_f d eps |u - v| / mu (Di Felice's definition: on the superficial slip; eps = 1 in clear fluid)."""
    return rho_f * np.asarray(diameter, float) * np.asarray(eps, float) * np.abs(np.asarray(slip, float)) / mu


def cd_schiller_naumann(re):
    """Schiller-Naumann Cd(Re); 0.44 above Re = 1000."""
    re = np.asarray(re, float)
    with np.errstate(divide="ignore"):
        return np.where(re < _SN_RE_MAX, 24.0 / re * (1.0 + 0.15 * re**0.687), 0.44)


def cd_dallavalle(re):
    """Dallavalle Cd = (0.63 + 4.8/sqrt(Re))^2 (Di Felice's single-sphere law)."""
    with np.errstate(divide="ignore"):
        return (0.63 + 4.8 / np.sqrt(np.asarray(re, float))) ** 2


def difelice_chi(re):
    """Di Felice's voidage exponent chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2); 3.7 at Re -> 0."""
    re = np.asarray(re, float)
    with np.errstate(divide="ignore"):
        return 3.7 - 0.65 * np.exp(-((1.5 - np.log10(re)) ** 2) / 2.0)


def stokes_beta(diameter, mu=WATER_VISCOSITY):
    """beta = 3 pi mu d [kg/s]."""
    return 3.0 * np.pi * mu * np.asarray(diameter, float)


def schiller_naumann_beta(diameter, slip, rho_f=WATER_DENSITY, mu=WATER_VISCOSITY):
    """beta = (pi/8) Cd rho d^2 |slip| = 3 pi mu d (1 + 0.15 Re^0.687) (Re < 1000) [kg/s]."""
    d = np.asarray(diameter, float)
    re = particle_reynolds(d, slip, rho_f, mu)
    cd_re = np.where(re < _SN_RE_MAX, 24.0 * (1.0 + 0.15 * re**0.687), 0.44 * re)
    return np.pi / 8.0 * mu * d * cd_re


def difelice_beta(diameter, slip, eps=1.0, rho_f=WATER_DENSITY, mu=WATER_VISCOSITY):
    """Di Felice drag coefficient for CFDEM's model B [kg/s]: F = beta (u_f - v_p).

    beta = (pi/8) Cd rho d^2 eps^(1-chi) |slip| = (pi/8) mu d (Cd Re) eps^-chi with
    Cd Re = (0.63 sqrt(Re) + 4.8)^2 and Re = rho d eps |slip| / mu. `slip` is |u_f - v_p|
    (interstitial); eps the local void fraction.
    """
    d = np.asarray(diameter, float)
    eps = np.asarray(eps, float)
    re = particle_reynolds(d, slip, rho_f, mu, eps)
    cd_re = (0.63 * np.sqrt(re) + 4.8) ** 2
    return np.pi / 8.0 * mu * d * cd_re * eps ** (-difelice_chi(re))


def drag_beta(law, diameter, slip, eps=1.0, rho_f=WATER_DENSITY, mu=WATER_VISCOSITY):
    """beta of the named law (one of DRAG_LAWS); eps is used by Di Felice only."""
    if law == "difelice":
        return difelice_beta(diameter, slip, eps, rho_f, mu)
    if law == "schiller_naumann":
        return schiller_naumann_beta(diameter, slip, rho_f, mu) * np.ones_like(np.asarray(eps, float))
    if law == "stokes":
        return stokes_beta(diameter, mu) * np.ones_like(np.asarray(slip, float) * np.asarray(eps, float))
    raise ValueError(f"drag law '{law}' unknown; use one of {', '.join(DRAG_LAWS)}")


def apparent_weight(diameter, rho_p, rho_f=WATER_DENSITY, g=GRAVITY):
    """(rho_p - rho_f) pi d^3 / 6 g [N]: weight less Archimedes."""
    d = np.asarray(diameter, float)
    return (np.asarray(rho_p, float) - rho_f) * np.pi / 6.0 * d**3 * g


def terminal_velocity(diameter, rho_p, law="difelice", eps=1.0, rho_f=WATER_DENSITY, mu=WATER_VISCOSITY,
                      g=GRAVITY):
    """Terminal slip speed |u_f - v_p| [m/s] where beta(s) s balances the apparent weight.

    eps = 1: a single sphere in clear fluid. eps < 1 (Di Felice only): the slip of a particle in
    a homogeneous suspension of void fraction eps. Vectorised bisection in log(s), exact to
    ~1e-13 relative (beta s grows monotonically with s for every law here).
    """
    d, rho_p, eps = np.broadcast_arrays(np.asarray(diameter, float), np.asarray(rho_p, float),
                                        np.asarray(eps, float))
    w = apparent_weight(d, rho_p, rho_f, g)
    if np.any(w <= 0):
        raise ValueError("terminal_velocity needs particles denser than the fluid")
    lo = np.full(d.shape, np.log(1e-12))
    hi = np.full(d.shape, np.log(1e3))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        s = np.exp(mid)
        heavy = drag_beta(law, d, s, eps, rho_f, mu) * s < w
        lo = np.where(heavy, mid, lo)
        hi = np.where(heavy, hi, mid)
    out = np.exp(0.5 * (lo + hi))
    return out if out.ndim else float(out)


def cylinder_terminal_velocity(diameter, excess_line_mass, rho_f=WATER_DENSITY, mu=WATER_VISCOSITY, g=GRAVITY):
    """Terminal speed [m/s] of a long cylinder falling broadside, given its excess mass per length
    [kg/m] (weight less buoyancy, / g): the quasi-2D grid's reference for a granule thinner than the
    periodic slab, whose fluid cannot pass it along z. Cd = 1 + 10 Re^(-2/3) (White, Viscous Fluid
    Flow, 2nd ed. 1991, eq. 3-225; 1 < Re < 2e5), solved by bisection like terminal_velocity."""
    d, m = np.broadcast_arrays(np.asarray(diameter, float), np.asarray(excess_line_mass, float))
    w = m * g
    lo, hi = np.full(d.shape, np.log(1e-9)), np.full(d.shape, np.log(1e2))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        s = np.exp(mid)
        re = rho_f * d * s / mu
        heavy = 0.5 * rho_f * (1.0 + 10.0 * re ** (-2.0 / 3.0)) * d * s * s < w
        lo, hi = np.where(heavy, mid, lo), np.where(heavy, hi, mid)
    out = np.exp(0.5 * (lo + hi))
    return out if out.ndim else float(out)


def richardson_zaki_exponent(re_terminal):
    """Rowe's (1987) fit of the Richardson-Zaki exponent n(Re_t): 4.7 (Stokes) -> 2.34 (Newton)."""
    r = np.asarray(re_terminal, float) ** 0.75
    return (4.7 + 0.41 * r) / (1.0 + 0.175 * r)


def hindered_settling_velocity(v_terminal, eps, n):
    """Richardson-Zaki batch settling speed v_t eps^n (zero volume flux frame)."""
    return np.asarray(v_terminal, float) * np.asarray(eps, float) ** np.asarray(n, float)


def difelice_batch_settling_velocity(diameter, rho_p, eps, rho_f=WATER_DENSITY, mu=WATER_VISCOSITY, g=GRAVITY):
    """What model B with Di Felice predicts for batch settling: v_p = eps s(eps).

    Zero volume flux, eps u_f + (1 - eps) v_p = 0, makes the slip s = v_p - u_f = v_p / eps.
    """
    return np.asarray(eps, float) * terminal_velocity(diameter, rho_p, "difelice", eps, rho_f, mu, g)
