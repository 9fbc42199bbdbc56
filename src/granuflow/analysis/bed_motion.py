"""How the bed moves in the drum, frame by frame: does the wall carry it round, or does it slip?

Per frame of a granulate run, the angular velocity about the drum axis (in units of the drum's)
of the particles at the wall (centres within ``WALL_BAND`` of it) and of those inside the bed
(deeper than ``INNER_DEPTH``), and the bed's centre-of-mass angle from the bottom. A bed that rolls
or cascades has its wall layer near 1 and an inner layer far from it (it is sheared); a lump on a
slipping wall has both equal and far below 1, swinging as it is lifted and slides back (surging).

And of the particles touching the wall (overlapping a facet): their spin and their slip at the contact,
over the wall speed. Slip near 0 with spin near 1 - the centre velocity is a sphere rolling on the wall
like a bearing: the wall turns it, not the bed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from granuflow.analysis.over_time import run_frames
from granuflow.errors import DeckError
from granuflow.geometry.drum import profile_of, wall_nearest
from granuflow.io.dump import read_state
from granuflow.rundir import read_manifest

WALL_BAND = 1.5e-3  # m: centres this close to the wall (3 fines) form the wall layer
INNER_DEPTH = 6.0e-3  # m: centres deeper than this (3 seeds) are inside the bed
COLUMNS = ("frame", "step", "time_s", "wall_omega", "inner_omega", "omega_sd", "com_angle_deg",
           "wall_contacts", "contact_spin", "contact_slip")


def bed_motion(run_dir: str | Path) -> dict[str, np.ndarray]:
    """The table above for every frame of a granulate run (angular velocities over the drum's)."""
    run_dir = Path(run_dir)
    manifest = read_manifest(run_dir)
    if manifest.scene != "granulate":
        raise DeckError(f"{run_dir} is a '{manifest.scene}' run; bed motion is a granulate run's")
    omega = float(manifest.info["omega_rad_s"])
    drum = manifest.config.values["drum"]
    radius = float(drum["diameter"]) / 2
    mesh_turns = drum.get("rotation") == "moving_mesh"
    profile = profile_of(drum)
    rows = []
    for name, step, path in run_frames(run_dir):
        s = read_state(path)
        x, v = s.x, s.v
        r2 = x[:, 0] ** 2 + x[:, 1] ** 2
        w = (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) / r2 / omega
        angle = np.degrees(np.arctan2(np.average(x[:, 0], weights=s.mass), -np.average(x[:, 1], weights=s.mass)))
        turned = omega * step * manifest.run.timestep if mesh_turns else 0.0
        depth, nearest = wall_nearest(x[:, 0], x[:, 1], profile, turned)
        wall, inner = depth < WALL_BAND, depth > INNER_DEPTH  # from the wall itself: bars included
        touching = depth < s.radius
        _, spin, slip = contact_motion(x[touching], v[touching], s.omega[touching, 2], s.radius[touching],
                                       nearest[touching], omega, radius)
        rows.append((name, step, step * manifest.run.timestep,
                     float(w[wall].mean()) if wall.any() else np.nan,
                     float(w[inner].mean()) if inner.any() else np.nan, float(w.std()), float(angle),
                     int(touching.sum()), float(spin.mean()) if touching.any() else np.nan,
                     float(slip.mean()) if touching.any() else np.nan))
    cols = list(zip(*rows))
    return {c: np.array(v) for c, v in zip(COLUMNS, cols)}


def contact_motion(x: np.ndarray, v: np.ndarray, spin_z: np.ndarray, radius: np.ndarray, contact: np.ndarray,
                   omega: float, drum_radius: float):
    """Tangential speeds at the wall contacts of spheres (centres x, velocities v, spins spin_z about the
    axis, radii) touching the wall at ``contact`` (its nearest points, a wall turning at ``omega``), over
    the wall speed omega * drum_radius: the centre's, the spin's at the contact point, and the slip (the
    wall's speed there minus both). Along the contact's own tangent, so a bar's side is read right."""
    n = x[:, :2] - contact
    n /= np.linalg.norm(n, axis=1, keepdims=True)  # from the wall to the centre
    t = np.column_stack([n[:, 1], -n[:, 0]])  # n x z: the drum's direction of turning on a smooth wall
    unit = omega * drum_radius
    centre = (v[:, :2] * t).sum(axis=1) / unit
    spin = spin_z * radius / unit
    wall = omega * (contact[:, 0] * t[:, 1] - contact[:, 1] * t[:, 0]) / unit  # (omega z x c) . t
    return centre, spin, wall - centre - spin


def verdict(table: dict[str, np.ndarray]) -> str:
    """One line: the wall layer's and the inner bed's mean angular velocity over the later two thirds of
    the frames after the start (the drum at rest there)."""
    turned = np.flatnonzero(table["frame"] != "start")
    late = turned[len(turned) // 3:]
    if not len(late):
        return "no frame after the start: the drum has not turned yet"
    wall, inner = np.nanmean(table["wall_omega"][late]), table["inner_omega"][late]
    inner_text = f"{np.nanmean(inner):+.2f}" if np.isfinite(inner).any() else "n/a (a bed thinner than 6 mm)"
    return (f"later frames: wall layer {wall:+.2f}, inner bed {inner_text} of the drum's angular velocity, centre "
            f"of mass {np.mean(table['com_angle_deg'][late]):.1f} deg from the bottom: "
            + (_carried(table, late) if wall > 0.5 else "the wall slips under the bed (it does not turn with the drum)"))


#: Mean |wall layer - inner bed| above which a carried bed is sheared: it rolls, cascades or falls.
SHEARED = 0.3


def _carried(table, late) -> str:
    both = np.abs(table["wall_omega"][late] - table["inner_omega"][late])
    if not np.isfinite(both).any():  # a bed thinner than INNER_DEPTH has no inside
        return "the wall carries the bed"
    shear = np.nanmean(both)
    return (f"the wall carries the bed, and the bed moves against it (mean |wall - inner| {shear:.2f}): it tumbles"
            if shear > SHEARED else f"the wall carries the bed round with it unsheared (mean |wall - inner| {shear:.2f})")
