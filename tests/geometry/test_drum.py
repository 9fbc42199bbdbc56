"""Drum wall mesh: facet count from the chord tolerance, inward normals, exact z span."""

from __future__ import annotations

import math

import meshio
import numpy as np

from granuflow.geometry import drum


def test_facet_count_meets_chord_tolerance():
    for radius, tol in [(0.05, 5e-5), (0.015, 1e-4), (0.5, 1e-5)]:
        n = drum.facet_count(radius, tol)
        assert radius * (1 - math.cos(math.pi / n)) <= tol
        assert radius * (1 - math.cos(math.pi / (n - 1))) > tol or n == 12


def test_wall_normals_point_inward_and_span_slice(tmp_path):
    mesh = drum.drum_wall(0.05, 0.0, 0.005, 5e-5)
    tris = mesh.cells_dict["triangle"]
    assert len(tris) == 2 * drum.facet_count(0.05, 5e-5)
    centres = mesh.points[tris].mean(axis=1)
    normals = drum.triangle_normals(mesh)
    assert np.all(np.einsum("ij,ij->i", normals[:, :2], centres[:, :2]) < 0)
    assert np.allclose(normals[:, 2], 0)
    assert mesh.points[:, 2].min() == 0.0 and mesh.points[:, 2].max() == 0.005
    path = tmp_path / "drum.stl"
    drum.write_stl(mesh, path)
    assert path.read_text().startswith("solid")  # ASCII, which LIGGGHTS reads
    back = meshio.read(path)
    assert np.allclose(drum.triangle_normals(back), normals)
