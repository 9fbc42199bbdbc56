"""Context pieces shared by the scenes: materials, liquid model, box, seeds, wall mesh."""

from __future__ import annotations

import hashlib
import math

from granuflow import physics
from granuflow.config import Study
from granuflow.geometry.drum import drum_wall, profile_of
from granuflow.physics.bridge import BridgeModel

#: LIGGGHTS atom types. Type 1 must exist and types start at 1.
FINES, SEEDS, WALL = 1, 2, 3


def fmt(x: float) -> str:
    """Full-precision number for a deck (repr round-trips a float exactly)."""
    return repr(float(x))


def _is_prime(n: int) -> bool:
    return n > 1 and all(n % k for k in range(2, int(math.isqrt(n)) + 1))


def engine_seed(seed: int, purpose: str) -> int:
    """A prime > 10000 (what LIGGGHTS's random generators require), derived from the config seed."""
    h = int.from_bytes(hashlib.sha256(f"{seed}:{purpose}".encode()).digest()[:4], "big")
    n = 10007 + h % 10_000_000
    while not _is_prime(n):
        n += 1
    return n


def materials(study: Study, ntypes: int = 3, wall: dict | None = None) -> dict:
    """property/global values, one per type or type pair. Particles and walls share Table 3's material;
    ``wall`` ({"friction": .., "rolling_friction": ..}, None values ignored) overrides the pairs with
    the wall type."""
    m = study["material"]
    per = lambda v: " ".join([fmt(v)] * ntypes)  # noqa: E731
    unknown = set(wall or {}) - {"friction", "rolling_friction"}
    if unknown:
        raise ValueError(f"materials(wall=...): unknown coefficient(s) {sorted(unknown)}")

    def per_pair(key):
        w = (wall or {}).get(key)
        values = [m[key] if w is None or WALL not in (i, j) else w
                  for i in range(1, ntypes + 1) for j in range(1, ntypes + 1)]
        return " ".join(map(fmt, values))

    return {
        "ntypes": ntypes,
        "youngs": per(m["youngs_modulus"]),
        "poisson": per(m["poisson_ratio"]),
        "restitution": per_pair("restitution"),
        "friction": per_pair("friction"),
        "rolling": per_pair("rolling_friction"),
    }


def drum_wall_contact(study: Study) -> dict:
    """The drum wall's own contact coefficients (drum.wall_*; None: the material's)."""
    d = study["drum"]
    return {"friction": d.get("wall_friction"), "rolling_friction": d.get("wall_rolling_friction")}


def liquid_model(model: BridgeModel, ntypes: int = 3) -> dict:
    """The deck's bridge-model globals, rendered from the model the manifest records."""
    return {
        "surface_tension": fmt(model.surface_tension),
        "viscosity": fmt(model.viscosity),
        "contact_angle": " ".join([fmt(model.contact_angle)] * ntypes),  # degrees in LIGGGHTS
        "min_sep": fmt(model.min_separation_ratio),
        "max_sep": fmt(model.max_separation_ratio),
        "lb_volume_fraction": fmt(model.bridge_volume_fraction),
        # LIGGGHTS's default is built in; only a different value needs modifyLbVolume.
        "modify_lb_volume": model.bridge_volume_fraction != physics.DEFAULT_BRIDGE_VOLUME_FRACTION,
    }


def simulation(study: Study) -> dict:
    s = study["simulation"]
    return {
        "timestep": fmt(s["timestep"]),
        "gravity": fmt(physics.GRAVITY),
        "skin": fmt(s["skin"]),
        "thermo_interval": s["thermo_interval"],
        "max_rayleigh_fraction": fmt(s["max_rayleigh_fraction"]),
        "max_hertz_fraction": fmt(s["max_hertz_fraction"]),
        "restart_interval": s["restart_interval"],
    }


def drum_box(study: Study) -> dict:
    """Box around the drum: fixed in x, y (a margin beyond the wall), periodic z = [0, T]."""
    r = study.radius * 1.02
    return {"xlo": fmt(-r), "xhi": fmt(r), "ylo": fmt(-r), "yhi": fmt(r), "zlo": fmt(0.0),
            "zhi": fmt(study["drum"]["thickness"])}


def add_drum_mesh(study: Study, deck) -> str:
    d = study["drum"]
    return deck.add_mesh("drum", drum_wall(profile_of(d), 0.0, d["thickness"]))


def species(study: Study) -> dict:
    p = study["particles"]
    return {
        "r_fines": fmt(p["fines"]["diameter"] / 2), "rho_fines": fmt(p["fines"]["density"]),
        "r_seeds": fmt(p["seeds"]["diameter"] / 2), "rho_seeds": fmt(p["seeds"]["density"]),
    }


def speed_limit(study: Study, rotating: bool = True) -> float:
    """Particle speed that signals an unstable run: far above the wall speed or a free fall across the drum."""
    wall = study.omega * study.radius if rotating else 0.0
    fall = math.sqrt(2 * physics.GRAVITY * study["drum"]["diameter"])
    return 20.0 * max(wall, fall)
