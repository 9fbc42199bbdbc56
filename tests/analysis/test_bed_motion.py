"""Bed motion on the real smoke granulation: the wall layer and the inner bed, per frame."""

from __future__ import annotations

import numpy as np
import pytest

from granuflow.analysis.bed_motion import bed_motion, contact_motion, verdict
from granuflow.errors import DeckError


@pytest.mark.engine
def test_the_smoke_drum_lifts_its_bed_and_a_fill_run_is_refused(granulate_run, fill_run):
    t = bed_motion(granulate_run)
    assert list(t["frame"][[0, -1]]) == ["start", "final"] and np.all(np.diff(t["step"]) >= 0)
    # 0.1 revolution from rest: the wall has carried the bed up with it (no slip yet)
    assert t["wall_omega"][-1] > 0.5 and t["com_angle_deg"][-1] > t["com_angle_deg"][0]
    assert abs(t["wall_omega"][0]) < 0.05  # the start state is at rest
    assert "the wall carries the bed" in verdict(t)
    # the spheres touching the wall: some, and at rest the whole wall speed is slip
    assert t["wall_contacts"].min() > 0 and t["contact_slip"][0] == pytest.approx(1.0, abs=0.02)
    assert np.all(np.abs(t["contact_spin"][1:] + t["contact_slip"][1:]) <= 1.2)
    with pytest.raises(DeckError, match="is a 'fill' run"):
        bed_motion(fill_run)


def test_a_lump_on_a_slipping_wall_is_called_so():
    # the f = 4 % study bed's pattern: wall layer and inner bed together, far below the drum
    t = {"frame": np.array(["start", "a", "b", "c", "final"]), "step": np.arange(5),
         "wall_omega": np.array([0.0, 0.5, -0.4, 0.1, 0.0]), "inner_omega": np.array([0.0, 0.5, -0.4, 0.1, 0.0]),
         "com_angle_deg": np.array([0.0, 25.0, 30.0, 22.0, 24.0])}
    assert verdict(t).endswith("the wall slips under the bed (it does not turn with the drum)")
    assert "inner bed -0.10" in verdict(t)


def test_a_carried_bed_that_falls_back_through_itself_tumbles():
    # the f = 4 % bed in the drum with lifters: the wall layer carried, the inner bed falling
    t = {"frame": np.array(["start", "a", "b", "c", "final"]), "step": np.arange(5),
         "wall_omega": np.array([0.0, 0.9, 0.85, 0.7, 0.9]), "inner_omega": np.array([0.0, 0.9, -1.2, -0.2, 0.8]),
         "com_angle_deg": np.array([0.0, 60.0, 80.0, 70.0, 60.0])}
    assert verdict(t).endswith("it tumbles")
    t["inner_omega"] = t["wall_omega"].copy()
    assert "carries the bed round with it unsheared" in verdict(t)


def test_contact_speeds_of_a_rolling_a_resting_and_a_carried_sphere_on_a_wall_and_a_bar_side():
    omega, big_r, a = 2.0, 0.05, 1e-3
    # at the bottom of a smooth wall (contact at (0, -R)), the wall moving in +x
    x = np.array([[0.0, -big_r + a, 0.0]] * 3)
    contact = np.array([[0.0, -big_r]] * 3)
    wall_speed = omega * big_r
    v = np.array([[0.0, 0, 0], [0.0, 0, 0], [wall_speed, 0, 0]])
    spin = np.array([0.0, wall_speed / a, 0.0])  # at rest; spinning in place (rolling, no slip); carried
    centre, s, slip = contact_motion(x, v, spin, np.full(3, a), contact, omega, big_r)
    assert np.allclose(centre, [0, 0, 1]) and np.allclose(s, [0, 1, 0]) and np.allclose(slip, [1, 0, 0])
    # against a bar's side face (normal -x) at the contact c = (0.01, -0.045): the face pushes along its
    # normal; along its tangent (+y) it moves at omega * c_x only: slip 0.01 / R, not the circle's 1
    xb = np.array([[0.01 - a, -0.045, 0.0]])
    centre, s, slip = contact_motion(xb, np.zeros((1, 3)), np.zeros(1), np.array([a]), np.array([[0.01, -0.045]]),
                                     omega, big_r)
    assert centre[0] == 0 and s[0] == 0 and slip[0] == pytest.approx(0.01 / big_r)
