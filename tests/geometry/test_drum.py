"""Drum wall mesh: facet count from the chord tolerance, inward normals, exact z span."""

from __future__ import annotations

import math

import meshio
import pytest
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


def test_wall_distance_is_zero_on_every_facet_and_follows_a_turned_mesh():
    radius, tol = 0.05, 5e-5
    n = drum.facet_count(radius, tol)
    w = 2 * math.pi / n
    vertex = np.arange(n) * w
    mid = vertex + w / 2
    apothem = radius * math.cos(w / 2)
    on_facets = np.concatenate([radius * np.exp(1j * vertex), apothem * np.exp(1j * mid)])
    assert np.allclose(drum.wall_distance(on_facets.real, on_facets.imag, radius, tol), 0, atol=1e-12)
    # the circle would put a facet's middle a whole sagitta (~tol) away from the wall
    assert drum.wall_distance(np.array([radius * math.cos(w / 2)]), np.array([radius * math.sin(w / 2)]),
                              radius, tol)[0] == pytest.approx(radius * math.cos(w / 2) - radius, abs=1e-12)
    turned = drum.wall_distance(np.array([apothem]), np.array([0.0]), radius, tol, turned=-w / 2)
    assert turned[0] == pytest.approx(0.0, abs=1e-12)
