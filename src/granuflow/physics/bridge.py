"""Liquid bridges exactly as LIGGGHTS 3.8.0's ``cohesion washino/capillary/viscous`` computes them.

Sources: Rabinovich et al., Langmuir 21 (2005) 10992, Eqs. 19, 20, A3 (separated) and A11
(touching), as coded in LIGGGHTS ``cohesion_model_washino_capillary_viscous.h``; Nase et al.,
Powder Technol. 116 (2001) 214, via Shi & McCarthy, Powder Technol. 184 (2008) Eqs. 40-41;
rupture distance: Lian, Thornton & Adams, J. Colloid Interface Sci. 161 (1993) 138, capped by
LIGGGHTS's neighbour cutoff ``maxSeparationDistanceRatio``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from granuflow.physics.contact import effective_radius, particle_volume

#: LIGGGHTS skips a bridge whose volume is below this (``volBond1000 < 1e-14``).
MIN_BRIDGE_VOLUME = 1e-17  # m^3
#: LIGGGHTS default share of the particles' liquid that forms a bridge.
DEFAULT_BRIDGE_VOLUME_FRACTION = 0.05
#: Numerical constants of LIGGGHTS's Nase implementation (8/15 truncated as coded).
_NASE_LOG_COEFF = 0.5333333
_NASE_CONST = 0.9588


def bridge_volume(ri, rj, li, lj, volume_fraction=DEFAULT_BRIDGE_VOLUME_FRACTION):
    """Vb = f (Vi Li + Vj Lj): the liquid a pair puts into its bridge [m^3]."""
    return volume_fraction * (particle_volume(ri) * np.asarray(li) + particle_volume(rj) * np.asarray(lj))


def effective_contact_angle(theta_i, theta_j):
    """LIGGGHTS 3.8.0 combines contact angles as 0.5 * theta_i * theta_j (radians).

    A product, not the mean its documentation states; identical at theta = 0.
    """
    return 0.5 * np.asarray(theta_i, float) * np.asarray(theta_j, float)


def rupture_distance(ri, rj, vb, theta, max_sep_ratio):
    """Largest surface gap at which a bridge exists [m].

    Lian et al.: (1 + theta/2) Vb^(1/3); LIGGGHTS only sees pairs closer than
    (maxSeparationDistanceRatio - 1)(ri + rj), so the smaller of the two governs.
    Formation distance equals rupture distance in this model.
    """
    lian = (1.0 + 0.5 * np.asarray(theta)) * np.cbrt(np.asarray(vb, float))
    cutoff = (max_sep_ratio - 1.0) * (np.asarray(ri, float) + np.asarray(rj, float))
    return np.minimum(lian, cutoff)


def bridge_active(gap, ri, rj, vb, theta, max_sep_ratio):
    """True where LIGGGHTS applies a bridge force (touching pairs included)."""
    gap = np.asarray(gap, float)
    return (gap < rupture_distance(ri, rj, vb, theta, max_sep_ratio)) & (np.asarray(vb) >= MIN_BRIDGE_VOLUME)


def capillary_force(gap, r_eff, vb, surface_tension, theta=0.0):
    """Signed normal capillary force along n = (xi - xj)/|xi - xj| [N]; negative = attractive.

    gap > 0: Rabinovich Eq. 19-20 with d_sp-sp from A3; gap <= 0 (touching):
    Rabinovich A11 with the LIGGGHTS overlap correction. Zero where Vb is below
    LIGGGHTS's threshold. Does not apply the rupture criterion (see bridge_active).
    """
    gap, r_eff, vb = np.broadcast_arrays(np.asarray(gap, float), np.asarray(r_eff, float), np.asarray(vb, float))
    theta = np.broadcast_to(np.asarray(theta, float), gap.shape)
    out = np.zeros(gap.shape)
    ok = vb >= MIN_BRIDGE_VOLUME
    sep = ok & (gap > 0)
    touch = ok & (gap <= 0)
    pref = 2.0 * np.pi * r_eff * surface_tension
    if np.any(touch):
        out[touch] = _capillary_touching(gap[touch], r_eff[touch], vb[touch], theta[touch], pref[touch])
    if np.any(sep):
        out[sep] = _capillary_separated(gap[sep], r_eff[sep], vb[sep], theta[sep], pref[sep])
    return out


def contact_capillary_force(ri, rj, surface_tension, theta):
    """2 pi rEff gamma cos(theta) [N]: the capillary force of a bridge at contact (Rabinovich A11 at
    zero overlap), the natural unit of bridge strength."""
    return 2.0 * np.pi * effective_radius(ri, rj) * surface_tension * np.cos(theta)


def _capillary_touching(g, r, v, t, pref):
    """Rabinovich A11 with LIGGGHTS's overlap correction (gap g <= 0); pref = 2 pi rEff gamma."""
    return -pref * np.cos(t) * (1.0 - g * np.sqrt(np.pi * r / (2.0 * v)))


def _capillary_separated(g, r, v, t, pref):
    """Rabinovich Eq. 19-20 with d_sp-sp from A3 (gap g > 0); pref = 2 pi rEff gamma.
    A scalar theta == 0 skips the second sine (sin(alpha + 0) is sin(alpha))."""
    k = -1.0 + np.sqrt(1.0 + 2.0 * v / (np.pi * r * g * g))
    d_spsp = 0.5 * g * k
    alpha = np.sqrt(g / r * k)
    s = np.sin(alpha)
    s_t = s if np.ndim(t) == 0 and t == 0 else np.sin(alpha + t)
    return -pref * (np.cos(t) / (1.0 + g / (2.0 * d_spsp)) + s * s_t)


def lubrication_ratio(gap, r_eff, min_sep_ratio):
    """max(minSep, gap/rEff): LIGGGHTS caps the lubrication singularity at minSep * rEff.

    Touching pairs use minSep itself. minSeparationDistanceRatio is a ratio to rEff.
    """
    gap = np.asarray(gap, float)
    ratio = np.maximum(min_sep_ratio, gap / np.asarray(r_eff, float))
    return np.where(gap <= 0, min_sep_ratio, ratio)


def nase_coefficients(gap, r_eff, viscosity, min_sep_ratio):
    """(c_n, c_t) [N s/m] of Nase's lubrication forces: F_visc,n = c_n vn with
    c_n = -6 pi mu rEff / max(minSep, gap/rEff), and F_visc,t = c_t v_t,rel with
    c_t = -6 pi mu rEff (8/15 ln(1/max(minSep, gap/rEff)) + 0.9588).

    vn = (vi - vj) . n, n = (xi - xj)/|xi - xj| (signed like capillary_force); v_t,rel is the
    tangential relative surface velocity vt - (ri omega_i + rj omega_j)/|d| x d.
    """
    ratio = lubrication_ratio(gap, r_eff, min_sep_ratio)
    stokes = -6.0 * np.pi * viscosity * np.asarray(r_eff)
    return stokes / ratio, stokes * (_NASE_LOG_COEFF * np.log(1.0 / ratio) + _NASE_CONST)


def bridge_forces(delta, ri, rj, li, lj, vi, vj, omega_i, omega_j, *,
                  surface_tension, viscosity, theta, min_sep_ratio, max_sep_ratio, volume_fraction):
    """Liquid-bridge force of each pair, as LIGGGHTS applies it to particle i.

    Returns a dict of arrays: gap, active, f_cap (signed normal), f_visc_n (signed
    normal), f_visc_t (magnitude), f_bridge = |F_cap + F_visc| (0 where inactive),
    and force (n, 3), the bridge force vector on i. The forces are evaluated by
    bridge_forces_columns (the same formulas as the functions above).
    """
    delta = np.asarray(delta, float).reshape(-1, 3)
    ri, rj = np.asarray(ri, float), np.asarray(rj, float)
    vb = bridge_volume(ri, rj, li, lj, volume_fraction)
    vr = np.asarray(vi, float) - np.asarray(vj, float)
    w = ri[:, None] * np.asarray(omega_i, float) + rj[:, None] * np.asarray(omega_j, float)
    f = bridge_forces_columns(delta.T, ri, rj, vb, vr.reshape(-1, 3).T, w.reshape(-1, 3).T,
                              surface_tension=surface_tension, viscosity=viscosity, theta=theta,
                              min_sep_ratio=min_sep_ratio, max_sep_ratio=max_sep_ratio, vectors=True)
    off = ~f["active"]
    for k in ("f_cap", "f_visc_n", "f_visc_t", "f_bridge"):
        f[k][off] = 0.0
    f["force"][off] = 0.0
    return f


def _norm2(x, y, z):
    """x^2 + y^2 + z^2, summed as numpy's einsum("ij,ij->i") sums a row of 3 (first + last, then middle)."""
    out = x * x
    out += z * z
    out += y * y
    return out


def bridge_forces_columns(delta, ri, rj, vb, vr, w, *, surface_tension, viscosity, theta,
                          min_sep_ratio, max_sep_ratio, vectors=False, active_only=False):
    """bridge_forces on components: delta = xi - xj, vr = vi - vj and w = ri omega_i + rj omega_j
    as sequences of 3 arrays (x, y, z), vb = bridge_volume. Every pair is evaluated (values of
    inactive pairs are meaningless); ``active_only`` returns only the active rows (``active``
    is still the mask over all rows), ``vectors`` adds ``force`` (n, 3). Same formulas as the functions above."""
    dx, dy, dz = delta
    dist = np.sqrt(_norm2(dx, dy, dz))
    gap = dist - ri - rj
    active = bridge_active(gap, ri, rj, vb, theta, max_sep_ratio)
    on = None
    if active_only and not active.all():
        on = np.flatnonzero(active)
        dx, dy, dz, dist, gap, ri, rj, vb = (q[on] for q in (dx, dy, dz, dist, gap, ri, rj, vb))
        vr, w = [q[on] for q in vr], [q[on] for q in w]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r_eff = effective_radius(ri, rj)
        pref = 2.0 * np.pi * r_eff * surface_tension
        th = np.asarray(theta, float)
        t = th if th.ndim == 0 else np.broadcast_to(th, active.shape)
        if on is not None and t.ndim:
            t = t[on]
        sep = gap > 0
        if sep.all():
            cap = _capillary_separated(gap, r_eff, vb, t, pref)
        else:
            cap = np.where(sep, _capillary_separated(gap, r_eff, vb, t, pref),
                           _capillary_touching(gap, r_eff, vb, t, pref))
        cap[vb < MIN_BRIDGE_VOLUME] = 0.0
        nx, ny, nz = dx / dist, dy / dist, dz / dist
        vrx, vry, vrz = vr
        vn = _norm_dot(vrx, vry, vrz, nx, ny, nz)
        c_n, coeff = nase_coefficients(gap, r_eff, viscosity, min_sep_ratio)
        visc_n = c_n * vn
        wx, wy, wz = w[0] / dist, w[1] / dist, w[2] / dist
        # vt = vr - vn n - w x delta, written out by components (as np.cross orders them)
        ftx = coeff * ((vrx - vn * nx) - (wy * dz - wz * dy))
        fty = coeff * ((vry - vn * ny) - (wz * dx - wx * dz))
        ftz = coeff * ((vrz - vn * nz) - (wx * dy - wy * dx))
        fn = cap + visc_n
        fvx, fvy, fvz = fn * nx + ftx, fn * ny + fty, fn * nz + ftz
        out = {"gap": gap, "f_cap": cap, "f_visc_n": visc_n,
               "f_visc_t": np.sqrt(_norm2(ftx, fty, ftz)), "f_bridge": np.sqrt(_norm2(fvx, fvy, fvz))}
    out["active"] = active
    if vectors:
        out["force"] = np.column_stack([fvx, fvy, fvz])
    return out


def _norm_dot(ax, ay, az, bx, by, bz):
    """a . b, summed in the order of _norm2."""
    out = ax * bx
    out += az * bz
    out += ay * by
    return out




# ---------------------------------------------------------------- the model's parameters
#: The study's liquid (Table 3): water-like binder on glass. The other parameters' defaults
#: are the config schema's (its `liquid` section), read there and nowhere else.
STUDY_LIQUID = {"surface_tension": 0.073, "viscosity": 1.0e-3, "contact_angle": 0.0}


@dataclass(frozen=True)
class BridgeModel:
    """Parameters of LIGGGHTS's ``cohesion washino/capillary/viscous``, named, unit-ed and bounded
    exactly as the config's ``liquid`` section (validated against that schema section).

    surface_tension [N/m], viscosity [Pa s], contact_angle [degrees], min_separation_ratio
    (lubrication cap gap/rEff), max_separation_ratio (LIGGGHTS neighbour cutoff as a multiple
    of ri + rj), bridge_volume_fraction (share of the pair's liquid in a bridge).
    """

    surface_tension: float
    viscosity: float
    contact_angle: float
    min_separation_ratio: float
    max_separation_ratio: float
    bridge_volume_fraction: float

    def __post_init__(self):
        from granuflow.config import check_section  # the schema owns the bounds

        check_section("liquid", self.as_dict(), source="bridge model")

    @classmethod
    def from_config(cls, liquid: dict) -> "BridgeModel":
        """From a validated config's ``liquid`` section (or a manifest's record of it)."""
        return cls(**{f.name: float(liquid[f.name]) for f in fields(cls)})

    @classmethod
    def study(cls, **overrides) -> "BridgeModel":
        """The study's model: Table 3's liquid, the schema's defaults for the rest."""
        from granuflow.config import section_defaults

        return cls.from_config({**section_defaults("liquid"), **STUDY_LIQUID, **overrides})

    @property
    def theta(self) -> float:
        """The contact angle LIGGGHTS 3.8.0 uses for a pair of equal angles (radians)."""
        t = math.radians(self.contact_angle)
        return float(effective_contact_angle(t, t))

    def force_parameters(self) -> dict:
        """Keyword arguments of bridge_forces / bridge_forces_columns."""
        return {"surface_tension": self.surface_tension, "viscosity": self.viscosity, "theta": self.theta,
                "min_sep_ratio": self.min_separation_ratio, "max_sep_ratio": self.max_separation_ratio}

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}
