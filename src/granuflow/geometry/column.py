"""Move a drum state into a still-water settling column, just below the water surface.

The column keeps the drum's axes: y is vertical (gravity -y in both), x is the
drum's horizontal axis and z its axis. The drum is a slab of thickness T,
periodic in z; the column is periodic in z too, with a depth of k whole slabs,
and the slab is repeated k times along z (copy c at z + c T), as the sieve
placement tiles it along its y axis: every granule that crossed the drum's
periodic face stays whole, joined to the next copy exactly as it was joined to
its own image in the drum, so nothing needs unwrapping, and repeating every
granule k times leaves the mass fractions (the GSD) unchanged.

Along x the drum had walls, the column has none: it is periodic in x as well,
a cell of a column much wider than the bed, so that no lateral no-slip wall
slows the granules next to it. The bed is centred in x with at least
``clearance`` between it and its own x image, so no bridge or contact joins a
granule to its image. Its top is put ``gap`` below the water surface y = H:
the whole bed starts in water (a particle outside every CFD cell feels no
fluid). Copy 0 keeps the drum's ids, copy c adds c * max(id); types,
diameters, densities (so masses) and relative positions are kept, velocities
and spins zeroed: the bed is put down at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granuflow.errors import ConfigError
from granuflow.io.datafile import GranularData


@dataclass(frozen=True)
class Column:
    """The column's extent: x in [0, width], y in [0, height] (water surface at the top), z in [0, depth]."""

    width: float
    height: float
    depth: float  # copies * slab
    copies: int  # drum slabs tiled along z

    @property
    def box(self) -> np.ndarray:
        return np.array([[0.0, self.width], [0.0, self.height], [0.0, self.depth]])


@dataclass(frozen=True)
class ColumnPlacement:
    data: GranularData
    liquid: np.ndarray  # per atom of data, same order
    column: Column
    bed_bottom: float  # lowest particle surface, m
    bed_top: float  # highest particle surface, m


def column(width: float, height: float, depth: float, slab: float) -> Column:
    """The column for a drum slab of thickness ``slab``: depth rounded up to whole slabs."""
    copies = max(1, math.ceil(depth / slab - 1e-9))
    return Column(width=width, height=height, depth=copies * slab, copies=copies)


def bed_extent(data: GranularData) -> tuple[float, float]:
    """(x extent, y extent) of the bed's particle surfaces, m."""
    r = data.radius
    return (float((data.x[:, 0] + r).max() - (data.x[:, 0] - r).min()),
            float((data.x[:, 1] + r).max() - (data.x[:, 1] - r).min()))


def fit_problems(data: GranularData, col: Column, *, clearance: float, gap: float, key: str = "settle") -> list[str]:
    """Why the bed does not fit the column (empty if it does): one message per key."""
    ext_x, ext_y = bed_extent(data)
    out = []
    if col.width < ext_x + clearance:
        out.append(f"{key}.width = {col.width:g} m: narrower than the bed ({ext_x:.4g} m wide) plus "
                   f"{key}.clearance ({clearance:g} m); allowed: >= {ext_x + clearance:.4g} m")
    if col.height < ext_y + gap:
        out.append(f"{key}.height = {col.height:g} m: the water level is below the top of the placed bed "
                   f"({ext_y:.4g} m tall, {key}.placement_gap {gap:g} m under the surface); allowed: "
                   f">= {ext_y + gap:.4g} m")
    return out


def drum_to_column(data: GranularData, liquid: np.ndarray, col: Column, *, period: float, clearance: float,
                   gap: float) -> ColumnPlacement:
    """The settle-scene state (box = col.box); ConfigError if the bed does not fit."""
    problems = fit_problems(data, col, clearance=clearance, gap=gap)
    if problems:
        raise ConfigError("\n".join(problems))
    r = data.radius
    ext_x, _ = bed_extent(data)
    x_new = data.x[:, 0] - (data.x[:, 0] - r).min() + 0.5 * (col.width - ext_x)  # centred in x
    y_new = data.x[:, 1] - (data.x[:, 1] + r).max() + col.height - gap  # top `gap` below the surface
    zd = np.mod(data.x[:, 2] - data.box[2, 0], period)  # wrapped drum z in [0, T)
    n, copies = data.n, col.copies
    id_step = int(data.ids.max())
    pos = np.concatenate([np.column_stack([x_new, y_new, zd + c * period]) for c in range(copies)])
    tile = lambda a: np.concatenate([a] * copies)  # noqa: E731
    out = GranularData(
        box=col.box, n_types=max(3, data.n_types),
        ids=np.concatenate([data.ids + c * id_step for c in range(copies)]),
        types=tile(data.types), diameter=tile(data.diameter), density=tile(data.density),
        x=pos, image=np.zeros((n * copies, 3), np.int64),
        v=np.zeros((n * copies, 3)), omega=np.zeros((n * copies, 3)), title="granuflow settle state",
    )
    return ColumnPlacement(out, tile(np.asarray(liquid, float)), col,
                           float((y_new - r).min()), float((y_new + r).max()))
