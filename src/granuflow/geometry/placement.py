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


def cluster_passing_bound(data: GranularData, liquid: np.ndarray, *, period: float, theta: float = 0.0,
                          max_sep_ratio: float = 1.1, bridge_fraction: float = 0.05) -> float:
    """Upper bound (m) on the smallest square aperture any granule of the state could pass.

    Granules are at most the clusters joined by active liquid bridges (the
    LIGGGHTS criterion, physics.bridge_active) across the periodic z face. A
    cluster fits in its axis-aligned bounding box, and a box passes a square
    aperture as wide as its middle side, so max over clusters of the middle
    side bounds every granule's sieve size. A cluster that wraps the periodic
    axis becomes an endless rod once the slab is tiled: no bound (inf), so no sieve is skipped.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    from granuflow import physics

    r = data.radius
    pos = data.x.copy()
    lo = pos.min(axis=0) - 1.0
    pos -= lo
    big = 10.0 * (pos.max() + 1.0)
    box = np.array([big, big, period])
    pos[:, 2] = np.mod(data.x[:, 2] - data.box[2, 0], period)
    pos[pos[:, 2] >= period, 2] = 0.0  # np.mod can return the period itself; cKDTree refuses it
    reach = 2 * r.max() + max((max_sep_ratio - 1.0) * 2 * r.max(), 0.0)
    tree = cKDTree(pos, boxsize=box)
    pairs = tree.query_pairs(reach, output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        d = pos[i] - pos[j]
        d[:, 2] -= period * np.round(d[:, 2] / period)
        gap = np.linalg.norm(d, axis=1) - r[i] - r[j]
        vb = physics.bridge_volume(r[i], r[j], liquid[i], liquid[j], bridge_fraction)
        keep = physics.bridge_active(gap, r[i], r[j], vb, np.radians(theta), max_sep_ratio)
        i, j = i[keep], j[keep]
    else:
        i = j = np.zeros(0, int)
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(data.n, data.n))
    _, label = connected_components(graph, directed=False)
    order = np.argsort(label, kind="stable")
    bounds = np.flatnonzero(np.diff(label[order])) + 1
    best = float(2 * r.max())
    for members in np.split(order, bounds):
        if len(members) == 1:
            continue
        rm = r[members]
        ext_x = (data.x[members, 0] + rm).max() - (data.x[members, 0] - rm).min()
        ext_y = (data.x[members, 1] + rm).max() - (data.x[members, 1] - rm).min()
        zc = np.sort(pos[members, 2])
        gaps = np.diff(np.concatenate([zc, [zc[0] + period]]))
        if gaps.max() < 2 * rm.max():  # wraps the periodic axis: an endless rod on the sieve
            return np.inf
        ext_z = period - gaps.max() + 2 * rm.max()
        best = max(best, float(np.sort([ext_x, ext_y, ext_z])[1]))
    return best
