"""``granuflow bench planted``: how right are the granules? Beds of known granules, made with the engine.

A bed is built in three steps (``build_bed``):

1. **Clusters** (``grow_cluster``): one seed (d_s) and fines (d_f), pre-wetted, grown one fine at a
   time. A fine is placed at a small positive surface gap, uniform in ``gap`` x (ri + rj) (inside
   the bridge cutoff (maxSep - 1)(ri + rj) of the study's maxSep 1.1), from an anchor it can bridge
   to (any member if every particle is wet, the seed if only seeds are), at no smaller gap from any
   other member: never in exact contact (NaN forces at zero gap, notes/liggghts.md). Of
   ``candidates`` random placements the one nearest the seed is kept, so a cluster is a dense ball.
2. **Placement** (``place_clusters``): the clusters' bounding spheres are dropped one by one onto
   the floor of a box periodic in x and y (the lowest of ``candidates`` random x, y), at least
   ``cluster_gap`` apart.
3. **Pressing** (LIGGGHTS, the study's Table 3 material and bridge model): gravity (-z) onto a
   floor, with a drag proportional to mass (``fix viscous``, the same rate for every particle, so a
   falling cluster is not strained by it) for ``settle_time``. The clusters settle onto each other
   and touch through a few bridges. The final atoms (liquid to 17 digits) and the 33-column pair
   dump are written as in tests/analysis/test_bridges.py.

The truth is the cluster each atom id was grown in (``truth.csv``), whatever the pressing did to it.
``score_bed`` detects granules on the bed's bridge network with every method, parameter and edge
weight (``edge_weight``) and gives the adjusted Rand index (``ari``) against the truth.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix

from granuflow import physics
from granuflow.analysis.bridges import (  # noqa: F401
    EDGE_WEIGHTS,
    BridgeNetwork,
    WeightedNetwork,
    canonical_pairs,
    edge_weight,
    network_from_state,
    with_weight,
)
from granuflow.analysis.granules import components, detect
from granuflow.errors import ConfigError
from granuflow.io.dump import AtomDumpReader, PairDumpReader, check_pair_positions, state_from_frame
from granuflow.physics import BridgeModel

log = logging.getLogger(__name__)

# ---------------------------------------------------------------- scoring
def ari(a, b) -> float:
    """Adjusted Rand index of two labelings (Hubert and Arabie 1985): 1 = identical partitions,
    ~0 = as alike as random ones of the same group sizes; -1 <= ARI <= 1. Equals igraph's
    compare_communities(method="adjusted_rand")."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        raise ValueError(f"labelings of different lengths {a.shape} and {b.shape}")
    n = len(a)
    if n < 2:
        return 1.0
    _, ia = np.unique(a, return_inverse=True)
    _, ib = np.unique(b, return_inverse=True)
    cell = np.unique(ia.astype(np.int64) * (ib.max() + 1) + ib, return_counts=True)[1].astype(float)

    def pairs(c):
        return float(np.sum(c * (c - 1) / 2))

    s_ab, s_a, s_b = pairs(cell), pairs(np.bincount(ia).astype(float)), pairs(np.bincount(ib).astype(float))
    total = n * (n - 1) / 2
    expected = s_a * s_b / total
    top = 0.5 * (s_a + s_b)
    if top == expected:  # both trivial (all singletons or one group): identical iff equal
        return 1.0 if s_ab == expected else 0.0
    return float((s_ab - expected) / (top - expected))


# ---------------------------------------------------------------- beds
@dataclass(frozen=True)
class BedSpec:
    """A planted bed. Lengths in m, liquid a volume fraction; Table 3 material and bridge model."""

    name: str = "bed"
    n_clusters: int = 24
    fines_per_cluster: tuple[int, int] = (40, 120)  # uniform, inclusive
    liquid: float = 0.12
    wet: str = "all"  # "all": every particle carries `liquid`; "seeds": only the seeds
    seed: int = 0
    fine_diameter: float = 0.5e-3
    seed_diameter: float = 2.0e-3
    density: float = 2900.0
    gap: tuple[float, float] = (0.005, 0.04)  # placement surface gap / (ri + rj); bridge cutoff 0.1
    candidates: int = 24  # placements tried per fine
    drop_candidates: int = 200  # x, y tried per cluster
    cluster_gap: float = 1.0e-4  # between bounding spheres at placement
    box_side: float = 0.010  # periodic x and y; a round number (dump headers print %g)
    settle_time: float = 0.15  # s of gravity + drag
    damping_rate: float = 50.0  # 1/s: fix viscous gamma = rate x mass (terminal speed g / rate)
    timestep: float = 5.0e-6

    def __post_init__(self):
        if self.wet not in ("all", "seeds"):
            raise ConfigError(f"wet='{self.wet}': use all or seeds")
        lo, hi = self.fines_per_cluster
        if not 1 <= lo <= hi:
            raise ConfigError(f"fines_per_cluster={self.fines_per_cluster}: need 1 <= lo <= hi")
        if self.n_clusters < 1:
            raise ConfigError(f"n_clusters={self.n_clusters} must be >= 1")
        if not 0 < self.gap[0] <= self.gap[1] < 0.1:
            raise ConfigError(f"gap={self.gap}: need 0 < lo <= hi < 0.1 (the bridge cutoff, maxSep 1.1)")
        if self.liquid <= 0:
            raise ConfigError(f"liquid={self.liquid} must be > 0: a planted granule is held by bridges")

    def describe(self) -> str:
        lo, hi = self.fines_per_cluster
        return (f"{self.n_clusters} clusters of 1 seed + {lo}-{hi} fines, liquid {self.liquid:g} on "
                f"{'every particle' if self.wet == 'all' else 'the seeds only'}, box {self.box_side * 1e3:g} mm "
                f"periodic x y, {self.settle_time:g} s under gravity, seed {self.seed}")


#: The documented beds (docs/bench/planted.md); chosen before any method was scored on them.
STANDARD_BEDS = {
    "all-0.12": BedSpec("all-0.12", 24, (40, 120), 0.12, "all", seed=1),
    "all-0.30": BedSpec("all-0.30", 24, (20, 200), 0.30, "all", seed=2),
    "seeds-0.30": BedSpec("seeds-0.30", 30, (20, 60), 0.30, "seeds", seed=3),
}


def shifted(spec: BedSpec, offset: int) -> BedSpec:
    """The same kind of bed from another random seed (held-out replicates: ``offset`` != 0)."""
    if offset == 0:
        return spec
    return dataclasses.replace(spec, name=f"{spec.name}-s{spec.seed + offset}", seed=spec.seed + offset)


#: A bed small enough for the tests (~1 s; one connected network, not yet at rest).
TINY_BED = BedSpec("tiny", 4, (12, 20), 0.12, "all", seed=0, box_side=0.005, settle_time=0.05)


def grow_cluster(spec: BedSpec, n_fines: int, rng: np.random.Generator):
    """Positions (relative to the seed), radii and whether each member is a seed, of one cluster."""
    r_s, r_f = spec.seed_diameter / 2, spec.fine_diameter / 2
    x, r = [np.zeros(3)], [r_s]
    lo, hi = spec.gap
    for _ in range(n_fines):
        members, radii = np.array(x), np.array(r)
        anchors = np.arange(len(x)) if spec.wet == "all" else np.array([0])
        best = None
        for _attempt in range(4):  # more tries if every candidate of a round collides
            k = rng.choice(anchors, spec.candidates)
            u = rng.normal(size=(spec.candidates, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            sep = (radii[k] + r_f) * (1 + rng.uniform(lo, hi, spec.candidates))
            cand = members[k] + u * sep[:, None]
            gaps = np.linalg.norm(cand[:, None, :] - members[None], axis=2) - (radii[None] + r_f)
            ok = np.all(gaps >= lo * (radii[None] + r_f) * 0.999, axis=1)
            if ok.any():
                d = np.linalg.norm(cand[ok], axis=1)
                j = int(np.argmin(d))
                best = cand[ok][j]
                break
        if best is None:
            break  # the cluster is full (only possible with wet seeds: one shell)
        x.append(best)
        r.append(r_f)
    seeds = np.zeros(len(x), bool)
    seeds[0] = True
    return np.array(x), np.array(r), seeds


def place_clusters(spec: BedSpec, envelopes: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Centres of bounding spheres of radii ``envelopes`` dropped onto the floor z = 0, each at the
    lowest of ``candidates`` random x, y, ``cluster_gap`` clear of the others (periodic x, y)."""
    side, g = spec.box_side, spec.cluster_gap
    if 2 * envelopes.max() + g >= side:
        raise ConfigError(f"box side {side:g} m is not wider than a cluster ({2 * envelopes.max():.3g} m)")
    centres = np.empty((0, 3))
    for rk in envelopes:
        xy = rng.uniform(0, side, (spec.drop_candidates, 2))
        z = np.full(spec.drop_candidates, rk + g)
        if len(centres):
            d = xy[:, None, :] - centres[None, :, :2]
            d -= side * np.round(d / side)
            dxy2 = np.sum(d * d, axis=2)
            reach = (rk + envelopes[:len(centres)] + g)[None] ** 2
            over = dxy2 < reach
            top = np.where(over, centres[None, :, 2] + np.sqrt(np.where(over, reach - dxy2, 0.0)), -np.inf)
            z = np.maximum(z, top.max(axis=1))
        j = int(np.argmin(z))
        centres = np.vstack([centres, [xy[j, 0], xy[j, 1], z[j]]])
    return centres


@dataclass
class Bed:
    """A planted bed before pressing: one row per atom (id = row + 1)."""

    spec: BedSpec
    x: np.ndarray
    radius: np.ndarray
    seed: np.ndarray  # bool
    truth: np.ndarray  # cluster index per atom
    liquid: np.ndarray
    height: float  # top of the highest cluster [m]

    def __len__(self):
        return len(self.x)


def make_bed(spec: BedSpec) -> Bed:
    """Clusters grown and placed (no engine yet)."""
    rng = np.random.default_rng(spec.seed)
    lo, hi = spec.fines_per_cluster
    clusters = [grow_cluster(spec, int(rng.integers(lo, hi + 1)), rng) for _ in range(spec.n_clusters)]
    envelopes = np.array([np.max(np.linalg.norm(c[0], axis=1) + c[1]) for c in clusters])
    order = np.argsort(-envelopes, kind="stable")  # biggest first: a denser pile
    centres = np.empty((spec.n_clusters, 3))
    centres[order] = place_clusters(spec, envelopes[order], rng)
    x = np.vstack([c[0] + centres[k] for k, c in enumerate(clusters)])
    x[:, :2] %= spec.box_side
    radius = np.concatenate([c[1] for c in clusters])
    seed = np.concatenate([c[2] for c in clusters])
    truth = np.concatenate([np.full(len(c[1]), k) for k, c in enumerate(clusters)])
    liquid = np.where(seed | (spec.wet == "all"), spec.liquid, 0.0)
    _check_no_contact(x, radius, spec.box_side)
    return Bed(spec, x, radius, seed, truth, liquid, float(np.max(x[:, 2] + radius)))


def _check_no_contact(x, radius, side):
    """Every pair at a positive gap (zero gap: NaN bridge forces in LIGGGHTS)."""
    from scipy.spatial import cKDTree

    lo = x.min(axis=0)
    size = np.array([side, side, 2 * (x[:, 2].max() - lo[2]) + 1.0])
    pts = x - np.array([0.0, 0.0, lo[2]])
    pts[:, :2] %= side
    tree = cKDTree(pts, boxsize=size)
    p = tree.query_pairs(2 * radius.max(), output_type="ndarray")
    d = pts[p[:, 0]] - pts[p[:, 1]]
    d[:, :2] -= side * np.round(d[:, :2] / side)
    gap = np.linalg.norm(d, axis=1) - radius[p[:, 0]] - radius[p[:, 1]]
    if len(gap) and gap.min() <= 0:
        raise ConfigError(f"planted bed: two particles at gap {gap.min():.3g} m (<= 0)")


PAIR_COLUMNS = 33
ATOM_COLUMNS = "id type radius mass x y z vx vy vz omegax omegay omegaz f_surfaceLiquidContent[0]"


def deck(spec: BedSpec, thermo: int = 1000) -> str:
    """The LIGGGHTS input of the pressing run."""
    m_f = spec.density * physics.particle_volume(spec.fine_diameter / 2)
    m_s = spec.density * physics.particle_volume(spec.seed_diameter / 2)
    material = BridgeModel.study()
    steps = int(round(spec.settle_time / spec.timestep))
    pair_cols = " ".join(f"c_pairs[{k}]" for k in range(1, PAIR_COLUMNS + 1))
    pair_fmt = " ".join(["%.17g"] * 12 + ["%.0f"] * 3 + ["%.17g"] * 18)
    atom_fmt = "%d %d " + " ".join(["%.17g"] * 12)
    return f"""\
# granuflow bench planted: {spec.describe()}
atom_style      granular
atom_modify     map array
boundary        p p f
newton          off
communicate     single vel yes
units           si
read_data       data.in
neighbor        2.5e-4 bin
neigh_modify    delay 0
# Table 3 material (1 fines, 2 seeds, 3 floor)
fix m1 all property/global youngsModulus peratomtype 5.7e6 5.7e6 5.7e6
fix m2 all property/global poissonsRatio peratomtype 0.3 0.3 0.3
fix m3 all property/global coefficientRestitution peratomtypepair 3 {" ".join(["0.2"] * 9)}
fix m4 all property/global coefficientFriction peratomtypepair 3 {" ".join(["0.5"] * 9)}
fix m5 all property/global coefficientRollingFriction peratomtypepair 3 {" ".join(["0.02"] * 9)}
fix l1 all property/global surfaceLiquidContentInitial scalar 0.0
fix l2 all property/global surfaceTension scalar {material.surface_tension:.17g}
fix l3 all property/global fluidViscosity scalar {material.viscosity:.17g}
fix l4 all property/global contactAngle peratomtype 0 0 0
fix l5 all property/global minSeparationDistanceRatio scalar {material.min_separation_ratio:.17g}
fix l6 all property/global maxSeparationDistanceRatio scalar {material.max_separation_ratio:.17g}
pair_style gran model hertz tangential history cohesion washino/capillary/viscous rolling_friction cdt
pair_coeff * *
timestep        1.0e-12
fix             integr all nve/sphere
compute         pairs all pair/gran/local pos vel id force force_normal force_tangential torque history contactArea delta
thermo_style    custom step atoms ke
thermo          {thermo}
thermo_modify   lost error norm no flush yes
run             0
# liquid can be set only after run 0; one step passes it on to ghost atoms (notes/liggghts.md)
variable        q atomfile liquid.txt
set             group all property/atom surfaceLiquidContent v_q
run             1
timestep        {spec.timestep:.17g}
fix             gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix             floor all wall/gran model hertz tangential history rolling_friction cdt primitive type 3 zplane 0.0
# drag = rate x mass on every particle: a falling cluster is not strained by it
fix             damp all viscous {spec.damping_rate * m_f:.17g} scale 2 {m_s / m_f:.17g}
fix             tcheck all check/timestep/gran {thermo} 0.2 0.1 error yes
run             {steps}
dump            atoms all custom 1 atoms.dump {ATOM_COLUMNS}
dump_modify     atoms sort id format "{atom_fmt}"
dump            pairs all local 1 pairs.dump {pair_cols}
dump_modify     pairs format "{pair_fmt}"
run             0
"""


def write_bed(bed: Bed, directory: str | Path) -> Path:
    """data.in, liquid.txt, truth.csv and in.planted in ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    spec, n = bed.spec, len(bed)
    top = max(2 * bed.height, bed.height + 0.005)
    types = np.where(bed.seed, 2, 1)
    lines = [f"granuflow planted bed {spec.name}\n\n{n} atoms\n3 atom types\n\n",
             f"0 {spec.box_side:.17g} xlo xhi\n0 {spec.box_side:.17g} ylo yhi\n0 {top:.17g} zlo zhi\n",
             "\nAtoms\n\n"]
    lines += [f"{k + 1} {types[k]} {2 * bed.radius[k]:.17g} {spec.density:.17g} "
              + " ".join(f"{c:.17g}" for c in bed.x[k]) + "\n" for k in range(n)]
    (directory / "data.in").write_text("".join(lines))
    (directory / "liquid.txt").write_text(f"# liquid\n{n}\n"
                                          + "".join(f"{k + 1} {bed.liquid[k]:.17g}\n" for k in range(n)))
    (directory / "truth.csv").write_text("id,granule\n" + "".join(f"{k + 1},{bed.truth[k]}\n" for k in range(n)))
    (directory / "in.planted").write_text(deck(spec))
    return directory


def build_bed(spec: BedSpec, directory: str | Path, np_: int = 1, launcher: str = "none") -> Path:
    """Grow, place and press one bed with LIGGGHTS in ``directory``; returns it (atoms.dump,
    pairs.dump, truth.csv)."""
    from granuflow.engine.launch import run_blocking

    bed = make_bed(spec)
    directory = write_bed(bed, directory)
    t0 = time.perf_counter()
    run_blocking("in.planted", directory, np=np_, launcher=launcher)
    log.info("bed %s: %d atoms pressed in %.1f s", spec.name, len(bed), time.perf_counter() - t0)
    return directory


def load_bed(directory: str | Path, model: BridgeModel | None = None):
    """(state, pair frame, truth per state row, bridge network from the pair dump) of a built bed."""
    directory = Path(directory)
    atoms = AtomDumpReader(directory / "atoms.dump")[-1]
    state = state_from_frame(atoms)
    pairs = PairDumpReader(directory / "pairs.dump").frame_at_step(state.timestep)
    check_pair_positions(pairs, atoms)
    table = np.loadtxt(directory / "truth.csv", delimiter=",", skiprows=1, dtype=np.int64, ndmin=2)
    truth = np.empty(len(state), np.int64)
    truth[state.rows_of(table[:, 0])] = table[:, 1]
    net = network_from_state(state, model or BridgeModel.study(), pairs)
    return state, pairs, truth, net


# ---------------------------------------------------------------- the benchmark
ZETAS = (0.0, 0.3, 0.6, 0.9)
GAMMAS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0)
#: CPM resolutions in units of two fines' contact capillary force 2 pi (r_f/2) gamma (pipeline's scale).
CPM_RESOLUTIONS = (0.001, 0.003, 0.01, 0.03, 0.1)


def bed_facts(state, truth, net) -> dict:
    """What the bed is: sizes, bridges inside / between planted granules, connectivity, the fastest
    particle (at rest?), the best ARI any bridge-network method can reach (ari_bound: components of
    the within-granule bridges; a planted granule its own bridges do not hold together cannot be
    found whole), and the particles that more bridge force ties to another planted granule than to
    their own (held_elsewhere; ari_majority: the truth with each of them moved to that granule)."""
    inside = truth[net.i] == truth[net.j]
    n = len(state)
    # bridge force of each particle to each planted granule: who holds it most?
    held = coo_matrix((np.r_[net.f_bridge, net.f_bridge], (np.r_[net.i, net.j], np.r_[truth[net.j], truth[net.i]])),
                      shape=(n, int(truth.max()) + 1)).toarray()
    own = held[np.arange(n), truth].copy()
    held[np.arange(n), truth] = -1.0
    elsewhere = held.max(axis=1) > own
    majority = np.where(elsewhere, held.argmax(axis=1), truth)
    comp = components(len(state), net.i, net.j)
    sizes = np.bincount(comp)
    reachable = components(len(state), net.i[inside], net.j[inside])
    return {"particles": len(state), "granules": int(truth.max()) + 1, "bridges": len(net),
            "between": int((~inside).sum()), "between_weight_share": float(
                net.f_bridge[~inside].sum() / max(net.f_bridge.sum(), 1e-300)),
            "largest_component": float(sizes.max() / len(state)), "components": int(np.sum(sizes > 1)),
            "singlets": int(np.sum(sizes == 1)),
            "v_max": float(np.sqrt(np.sum(state.v ** 2, axis=1)).max(initial=0.0)),
            "held_elsewhere": float(elsewhere.mean()), "ari_majority": ari(majority, truth), "ari_bound": ari(reachable, truth),
            "ari_components": ari(comp, truth)}


def score_bed(state, pairs, truth, net, *, weights=("bridge", "pair", "capillary"), zetas=ZETAS,
              gammas=GAMMAS, cpm=CPM_RESOLUTIONS, n_seeds: int = 3, seed: int = 0,
              model: BridgeModel | None = None, keep_labels: bool = False) -> list[dict]:
    """One row per (method, objective, param, weight): ARI mean and sd over Leiden seeds (one
    value for components), and the mean number of multi-particle granules found (with
    ``keep_labels``, also each run's labels)."""
    model = model or BridgeModel.study()
    r_f = float(state.radius.min())
    scale = float(physics.contact_capillary_force(r_f, r_f, model.surface_tension, model.theta))
    rows = []
    for kind in weights:
        wnet = with_weight(net, kind, pairs, state)
        unit = 1.0 if kind == "unit" else scale
        settings = ([("component", "", z, {"zeta": z}) for z in zetas]
                    + [("leiden", "modularity", g, {"resolution": g}) for g in gammas]
                    + [("leiden", "cpm", c, {"resolution": c, "objective": "cpm", "weight_scale": unit})
                       for c in cpm])
        for method, objective, param, args in settings:
            runs = [detect(wnet, method, positions=state.x, mass=state.mass, seed=s, **args).labels
                    for s in (range(seed, seed + n_seeds) if method == "leiden" else [seed])]
            scores = [ari(labels, truth) for labels in runs]
            found = [int(np.sum(np.bincount(labels) > 1)) for labels in runs]
            rows.append({"method": method, "objective": objective, "param": param, "weight": kind,
                         "ari": float(np.mean(scores)), "ari_sd": float(np.std(scores)),
                         "granules": float(np.mean(found)), **({"labels": runs} if keep_labels else {})})
    return rows


def _param_name(row) -> str:
    return {"": "zeta", "modularity": "gamma", "cpm": "CPM res."}[row["objective"]]


def run_benchmark(beds=None, workdir=None, out=None, *, weights=("bridge", "pair", "capillary"),
                  zetas=ZETAS, gammas=GAMMAS, cpm=CPM_RESOLUTIONS, n_seeds: int = 3, seed: int = 0,
                  build: bool = True) -> str:
    """Build (unless ``build`` is False: the bed directories exist) and score every bed; the
    markdown table, also written to ``out``. ``beds``: BedSpecs (default STANDARD_BEDS);
    ``workdir``: where bed directories go (default: a temporary directory, removed after)."""
    import shutil
    import tempfile

    if n_seeds < 1:
        raise ConfigError(f"n_seeds={n_seeds} must be >= 1")
    for kind in weights:
        if kind not in EDGE_WEIGHTS:
            raise ConfigError(f"edge weight '{kind}' unknown; use one of {', '.join(EDGE_WEIGHTS)}")
    beds = list(STANDARD_BEDS.values()) if beds is None else list(beds)
    temporary = workdir is None
    root = Path(tempfile.mkdtemp(prefix="granuflow-bench-planted-")) if temporary else Path(workdir)
    facts, scores = [], []
    try:
        for spec in beds:
            directory = root / spec.name
            if build:
                build_bed(spec, directory)
            state, pairs, truth, net = load_bed(directory)
            facts.append(bed_facts(state, truth, net))
            scores.append(score_bed(state, pairs, truth, net, weights=weights, zetas=zetas, gammas=gammas,
                                    cpm=cpm, n_seeds=n_seeds, seed=seed))
    finally:
        if temporary:
            shutil.rmtree(root, ignore_errors=True)
    text = format_table(beds, facts, scores, n_seeds, seed)
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
    return text


def format_table(beds, facts, scores, n_seeds, seed) -> str:
    lines = ["# granuflow bench planted: ARI of detected granules against planted ones", "",
             "| bed | built as | particles | planted granules | bridges | between granules | their share of "
             "the bridge force | largest component | v_max [m/s] | held elsewhere | ARI majority | ARI bound | "
             "ARI of all components |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for spec, f in zip(beds, facts):
        lines.append(f"| {spec.name} | {spec.describe()} | {f['particles']} | {f['granules']} | {f['bridges']} | "
                     f"{f['between']} | {f['between_weight_share']:.3f} | {f['largest_component']:.3f} | "
                     f"{f['v_max']:.2g} | {f['held_elsewhere']:.3f} | {f['ari_majority']:.3f} | "
                     f"{f['ari_bound']:.3f} | {f['ari_components']:.3f} |")
    lines += ["", "Held elsewhere: fraction of particles with more bridge force (|F_cap + F_visc|) to another planted "
              "granule than to their own; ARI majority: the truth with each of them moved there. "
              "ARI bound: components of the bridges inside planted granules (what a perfect cut reaches). "
              f"Leiden: mean ± sd of seeds {seed}..{seed + n_seeds - 1} (igraph, iterations auto); "
              "(n): multi-particle granules found (planted: see above). CPM resolution in units of two fines' "
              "contact capillary force (unit weight: in bridges).", "",
              "| method | param | weight | " + " | ".join(s.name for s in beds) + " | mean |",
              "|---|---:|---|" + "---:|" * (len(beds) + 1)]
    for k, row in enumerate(scores[0]):
        cells = []
        for bed_rows in scores:
            r = bed_rows[k]
            sd = f" ± {r['ari_sd']:.2f}" if r["method"] == "leiden" and n_seeds > 1 else ""
            cells.append(f"{r['ari']:.3f}{sd} ({r['granules']:.0f})")
        mean = np.mean([bed_rows[k]["ari"] for bed_rows in scores])
        method = "component" if row["method"] == "component" else f"leiden {row['objective']}"
        lines.append(f"| {method} | {_param_name(row)} {row['param']:g} | {row['weight']} | "
                     + " | ".join(cells) + f" | {mean:.3f} |")
    return "\n".join(lines) + "\n"
