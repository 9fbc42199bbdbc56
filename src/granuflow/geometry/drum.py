"""The drum wall: an open cylinder of triangles, normals pointing at the axis."""

from __future__ import annotations

import math
from pathlib import Path

import meshio
import numpy as np


def facet_count(radius: float, chord_tolerance: float) -> int:
    """Smallest number of facets whose sagitta R (1 - cos(pi/n)) stays within the tolerance."""
    n = math.ceil(math.pi / math.acos(1.0 - min(chord_tolerance / radius, 1.0)))
    return max(n, 12)


def wall_profile(radius: float, chord_tolerance: float, lifters: int = 0, lifter_height: float = 0.0,
                 lifter_width: float = 0.0) -> np.ndarray:
    """The wall's cross-section: a closed polygon (n, 2), counter-clockwise, first point not repeated.

    A circle within the chord tolerance; with ``lifters``, that many rectangular bars (radial height,
    width across) evenly spaced from angle 0, their sides parallel to their centre line. Each arc
    between two bars is split evenly, so no facet is longer than the tolerance allows or a sliver."""
    n = facet_count(radius, chord_tolerance)
    if not lifters:
        phi = 2.0 * math.pi * np.arange(n) / n
        return np.column_stack([radius * np.cos(phi), radius * np.sin(phi)])
    half = bar_half_angle(radius, lifter_width)
    step = 2.0 * math.pi / n
    points = []
    for k in range(lifters):
        centre = 2.0 * math.pi * k / lifters
        inward = -lifter_height * np.array([math.cos(centre), math.sin(centre)])
        a, b = (radius * np.array([math.cos(centre + s), math.sin(centre + s)]) for s in (-half, half))
        points += [a, a + inward, b + inward, b]
        gap = 2.0 * math.pi / lifters - 2 * half  # arc to the next bar
        m = max(1, math.ceil(gap / step))
        phi = centre + half + gap * np.arange(1, m) / m
        points += list(np.column_stack([radius * np.cos(phi), radius * np.sin(phi)]))
    return np.array(points)


def bar_half_angle(radius: float, lifter_width: float) -> float:
    """Half the angle a bar's base spans: its base corners lie on the circle."""
    return math.asin(lifter_width / (2 * radius))


def drum_wall(ring: np.ndarray, z0: float, z1: float) -> meshio.Mesh:
    """A wall cross-section (``wall_profile``) extruded along +z from z0 to z1, two triangles per segment."""
    n = len(ring)
    points = np.vstack([np.column_stack([ring, np.full(n, z0)]), np.column_stack([ring, np.full(n, z1)])])
    i = np.arange(n)
    j = (i + 1) % n
    # (bottom i, top i, bottom j) winds clockwise seen from outside: the normal points inward.
    tris = np.vstack([np.column_stack([i, n + i, j]), np.column_stack([j, n + i, n + j])])
    return meshio.Mesh(points, [("triangle", tris)])


#: The config's drum keys of the lifters (all three or none), named as ``wall_profile``'s arguments.
LIFTER_KEYS = ("lifters", "lifter_height", "lifter_width")


def profile_of(drum: dict) -> np.ndarray:
    """``wall_profile`` of a config's drum section: the one way from config to wall."""
    return wall_profile(drum["diameter"] / 2, drum["chord_tolerance"], **{k: drum.get(k, 0) for k in LIFTER_KEYS})


def tip_radius(radius: float, lifter_height: float, lifter_width: float) -> float:
    """Distance from the axis to the middle of a bar's tip (its base corners lie on the circle)."""
    return radius * math.cos(bar_half_angle(radius, lifter_width)) - lifter_height if lifter_height else radius


def wall_nearest(x: np.ndarray, y: np.ndarray, profile: np.ndarray, turned: float = 0.0):
    """Distance of points (x, y) from the wall whose cross-section is ``profile`` (``wall_profile``),
    turned by ``turned`` rad (a rotating mesh), and the nearest wall point (n, 2). Facets lie up to
    the tolerance inside the circle, so the circle alone would misplace every contact off a vertex."""
    c, s = math.cos(turned), math.sin(turned)
    a = profile @ np.array([[c, s], [-s, c]])
    seg = np.roll(a, -1, axis=0) - a
    p = np.column_stack([x, y])
    dist, nearest = np.full(len(p), np.inf), np.empty_like(p)
    for lo in range(0, len(p), 4096):  # points x segments in blocks
        d = p[lo:lo + 4096, None, :] - a[None]
        t = np.clip((d * seg).sum(-1) / (seg * seg).sum(-1), 0.0, 1.0)
        foot = a[None] + t[..., None] * seg
        gap = np.linalg.norm(p[lo:lo + 4096, None, :] - foot, axis=-1)
        k = gap.argmin(axis=1)
        rows = np.arange(len(k))
        dist[lo:lo + 4096], nearest[lo:lo + 4096] = gap[rows, k], foot[rows, k]
    return dist, nearest


def triangle_normals(mesh: meshio.Mesh) -> np.ndarray:
    p = mesh.points
    t = mesh.cells_dict["triangle"]
    nrm = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    return nrm / np.linalg.norm(nrm, axis=1, keepdims=True)


def write_stl(mesh: meshio.Mesh, path) -> Path:
    """ASCII STL: the format LIGGGHTS's fix mesh/surface reads (reliably; not binary)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meshio.write(str(path), mesh, file_format="stl", binary=False)
    return path
