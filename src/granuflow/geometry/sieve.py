"""Square-aperture test-sieve plates and a pan as triangle meshes (zero-thickness plates).

Geometry of one plate in a periodic cell Lx x Ly: pitch p = Ly / n (the same in x,
because Lx is a whole multiple of Ly), a wire band of width w = p - a along the
cell's low edge of every pitch, aperture a after it. Putting the wire at
[i p, i p + w] (not centred on i p) means no wire is split by a periodic face:
the band at x = Lx is the image of the band at x = 0.

The wire width is the ISO 3310-1 nominal value for the aperture (log-log
interpolated between table entries), then adjusted so that n pitches fill the
cell exactly; the aperture is kept exact. Rectangles are split into triangles
no thinner than 2:1 (min angle 26.6 deg), subdividing long wire segments
only along edges that border a hole, so there are no T-junctions.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import meshio
import numpy as np

from granuflow.errors import ConfigError
from granuflow.geometry import quality

#: ISO 3310-1:2016 nominal wire diameter (mm) for square-mesh test sieves, by aperture (mm).
ISO3310_WIRE_MM = {0.5: 0.315, 1.0: 0.56, 1.4: 0.71, 2.0: 1.0, 2.8: 1.12, 4.0: 1.4, 5.6: 1.6, 8.0: 2.0}
MAX_ASPECT = 2.0


@dataclass(frozen=True)
class Plate:
    """One sieve plate (aperture > 0) or the pan (aperture == 0); lengths in m."""

    aperture: float
    wire: float
    nominal_wire: float
    n_pitch_x: int
    n_pitch_y: int
    z: float

    @property
    def name(self) -> str:
        return "pan" if self.aperture == 0 else f"sieve_{self.aperture * 1e3:.2f}mm".replace(".", "p")

    @property
    def open_area(self) -> float:
        return 0.0 if self.aperture == 0 else (self.aperture / (self.aperture + self.wire)) ** 2

    def as_dict(self) -> dict:
        return {**asdict(self), "name": self.name, "open_area": self.open_area}


def nominal_wire(aperture: float) -> float:
    """ISO 3310-1 nominal wire width (m) for an aperture (m), log-log interpolated/extrapolated."""
    a = np.array(sorted(ISO3310_WIRE_MM)) * 1e-3
    w = np.array([ISO3310_WIRE_MM[k] for k in sorted(ISO3310_WIRE_MM)]) * 1e-3
    la, lw = np.log(a), np.log(w)
    x = math.log(aperture)
    if x < la[0]:
        slope = (lw[1] - lw[0]) / (la[1] - la[0])
        return float(math.exp(lw[0] + slope * (x - la[0])))
    if x > la[-1]:
        slope = (lw[-1] - lw[-2]) / (la[-1] - la[-2])
        return float(math.exp(lw[-1] + slope * (x - la[-1])))
    return float(math.exp(np.interp(x, la, lw)))


def pitch_count(aperture: float, length: float, tolerance: float) -> tuple[int, float]:
    """(n, wire) with n pitches filling ``length`` and the wire closest to nominal (log ratio).

    Raises ConfigError if no n keeps |wire/nominal - 1| <= tolerance.
    """
    w0 = nominal_wire(aperture)
    guess = max(1, round(length / (aperture + w0)))
    candidates = [n for n in (guess - 1, guess, guess + 1) if n >= 1 and length / n > aperture]
    if not candidates:
        raise ConfigError(f"sieve cell {length * 1e3:.2f} mm is smaller than the {aperture * 1e3:.2f} mm "
                          "aperture plus a wire; the cell is a whole number of drum.thickness (y) or follows "
                          "sieve.x_clearance (x): raise sieve.wire_tolerance or sieve.x_clearance")
    n = min(candidates, key=lambda k: abs(math.log((length / k - aperture) / w0)))
    wire = length / n - aperture
    if abs(wire / w0 - 1.0) > tolerance:
        raise ConfigError(f"no whole number of pitches of the {aperture * 1e3:.3f} mm sieve fits "
                          f"{length * 1e3:.2f} mm with a wire within {tolerance:.0%} of {w0 * 1e3:.3f} mm "
                          f"(best {wire * 1e3:.3f} mm); raise sieve.wire_tolerance (or change drum.thickness, which sets "
                          "the cell)")
    return n, wire


def cell_periods(apertures, period: float, tolerance: float, max_periods: int = 20) -> int:
    """Smallest k so that every sieve has a whole number of pitches in k * period."""
    for k in range(1, max_periods + 1):
        try:
            for a in apertures:
                pitch_count(a, k * period, tolerance)
        except ConfigError:
            continue
        return k
    raise ConfigError(f"no sieve cell up to {max_periods} x {period * 1e3:g} mm fits every aperture; "
                      "raise sieve.wire_tolerance")


def layout(apertures, lx: float, ly: float, z_top: float, *, spacing: float,
           tolerance: float = 0.4) -> list[Plate]:
    """Plates from the top (largest aperture) down to the pan, ``spacing`` apart; z of the top plate given."""
    aps = sorted((float(a) for a in apertures), reverse=True)
    if any(a <= 0 for a in aps) or len(set(aps)) != len(aps):
        raise ConfigError(f"sieve.apertures must be distinct and > 0, got {aps}")
    ratio = lx / ly
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ConfigError(f"sieve cell x length {lx} m must be a whole multiple of the y length {ly} m")
    plates = []
    for i, a in enumerate(aps):
        n, w = pitch_count(a, ly, tolerance)
        plates.append(Plate(a, w, nominal_wire(a), n * round(ratio), n, z_top - i * spacing))
    plates.append(Plate(0.0, 0.0, 0.0, 0, 0, z_top - len(aps) * spacing))
    return plates


# ------------------------------------------------------------------ triangulation
def _breaks(n: int, pitch: float, wire: float, aperture: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Node coordinates along one axis and, per interval, True where it is wire."""
    m = max(1, math.ceil(aperture / (MAX_ASPECT * wire) - 1e-9))
    xs, is_wire = [], []
    for i in range(n):
        x0 = i * pitch
        xs.append(x0)
        is_wire.append(True)
        for k in range(m):
            xs.append(x0 + wire + k * aperture / m)
            is_wire.append(False)
    xs.append(length)
    return np.array(xs), np.array(is_wire)


def _grid_mesh(xs, ys, keep, z) -> tuple[np.ndarray, np.ndarray]:
    """Triangles for the kept rectangles of the grid xs x ys (keep[i, j] for interval i, j)."""
    ii, jj = np.nonzero(keep)
    nx1 = len(xs)
    corners = np.stack([ii + jj * nx1, ii + 1 + jj * nx1, ii + 1 + (jj + 1) * nx1, ii + (jj + 1) * nx1], axis=1)
    tris = np.concatenate([corners[:, [0, 1, 2]], corners[:, [0, 2, 3]]])  # counter-clockwise: normal +z
    used, inverse = np.unique(tris, return_inverse=True)
    gx, gy = used % nx1, used // nx1
    points = np.stack([xs[gx], ys[gy], np.full(len(used), z)], axis=1)
    return points, inverse.reshape(tris.shape)


def plate_mesh(plate: Plate, lx: float, ly: float) -> meshio.Mesh:
    """The plate as a meshio triangle mesh, quality-checked."""
    if plate.aperture == 0:
        n = max(1, round(ly / 5e-3))  # ~5 mm squares: fine enough for neighbour lists
        xs = np.linspace(0.0, lx, round(lx / ly) * n + 1)
        ys = np.linspace(0.0, ly, n + 1)
        keep = np.ones((len(xs) - 1, len(ys) - 1), bool)
    else:
        pitch = ly / plate.n_pitch_y
        xs, wx = _breaks(plate.n_pitch_x, pitch, plate.wire, plate.aperture, lx)
        ys, wy = _breaks(plate.n_pitch_y, pitch, plate.wire, plate.aperture, ly)
        keep = wx[:, None] | wy[None, :]  # hole where neither axis is wire
    points, tris = _grid_mesh(xs, ys, keep, plate.z)
    quality.check(points, tris, plate.name, precision=min(1e-7, plate.wire / 100 if plate.wire else 1e-7))
    return meshio.Mesh(points, [("triangle", tris)])




def open_fraction(mesh: meshio.Mesh, lx: float, ly: float) -> float:
    """1 - solid area / cell area, from the mesh itself (a check on the generator)."""
    p = mesh.points[mesh.cells_dict["triangle"]]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    return 1.0 - area / (lx * ly)
