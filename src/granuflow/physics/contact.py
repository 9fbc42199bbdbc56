"""Contact mechanics of spheres: Hertz-Mindlin (study Eqs. 8-9) and the Rayleigh time.

Sources: Thornton & Randall (1988) for the Rayleigh time, in the form of LIGGGHTS's
``fix check/timestep/gran``; LIGGGHTS ``normal_model_hertz``; Johnson (1985) for the contact time.
"""

from __future__ import annotations

import numpy as np


def shear_modulus(youngs_modulus, poisson_ratio):
    """G = Y / (2 (1 + nu))."""
    return np.asarray(youngs_modulus) / (2.0 * (1.0 + np.asarray(poisson_ratio)))


def rayleigh_time(radius, density, youngs_modulus, poisson_ratio):
    """Rayleigh wave time T_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766) [s]."""
    g = shear_modulus(youngs_modulus, poisson_ratio)
    nu = np.asarray(poisson_ratio)
    return np.pi * np.asarray(radius) * np.sqrt(np.asarray(density) / g) / (0.1631 * nu + 0.8766)


def effective_radius(ri, rj):
    """r* = ri rj / (ri + rj); LIGGGHTS's rEff (the study's Eq. 12 writes twice this)."""
    ri, rj = np.asarray(ri, float), np.asarray(rj, float)
    return ri * rj / (ri + rj)


def effective_youngs_modulus(y_i, nu_i, y_j=None, nu_j=None):
    """Y* = 1 / ((1 - nu_i^2)/Y_i + (1 - nu_j^2)/Y_j)."""
    y_j = y_i if y_j is None else y_j
    nu_j = nu_i if nu_j is None else nu_j
    return 1.0 / ((1.0 - np.square(nu_i)) / y_i + (1.0 - np.square(nu_j)) / y_j)


def hertz_contact_time(r_eff, m_eff, y_eff, impact_speed):
    """Hertz elastic contact duration 2.87 (m*^2 / (r* Y*^2 v))^(1/5) [s] (Johnson 1985)."""
    return 2.868 * (np.square(m_eff) / (r_eff * np.square(y_eff) * np.asarray(impact_speed))) ** 0.2


def particle_volume(radius):
    return 4.0 / 3.0 * np.pi * np.asarray(radius, float) ** 3
