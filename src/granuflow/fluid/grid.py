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

#: Default cell: 1 mm, finer than a granule of a few fines; the kernels (coupling.KERNEL_DIAMETERS)
#: keep each particle averaged over ~3 of its diameters however fine the cells (docs/settling.md).
DEFAULT_CELL = 1e-3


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
    def _axis_weights(self, s: np.ndarray, axis: int, staggered: bool, half: np.ndarray | None):
        """1-D tent kernel: node indices and weights (n, m) of positions s along `axis`, half-width
        `half` [m] per particle (None: one cell, i.e. cloud-in-cell). Rows sum to 1."""
        n, h, lo = self.n[axis], self.h[axis], self.lo[axis]
        t = (s - lo) / h - (0.0 if staggered else 0.5)
        a = np.ones_like(t) if half is None else np.maximum(np.asarray(half, float) / h, 1.0)
        reach = int(np.ceil(a.max()))
        k = np.floor(t).astype(np.int64)[:, None] + np.arange(1 - reach, reach + 1)[None, :]
        w = np.maximum(0.0, 1.0 - np.abs(k - t[:, None]) / a[:, None])
        w /= w.sum(axis=1, keepdims=True)  # a sampled tent of non-integer width sums to ~a, not 1
        if self.periodic[axis]:
            k = np.mod(k, n)
        else:  # mirror at the walls: cell centres about the wall, faces about the wall face
            top = n if staggered else n - 1
            shift = 0 if staggered else 1
            k = np.where(k < 0, -k - shift, k)
            k = np.where(k > top, 2 * top - k + shift, k)
            k = np.clip(k, 0, top)  # a kernel wider than the column
        return k, w

    def weights(self, x: np.ndarray, comp: str, half: np.ndarray | None = None) -> sp.csr_matrix:
        """Sparse (particles x nodes) kernel weights of positions x (n, >=2) on field `comp`; rows
        sum to 1. `half`: the tent's half-width per particle [m], at least one cell (None: CIC)."""
        x = np.asarray(x, float)
        n = len(x)
        if half is None:
            groups = [(np.arange(n), None)]
        else:  # one block per kernel reach, so that fines do not carry the seeds' stencil
            half = np.broadcast_to(np.asarray(half, float), (n,))
            reach = np.ceil(np.maximum(half / self.h.min(), 1.0) - 1e-9).astype(np.int64)
            groups = [(idx, half[idx]) for idx in (np.flatnonzero(reach == r) for r in np.unique(reach))]
        ny_nodes = self.shape(comp)[1]
        rows, cols, vals = [], [], []
        for idx, hw in groups:
            kx, wx = self._axis_weights(x[idx, 0], 0, comp == "u", hw)
            ky, wy = self._axis_weights(x[idx, 1], 1, comp == "v", hw)
            rows.append(np.repeat(idx, kx.shape[1] * ky.shape[1]))
            cols.append((kx[:, :, None] * ny_nodes + ky[:, None, :]).ravel())
            vals.append((wx[:, :, None] * wy[:, None, :]).ravel())
        rows, cols, vals = (np.concatenate(a) for a in (rows, cols, vals))
        keep = vals > 0.0
        size = int(np.prod(self.shape(comp)))
        return sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(n, size))  # mirrored nodes add up

    def centres(self, comp: str = "c") -> tuple[np.ndarray, np.ndarray]:
        """Node coordinates (X, Y) of field `comp`, each of shape(comp)."""
        nx_, ny_ = self.shape(comp)
        xs = self.lo[0] + (np.arange(nx_) + (0.0 if comp == "u" else 0.5)) * self.h[0]
        ys = self.lo[1] + (np.arange(ny_) + (0.0 if comp == "v" else 0.5)) * self.h[1]
        return np.meshgrid(xs, ys, indexing="ij")
