"""The coarse fluid grid of the settling column and its particle <-> grid kernels.

Quasi-2D MAC grid: x horizontal, y vertical (gravity -y, as in the drum), z the drum's periodic
slab with **one cell across it**. The slab (5 mm) is thinner than a valid averaging cell for the
seeds (~3 largest diameters, 6 mm), so a z split would put cells of < 2 seed diameters there;
tiling the slab along z instead would multiply every granule and impose its own periodic
images on the flow. One z cell averages over the whole periodic period, which is exactly the
volume a z-uniform flow (the only one a 5 mm periodic slab can carry at this resolution)
sees. Cells are h_x x h_y x T with h ~ `cell` (default 6 mm) in x and y.

Staggering: pressure, void fraction and w (the z velocity, z-uniform) at cell centres; u on
x-faces, v on y-faces. An axis is either periodic (n faces) or bounded by no-slip walls
(n + 1 faces, the two wall faces held at zero).

Kernel: cloud-in-cell (bilinear in x-y, one cell in z) on each staggered set of nodes. The
same weights spread a particle's volume or impulse and interpolate the fluid back to it, so
particle -> fluid -> particle is symmetric and the momentum exchange is exact. Near a wall the
part of a cell-centred weight that falls outside is folded back into the wall cell, so the
particle volume is conserved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from granuflow.errors import ConfigError

#: Default cell size: ~3 seed diameters (2 mm seeds).
DEFAULT_CELL = 6e-3


@dataclass(frozen=True)
class Grid:
    """Column [lo, hi] in x and y, slab [zlo, zhi] (always periodic, one cell)."""

    lo: tuple[float, float]
    hi: tuple[float, float]
    zlo: float
    zhi: float
    n: tuple[int, int]
    periodic: tuple[bool, bool] = (False, False)

    @classmethod
    def column(cls, lo, hi, zlo, zhi, cell: float = DEFAULT_CELL, periodic=(False, False)) -> "Grid":
        """The grid whose cells are closest to `cell` in x and y (at least 1 per axis)."""
        if cell <= 0:
            raise ConfigError(f"fluid cell size must be > 0, got {cell}")
        if zhi <= zlo or any(h <= l for l, h in zip(lo, hi)):
            raise ConfigError(f"fluid grid box is empty: x,y {lo}..{hi}, z {zlo}..{zhi}")
        n = tuple(max(1, int(round((h - l) / cell))) for l, h in zip(lo, hi))
        return cls(tuple(map(float, lo)), tuple(map(float, hi)), float(zlo), float(zhi), n, tuple(periodic))

    @property
    def h(self) -> np.ndarray:
        return (np.array(self.hi) - np.array(self.lo)) / np.array(self.n)

    @property
    def thickness(self) -> float:
        return self.zhi - self.zlo

    @property
    def cell_volume(self) -> float:
        return float(self.h[0] * self.h[1] * self.thickness)

    @property
    def ncells(self) -> int:
        return self.n[0] * self.n[1]

    def nfaces(self, axis: int) -> int:
        """Nodes of velocity component `axis` (0 u, 1 v, 2 w) along its own axis."""
        if axis == 2:
            return self.n[0] * self.n[1]
        m = self.n[axis] + (0 if self.periodic[axis] else 1)
        return m * self.n[1 - axis]

    def shape(self, comp: str) -> tuple[int, int]:
        """Array shape of a field: 'c' cell-centred (p, eps, w), 'u' x-faces, 'v' y-faces."""
        nx, ny = self.n
        if comp == "u":
            return (nx + (0 if self.periodic[0] else 1), ny)
        if comp == "v":
            return (nx, ny + (0 if self.periodic[1] else 1))
        return (nx, ny)

    def wall_mask(self, comp: str) -> np.ndarray:
        """True on the wall faces (held at zero) of a face field."""
        mask = np.zeros(self.shape(comp), bool)
        if comp == "u" and not self.periodic[0]:
            mask[0, :] = mask[-1, :] = True
        if comp == "v" and not self.periodic[1]:
            mask[:, 0] = mask[:, -1] = True
        return mask

    # ------------------------------------------------------------------ kernels
    def _axis_weights(self, s: np.ndarray, axis: int, staggered: bool):
        """1-D CIC: node indices (k0, k1) and weights (w0, w1) of positions s along `axis`."""
        n, h, lo = self.n[axis], self.h[axis], self.lo[axis]
        t = (s - lo) / h - (0.0 if staggered else 0.5)
        k0 = np.floor(t).astype(np.int64)
        f = t - k0
        k1 = k0 + 1
        if self.periodic[axis]:
            k0, k1 = np.mod(k0, n), np.mod(k1, n)
        else:
            top = n if staggered else n - 1  # faces 0..n, centres 0..n-1
            k0, k1 = np.clip(k0, 0, top), np.clip(k1, 0, top)
        return k0, k1, 1.0 - f, f

    def weights(self, x: np.ndarray, comp: str) -> sp.csr_matrix:
        """Sparse (particles x nodes) CIC weights of positions x (n, >=2) on field `comp`; rows sum to 1."""
        x = np.asarray(x, float)
        ix0, ix1, wx0, wx1 = self._axis_weights(x[:, 0], 0, comp == "u")
        iy0, iy1, wy0, wy1 = self._axis_weights(x[:, 1], 1, comp == "v")
        ny_nodes = self.shape(comp)[1]
        rows = np.repeat(np.arange(len(x)), 4)
        cols = np.stack([ix0 * ny_nodes + iy0, ix0 * ny_nodes + iy1, ix1 * ny_nodes + iy0,
                         ix1 * ny_nodes + iy1], axis=1).ravel()
        vals = np.stack([wx0 * wy0, wx0 * wy1, wx1 * wy0, wx1 * wy1], axis=1).ravel()
        size = int(np.prod(self.shape(comp)))
        return sp.csr_matrix((vals, (rows, cols)), shape=(len(x), size))  # duplicates (clipped) add up

    def centres(self, comp: str = "c") -> tuple[np.ndarray, np.ndarray]:
        """Node coordinates (X, Y) of field `comp`, each of shape(comp)."""
        nx_, ny_ = self.shape(comp)
        xs = self.lo[0] + (np.arange(nx_) + (0.0 if comp == "u" else 0.5)) * self.h[0]
        ys = self.lo[1] + (np.arange(ny_) + (0.0 if comp == "v" else 0.5)) * self.h[1]
        return np.meshgrid(xs, ys, indexing="ij")
