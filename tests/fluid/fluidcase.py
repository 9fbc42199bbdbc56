"""Small LIGGGHTS decks for the coupled-fluid tests, generated here (no template: test-only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from granuflow.engine.library import Library
from granuflow.fluid import CoupledRun, FluidParams, Grid
from granuflow.fluid.grid import DEFAULT_CELL

THICKNESS = 5e-3  # the drum slab
FINE = (5e-4, 2900.0)  # diameter, density
SEED = (2e-3, 2500.0)


def deck(box, *, periodic=(False, False), dt=5e-6, gravity=True, youngs=5e6, ntypes=1, walls=True) -> list[str]:
    """Header of a granular deck in `box` ((xlo, xhi), (ylo, yhi)), slab z [0, THICKNESS] periodic."""
    (x0, x1), (y0, y1) = box
    bx = "p" if periodic[0] else "f"
    by = "p" if periodic[1] else "f"
    lines = [
        "atom_style granular", "atom_modify map array", f"boundary {bx} {by} p", "newton off",
        "communicate single vel yes", "units si",
        f"region box block {x0} {x1} {y0} {y1} 0 {THICKNESS} units box",
        f"create_box {ntypes + 1} box",
        "neighbor 0.0002 bin", "neigh_modify delay 0",
        f"fix m1 all property/global youngsModulus peratomtype {' '.join([str(youngs)] * (ntypes + 1))}",
        f"fix m2 all property/global poissonsRatio peratomtype {' '.join(['0.3'] * (ntypes + 1))}",
        f"fix m3 all property/global coefficientRestitution peratomtypepair {ntypes + 1} "
        + " ".join(["0.5"] * (ntypes + 1) ** 2),
        f"fix m4 all property/global coefficientFriction peratomtypepair {ntypes + 1} "
        + " ".join(["0.3"] * (ntypes + 1) ** 2),
        "pair_style gran model hertz tangential history", "pair_coeff * *",
        f"timestep {dt}",
    ]
    wt = ntypes + 1
    if walls and not periodic[1]:
        lines += [f"fix wy0 all wall/gran model hertz tangential history primitive type {wt} yplane {y0}",
                  f"fix wy1 all wall/gran model hertz tangential history primitive type {wt} yplane {y1}"]
    if walls and not periodic[0]:
        lines += [f"fix wx0 all wall/gran model hertz tangential history primitive type {wt} xplane {x0}",
                  f"fix wx1 all wall/gran model hertz tangential history primitive type {wt} xplane {x1}"]
    if gravity:
        lines.append("fix grav all gravity 9.81 vector 0 -1 0")
    return lines


def atoms(positions, diameter, density, velocities=None, atom_type=1) -> list[str]:
    out = []
    for i, p in enumerate(np.atleast_2d(positions)):
        out.append(f"create_atoms {atom_type} single {float(p[0])!r} {float(p[1])!r} {float(p[2])!r} units box")
    n = len(np.atleast_2d(positions))
    out.append(f"set type {atom_type} diameter {diameter} density {density}")
    if velocities is not None:
        for i, v in enumerate(np.atleast_2d(velocities), start=1):
            out.append(f"set atom {i} vx {float(v[0])!r} vy {float(v[1])!r} vz {float(v[2])!r}")
    return out, n


def write_data(path: Path, box, x, diameter, density, v=None) -> Path:
    """A granular data file (atom-ID type diameter density x y z) with optional velocities."""
    (x0, x1), (y0, y1) = box
    n = len(x)
    x = np.asarray(x, float).tolist()  # plain floats: LIGGGHTS reads "np.float64(...)" silently as 0
    v = None if v is None else np.asarray(v, float).tolist()
    lines = ["granuflow fluid test", "", f"{n} atoms", "2 atom types", "",
             f"{x0!r} {x1!r} xlo xhi", f"{y0!r} {y1!r} ylo yhi", f"0 {THICKNESS!r} zlo zhi", "", "Atoms", ""]
    for i in range(n):
        lines.append(f"{i + 1} 1 {diameter!r} {density!r} {x[i][0]!r} {x[i][1]!r} {x[i][2]!r}")
    if v is not None:
        lines += ["", "Velocities", ""]
        lines += [f"{i + 1} {v[i][0]!r} {v[i][1]!r} {v[i][2]!r} 0 0 0" for i in range(n)]
    path.write_text("\n".join(lines) + "\n")
    return path


def coupled(tmp: Path, lines: list[str], box, params: FluidParams, *, periodic=(False, False), cell=DEFAULT_CELL):
    """Open LIGGGHTS, issue `lines` + integrator, and return (library, CoupledRun) after setup."""
    lmp = Library(tmp)
    lmp.commands(lines + ["fix integr all nve/sphere"])
    grid = Grid.column((box[0][0], box[1][0]), (box[0][1], box[1][1]), 0.0, THICKNESS, cell, periodic)
    run = CoupledRun(lmp, grid, params)
    run.setup()
    return lmp, run
