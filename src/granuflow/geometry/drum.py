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


def drum_wall(radius: float, z0: float, z1: float, chord_tolerance: float) -> meshio.Mesh:
    """Cylinder about +z through the origin from z0 to z1, two triangles per facet."""
    n = facet_count(radius, chord_tolerance)
    phi = 2.0 * math.pi * np.arange(n) / n
    ring = np.column_stack([radius * np.cos(phi), radius * np.sin(phi)])
    points = np.vstack([np.column_stack([ring, np.full(n, z0)]), np.column_stack([ring, np.full(n, z1)])])
    i = np.arange(n)
    j = (i + 1) % n
    # (bottom i, top i, bottom j) winds clockwise seen from outside: the normal points inward.
    tris = np.vstack([np.column_stack([i, n + i, j]), np.column_stack([j, n + i, n + j])])
    return meshio.Mesh(points, [("triangle", tris)])


def wall_distance(x: np.ndarray, y: np.ndarray, radius: float, chord_tolerance: float,
                  turned: float = 0.0) -> np.ndarray:
    """Distance of points (x, y) from the faceted wall of ``drum_wall`` (inward positive), the mesh
    turned by ``turned`` rad (a rotating mesh). Facets lie up to the tolerance inside the circle, so the
    circle alone misplaces every contact away from a vertex."""
    n = facet_count(radius, chord_tolerance)
    width = 2.0 * math.pi / n
    phi = np.mod(np.arctan2(y, x) - turned, 2.0 * math.pi)
    mid = (np.floor(phi / width) + 0.5) * width
    return radius * math.cos(width / 2) - np.hypot(x, y) * np.cos(phi - mid)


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
