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
    mesh = drum.drum_wall(drum.wall_profile(0.05, 5e-5), 0.0, 0.005)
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


def test_wall_nearest_is_zero_on_every_facet_and_follows_a_turned_mesh():
    radius, tol = 0.05, 5e-5
    profile = drum.wall_profile(radius, tol)
    n = drum.facet_count(radius, tol)
    w = 2 * math.pi / n
    mids = (profile + np.roll(profile, -1, axis=0)) / 2
    on_wall = np.vstack([profile, mids])
    assert np.allclose(drum.wall_nearest(on_wall[:, 0], on_wall[:, 1], profile)[0], 0, atol=1e-12)
    # the circle would put a facet's middle a whole sagitta (~tol) away from the wall
    on_circle = radius * np.array([[math.cos(w / 2), math.sin(w / 2)]])
    assert drum.wall_nearest(on_circle[:, 0], on_circle[:, 1], profile)[0][0] == pytest.approx(
        radius * (1 - math.cos(w / 2)), rel=1e-9)
    # turned by half a facet, a vertex sits where a facet's middle was
    turned = drum.wall_nearest(on_circle[:, 0], on_circle[:, 1], profile, turned=w / 2)[0]
    assert turned[0] == pytest.approx(0.0, abs=1e-12)
    # the sense of turning: a bar at angle 0 turned by +30 deg sits at +30 deg (counter-clockwise, as LIGGGHTS)
    bars = drum.wall_profile(radius, tol, 2, 3e-3, 2e-3)
    tip = drum.tip_radius(radius, 3e-3, 2e-3) * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    assert drum.wall_nearest(tip[:1], tip[1:], bars, turned=math.pi / 6)[0][0] == pytest.approx(0, abs=1e-12)
    assert drum.wall_nearest(tip[:1], tip[1:], bars, turned=-math.pi / 6)[0][0] > 2e-3


def test_lifters_are_bars_on_the_wall_facing_the_drum(tmp_path):
    radius, tol, k, h, width = 0.05, 5e-5, 4, 3e-3, 2e-3
    profile = drum.wall_profile(radius, tol, k, h, width)
    x, y = profile.T
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)  # > 0: counter-clockwise
    circle = 0.5 * len(drum.wall_profile(radius, tol)) * radius ** 2 * math.sin(2 * math.pi / len(drum.wall_profile(radius, tol)))
    assert area > 0 and area == pytest.approx(circle - k * h * width, rel=2e-4)
    r = np.hypot(x, y)
    assert np.sum(r < radius - 1e-9) == 2 * k  # two tip corners per bar, every other point on the circle
    seg = np.hypot(*(np.roll(profile, -1, axis=0) - profile).T)
    assert seg.max() <= 2 * radius * math.sin(math.pi / drum.facet_count(radius, tol)) + 1e-12
    assert np.allclose(np.sort(seg)[: 3 * k], [width] * k + [h] * 2 * k, rtol=1e-9)  # bar tops, bar sides
    # a particle centre 1 mm in front of a bar's tip is 1 mm from the wall
    tip = radius * math.cos(math.asin(width / (2 * radius))) - h - 1e-3  # height from the bar's corners
    assert drum.wall_nearest(np.array([tip]), np.array([0.0]), profile)[0][0] == pytest.approx(1e-3, rel=1e-9)
    mesh = drum.drum_wall(profile, 0.0, 0.005)
    centres = mesh.points[mesh.cells_dict["triangle"]].mean(axis=1)[:, :2]
    inward = centres + 1e-5 * drum.triangle_normals(mesh)[:, :2]
    # every normal points into the drum: a step along it moves away from the wall, into the open
    assert np.all(drum.wall_nearest(inward[:, 0], inward[:, 1], profile)[0] > 0.9e-5)
    assert np.all(np.hypot(inward[:, 0], inward[:, 1]) < np.hypot(centres[:, 0], centres[:, 1]) + 1e-5)
