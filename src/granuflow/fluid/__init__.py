"""Embedded settling backend: LIGGGHTS coupled to a coarse-grid volume-averaged fluid.

Unresolved CFD-DEM in the sense of CFDEM's model B (docs/settling.md): ``grid`` (quasi-2D MAC
grid, one cell across the periodic slab, CIC kernels), ``solver`` (incompressible
volume-averaged flow, projection method), ``coupling`` (the two-way exchange with LIGGGHTS
through ``granuflow.engine.library``). Drag laws: ``granuflow.physics.drag``.
"""

from granuflow.fluid.coupling import CoupledRun, FluidParams, Record  # noqa: F401
from granuflow.fluid.grid import DEFAULT_CELL, Grid  # noqa: F401
from granuflow.fluid.solver import FluidInstability, FluidSolver  # noqa: F401
