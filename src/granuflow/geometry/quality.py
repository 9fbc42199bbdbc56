"""Triangle-mesh quality checks, run before LIGGGHTS sees a mesh.

LIGGGHTS's ``fix mesh/surface`` refuses duplicate elements, elements with more
than 5 neighbours and angles below 0.018 deg, but not thin or tiny elements;
those pass its checks and then make contact detection slow or unreliable. We
hold our generated meshes to a much stricter standard so that a failure
points at the generator, not at a LIGGGHTS error mid-run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granuflow.errors import DeckError

#: Smallest interior angle we accept (deg); a 2:1 right triangle has 26.6 deg.
MIN_ANGLE_DEG = 20.0


@dataclass(frozen=True)
class MeshQuality:
    n_triangles: int
    min_angle_deg: float
    min_area: float
    max_edge_use: int
    n_duplicate_triangles: int
    n_duplicate_nodes: int


def triangle_angles(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(n, 3) interior angles in degrees."""
    p = points[tris]
    angles = np.empty(tris.shape, float)
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        angles[:, k] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return angles


def measure(points: np.ndarray, tris: np.ndarray, precision: float) -> MeshQuality:
    points = np.asarray(points, float)
    tris = np.asarray(tris, int)
    p = points[tris]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    # duplicates by vertex set and by (rounded) centroid: both make LIGGGHTS halt
    dup_sets = len(tris) - len(np.unique(np.sort(tris, axis=1), axis=0))
    centroids = np.round(p.mean(axis=1) / precision).astype(np.int64)
    dup_centroids = len(tris) - len(np.unique(centroids, axis=0))
    keys = np.round(points / precision).astype(np.int64)
    dup_nodes = len(points) - len(np.unique(keys, axis=0))
    edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, use = np.unique(edges, axis=0, return_counts=True)
    return MeshQuality(
        n_triangles=len(tris),
        min_angle_deg=float(triangle_angles(points, tris).min()) if len(tris) else 180.0,
        min_area=float(area.min()) if len(tris) else 0.0,
        max_edge_use=int(use.max()) if len(use) else 0,
        n_duplicate_triangles=int(max(dup_sets, dup_centroids)),
        n_duplicate_nodes=int(dup_nodes),
    )


def check(points: np.ndarray, tris: np.ndarray, name: str, *, precision: float = 1e-9,
          min_angle_deg: float = MIN_ANGLE_DEG, min_area: float = 0.0) -> MeshQuality:
    """Raise DeckError naming the mesh and the first failed criterion; return the measures."""
    q = measure(points, tris, precision)
    if q.n_triangles == 0:
        raise DeckError(f"mesh '{name}' has no triangles; check the sieve/pan parameters")
    if q.n_duplicate_triangles:
        raise DeckError(f"mesh '{name}' has {q.n_duplicate_triangles} duplicate triangles; fix the generator")
    if q.n_duplicate_nodes:
        raise DeckError(f"mesh '{name}' has {q.n_duplicate_nodes} duplicate nodes (within {precision} m); "
                        "fix the generator")
    if q.min_angle_deg < min_angle_deg:
        raise DeckError(f"mesh '{name}' has a sliver triangle (angle {q.min_angle_deg:.2f} deg < "
                        f"{min_angle_deg} deg); refine it")
    if q.min_area <= min_area:
        raise DeckError(f"mesh '{name}' has a degenerate triangle (area {q.min_area:.3g} m^2)")
    if q.max_edge_use > 2:
        raise DeckError(f"mesh '{name}' is not manifold (an edge is shared by {q.max_edge_use} triangles)")
    return q
