"""Move a drum state onto the top sieve: drum (x, y, z) -> sieve (x, z, y), tiled k times.

The drum is periodic in z with period T, the sieve stack must be periodic in x
and y with a whole number of pitches of every sieve, and apertures reach 8 mm
> T. So the drum's periodic axis becomes the sieve's y axis, and the slab is
repeated k times along it (copy c at y + c T), giving a y period k T: every
granule that crossed the drum's periodic face is still whole, joined to the
next copy exactly as it was joined to its own image in the drum, so nothing
needs unwrapping. Drum y (up, against gravity -y) becomes sieve z (gravity -z);
drum x stays x, in a cell Lx = m (k T) wide enough that no granule meets its
own x image. Copy 0 keeps the drum's ids; copy c adds c * max(id). Types,
diameters and densities (so masses) are kept, velocities and spins zeroed,
relative positions kept up to the common translation. Repeating the slab k
times repeats every granule k times: mass fractions, hence the GSD, are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granuflow.io.datafile import GranularData


@dataclass(frozen=True)
class Placement:
    data: GranularData
    liquid: np.ndarray  # per atom of data, same order
    copies: int
    lx: float
    ly: float
    bed_top: float  # highest particle surface, m
    offset: tuple[float, float]


def cell_x(data: GranularData, ly: float, clearance: float) -> float:
    """Smallest whole multiple of ly that holds the bed's x extent plus clearance."""
    ext = (data.x[:, 0] + data.radius).max() - (data.x[:, 0] - data.radius).min()
    return max(1, int(np.ceil((ext + clearance) / ly - 1e-9))) * ly


def drum_to_sieve(data: GranularData, liquid: np.ndarray, *, period: float, copies: int, lx: float,
                  z_plate: float, gap: float, offset: tuple[float, float] = (0.0, 0.0),
                  zlo: float, zhi: float) -> Placement:
    """The sieve-scene state (box x [0, lx], y [0, copies*period], z [zlo, zhi])."""
    ly = copies * period
    r = data.radius
    # wrapped drum z in [0, T): the data file's positions are already wrapped; guard rounding
    zd = np.mod(data.x[:, 2] - data.box[2, 0], period)
    x0 = data.x[:, 0] - (data.x[:, 0] - r).min()
    x_extent = (x0 + r).max()
    x_new = x0 + 0.5 * (lx - x_extent)  # centred in the cell: clearance on both sides
    z_new = data.x[:, 1] - (data.x[:, 1] - r).min() + z_plate + gap
    n = data.n
    id_step = int(data.ids.max())
    blocks = []
    for c in range(copies):
        y_new = zd + c * period
        pos = np.column_stack([x_new, y_new, z_new])
        pos[:, 0] = np.mod(pos[:, 0] + offset[0], lx)
        pos[:, 1] = np.mod(pos[:, 1] + offset[1], ly)
        blocks.append(pos)
    tile = lambda a: np.concatenate([a] * copies)  # noqa: E731
    out = GranularData(
        box=np.array([[0.0, lx], [0.0, ly], [zlo, zhi]]),
        n_types=max(3, data.n_types),
        ids=np.concatenate([data.ids + c * id_step for c in range(copies)]),
        types=tile(data.types), diameter=tile(data.diameter), density=tile(data.density),
        x=np.concatenate(blocks), image=np.zeros((n * copies, 3), np.int64),
        v=np.zeros((n * copies, 3)), omega=np.zeros((n * copies, 3)), title="granuflow sieve state",
    )
    return Placement(out, tile(np.asarray(liquid, float)), copies, lx, ly,
                     float((z_new + r).max()), (float(offset[0]), float(offset[1])))
