"""Two rigid clumps joined by k liquid bridges, settling in the coupled column (issue 10's test).

Bottom clump B: a row of N seeds (2 mm, 2500 kg/m^3); top clump A: a row of N fines (1 mm,
2900 kg/m^3), fine i above seed i. k of the fines sit at a small gap over their seed (a bridge
forms: formation distance = rupture distance in LIGGGHTS's washino model), the others far above
the rupture distance. Each clump is one rigid body (fix rigid); no two particles of one clump
interact (spacing beyond the bridge cutoff). Alone, B settles faster than A: joined, the link
carries the tension T = W_B - D_B(v) (B's apparent weight less its drag at the common speed v).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from granuflow.engine.library import Library
from granuflow.fluid import CoupledRun, FluidParams, Grid
from granuflow.fluid.grid import DEFAULT_CELL
from granuflow.physics import bridge, drag

SEED = (2e-3, 2500.0)
FINE = (1e-3, 2900.0)
LIQUID = 0.05
THETA = 0.0
MAX_SEP = 1.1
BOX = ((0.0, 0.03), (0.0, 0.06))
SLAB = 5e-3
PITCH = 2.6e-3  # > 2 mm + the 0.15 mm bridge cutoff: no contact inside a clump


def apparent(d, rho):
    return float(drag.apparent_weight(d, rho))


def tension(n: int, law="difelice") -> tuple[float, float]:
    """(T, v): the link's tension and the common speed of the joined pair, from each particle's
    drag in still clear water (the per-particle limit: both clumps are far smaller than a cell)."""
    wa, wb = n * apparent(*FINE), n * apparent(*SEED)

    def excess(v):
        return wa + wb - n * v * (drag.drag_beta(law, FINE[0], v) + drag.drag_beta(law, SEED[0], v))
    v = brentq(excess, 1e-6, 2.0)
    return wb - n * float(drag.drag_beta(law, SEED[0], v)) * v, v


def bridge_strength(surface_tension: float) -> float:
    """The most one seed-fine bridge holds: the largest capillary force over every gap it exists at.
    LIGGGHTS's separated branch at gap -> 0+ is 1.39 x its contact value (2 pi rEff gamma) here: the
    real maximum, so the contact value would understate what a bridge holds."""
    ri, rj = SEED[0] / 2, FINE[0] / 2
    vb = bridge.bridge_volume(ri, rj, LIQUID, LIQUID)
    rupture = float(bridge.rupture_distance(ri, rj, vb, THETA, MAX_SEP))
    gaps = np.r_[-1e-7, 0.0, np.geomspace(1e-12, rupture, 400)]
    r_eff = ri * rj / (ri + rj)
    return float(np.abs(bridge.capillary_force(gaps, r_eff, vb, surface_tension, THETA)).max())


def rupture() -> float:
    ri, rj = SEED[0] / 2, FINE[0] / 2
    return float(bridge.rupture_distance(ri, rj, bridge.bridge_volume(ri, rj, LIQUID, LIQUID), THETA, MAX_SEP))


def bridged(n: int, k: int) -> set[int]:
    """The fines bridged to their seed, placed symmetrically about the middle of the row (no torque:
    a clump that tilted about one bridge would put its other fines onto their seeds)."""
    if n % 2 == 0 and k % 2:
        raise ValueError(f"{k} bridges cannot sit symmetrically in a row of {n}")
    out = {n // 2} if k % 2 else set()
    for i in range(k // 2):
        out |= {i, n - 1 - i}
    return out


def deck(n: int, k: int, surface_tension: float, dt=5e-6) -> list[str]:
    (x0, x1), (y0, y1) = BOX
    lines = [
        "atom_style granular", "atom_modify map array", "boundary p f p", "newton off",
        "communicate single vel yes", "units si",
        f"region box block {x0} {x1} {y0} {y1} 0 {SLAB} units box", "create_box 3 box",
        "neighbor 0.0005 bin", "neigh_modify delay 0",
        "fix m1 all property/global youngsModulus peratomtype 5e6 5e6 5e6",
        "fix m2 all property/global poissonsRatio peratomtype 0.3 0.3 0.3",
        "fix m3 all property/global coefficientRestitution peratomtypepair 3 " + " ".join(["0.2"] * 9),
        "fix m4 all property/global coefficientFriction peratomtypepair 3 " + " ".join(["0.5"] * 9),
        "fix m5 all property/global coefficientRollingFriction peratomtypepair 3 " + " ".join(["0.02"] * 9),
        "fix l1 all property/global surfaceLiquidContentInitial scalar 0.0",
        f"fix l2 all property/global surfaceTension scalar {surface_tension!r}",
        "fix l3 all property/global fluidViscosity scalar 0.001",
        f"fix l4 all property/global contactAngle peratomtype {THETA} {THETA} {THETA}",
        "fix l5 all property/global minSeparationDistanceRatio scalar 1.02",
        f"fix l6 all property/global maxSeparationDistanceRatio scalar {MAX_SEP}",
        "pair_style gran model hertz tangential history cohesion washino/capillary/viscous rolling_friction cdt",
        "pair_coeff * *", f"timestep {dt}",
        "fix floor all wall/gran model hertz tangential history primitive type 3 yplane 0.0",
        "fix grav all gravity 9.81 vector 0 -1 0",
    ]
    y_seed = 0.045
    xs = [float(v) for v in x0 + 0.5 * (x1 - x0) + PITCH * (np.arange(n) - 0.5 * (n - 1))]
    gap_bridged, gap_far = 2e-5, 6e-4  # below / above the 0.15 mm rupture distance
    for i, x in enumerate(xs):
        lines.append(f"create_atoms 2 single {x!r} {y_seed!r} {SLAB / 2!r} units box")
    for i, x in enumerate(xs):
        gap = gap_bridged if i in bridged(n, k) else gap_far
        y = y_seed + SEED[0] / 2 + FINE[0] / 2 + gap
        lines.append(f"create_atoms 1 single {x!r} {y!r} {SLAB / 2!r} units box")
    lines += [f"set type 2 diameter {SEED[0]} density {SEED[1]}", f"set type 1 diameter {FINE[0]} density {FINE[1]}",
              "group seeds type 2", "group fines type 1", "fix integr all rigid group 2 seeds fines",
              "run 0", f"set group all property/atom surfaceLiquidContent {LIQUID}",
              "timestep 1.0e-12", "run 1", f"timestep {dt}", "reset_timestep 0"]
    return lines


def settle(tmp, n: int, k: int, surface_tension: float, seconds: float = 0.12, every: int = 50) -> dict:
    """Run the joined clumps; the final surface gap between them and the clumps' speeds."""
    params = FluidParams(every=every)
    lmp = Library(tmp)
    try:
        lmp.commands(deck(n, k, surface_tension))
        grid = Grid.column((BOX[0][0], BOX[1][0]), (BOX[0][1], BOX[1][1]), 0.0, SLAB, DEFAULT_CELL, (True, False))
        run = CoupledRun(lmp, grid, params)
        run.setup()
        gaps = []
        for _ in range(int(round(seconds / (every * run.dt)))):
            run.advance(1)
            st = run.state
            x, r, ids = st["x"], st["radius"], st["id"]
            order = np.argsort(ids)  # seeds are ids 1..n, fine i is id n + 1 + i, above seed i
            xs, rs = x[order], r[order]
            pairs = sorted(bridged(n, k))
            gaps.append(float(min(xs[n + i, 1] - rs[n + i] - xs[i, 1] - rs[i] for i in pairs)))
        st = run.state
        seeds, fines = st["id"] <= n, st["id"] > n
        # the model's own tension at the end: B's apparent weight less the drag the coupling puts on it
        uf, eps, _ = run.fluid_at(st["x"], st["radius"])
        slip = np.linalg.norm(uf - st["v"], axis=1)
        beta = drag.drag_beta(params.law, 2 * st["radius"], slip, eps, params.rho, params.mu)
        drag_b = float((beta * (uf[:, 1] - st["v"][:, 1]))[seeds].sum())
        return {"gap": gaps[-1], "tension": n * apparent(*SEED) - drag_b, "gaps": np.array(gaps), "v_seeds": float(-st["v"][seeds, 1].mean()),
                "v_fines": float(-st["v"][fines, 1].mean())}
    finally:
        lmp.close()
