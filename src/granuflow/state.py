"""A snapshot of the particles (numpy arrays, SI units) and its simulation box."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from granuflow import physics
from granuflow.errors import DumpError


@dataclass(frozen=True)
class Box:
    """Axis-aligned box [lo, hi] per axis, with a periodic flag per axis (LIGGGHTS ``boundary``)."""

    lo: np.ndarray
    hi: np.ndarray
    periodic: tuple[bool, bool, bool] = (False, False, False)

    def __post_init__(self):
        object.__setattr__(self, "lo", np.asarray(self.lo, float).reshape(3))
        object.__setattr__(self, "hi", np.asarray(self.hi, float).reshape(3))
        object.__setattr__(self, "periodic", tuple(bool(p) for p in self.periodic))

    @property
    def length(self) -> np.ndarray:
        return self.hi - self.lo

    @property
    def periodic_mask(self) -> np.ndarray:
        return np.array(self.periodic, bool)

    def minimum_image(self, delta: np.ndarray) -> np.ndarray:
        """delta (n, 3) shifted by whole box lengths along periodic axes to its shortest image."""
        delta = np.array(delta, float, copy=True)
        for axis in np.flatnonzero(self.periodic_mask):
            length = self.length[axis]
            delta[..., axis] -= length * np.round(delta[..., axis] / length)
        return delta

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """Positions folded into [lo, hi) along periodic axes (LIGGGHTS may print atoms slightly outside)."""
        x = np.array(x, float, copy=True)
        for axis in np.flatnonzero(self.periodic_mask):
            x[..., axis] = self.lo[axis] + np.mod(x[..., axis] - self.lo[axis], self.length[axis])
        return x


#: Per-particle fields a ParticleState carries, with their width.
STATE_FIELDS = {"id": 1, "type": 1, "radius": 1, "mass": 1, "x": 3, "v": 3, "omega": 3, "liquid": 1}


@dataclass
class ParticleState:
    """One frame of particles. Arrays are aligned by row; ``id`` is LIGGGHTS's atom id.

    Units: radius, x in m; mass in kg; v in m/s; omega in rad/s; liquid is the
    surface liquid content as a volume fraction of the particle (0.12 = 12 %).
    """

    id: np.ndarray
    type: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    liquid: np.ndarray
    box: Box
    timestep: int = 0
    _index: dict | None = field(default=None, repr=False)

    def __post_init__(self):
        n = len(self.id)
        for name, width in STATE_FIELDS.items():
            arr = np.asarray(getattr(self, name))
            shape = (n,) if width == 1 else (n, width)
            if arr.shape != shape:
                raise ValueError(f"ParticleState.{name} has shape {arr.shape}, expected {shape}")
        ids = np.sort(self.id)  # not np.unique: numpy 2's hash-based unique is ~50x slower here
        if n and np.any(ids[1:] == ids[:-1]):
            dup = np.unique(ids[1:][ids[1:] == ids[:-1]])[:5]
            raise DumpError(f"duplicate atom ids {dup.tolist()} in frame at step {self.timestep}")

    def __len__(self) -> int:
        return len(self.id)

    def rows_of(self, ids: np.ndarray) -> np.ndarray:
        """Row index of each atom id; raises DumpError for ids not in this frame."""
        ids = np.asarray(ids, np.int64)
        own = np.asarray(self.id, np.int64)
        top = int(own.max(initial=0))
        if len(own) and int(own.min()) >= 0 and top <= 4 * len(own) + 1024:
            # ids 1..N (LIGGGHTS): a table id -> row, one gather (binary search is ~30x slower)
            table = np.full(top + 2, -1, np.int64)
            table[own] = np.arange(len(own))
            rows = table.take(np.clip(ids, -1, top + 1))
            found = rows >= 0
            if found.all():
                return rows
        else:
            order = np.argsort(own, kind="stable")
            sorted_ids = own[order]
            pos = np.clip(np.searchsorted(sorted_ids, ids), 0, max(len(sorted_ids) - 1, 0))
            found = sorted_ids[pos] == ids if len(sorted_ids) else np.zeros(ids.shape, bool)
            if found.all():
                return order[pos]
        missing = np.unique(ids[~found])[:5]
        raise DumpError(f"pair ids {missing.tolist()} are not in the atom frame at step {self.timestep}")

    def volume(self) -> np.ndarray:
        return physics.particle_volume(self.radius)

    def take(self, rows: np.ndarray) -> "ParticleState":
        """A new state holding only ``rows`` (same box)."""
        return ParticleState(**{k: getattr(self, k)[rows] for k in STATE_FIELDS}, box=self.box,
                             timestep=self.timestep)
