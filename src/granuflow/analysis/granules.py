"""Granules as groups of the bridge graph: components after a weight threshold, or Leiden communities.

Both return a ``Partition``: one label per particle (row of the state), granule ids
0..G-1 ordered by decreasing mass (ties: smallest member row), so that ids are
deterministic and granule 0 is the largest. Particles without a bridge are singlets.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from granuflow.analysis.bridges import BridgeNetwork
from granuflow.errors import ConfigError

BACKENDS = ("igraph", "leidenalg")
#: Leiden's objective: modularity (the study's; its communities can grow with the network, Fortunato
#: and Barthelemy 2007) or the constant Potts model (CPM, resolution-limit-free: a community holds
#: while its bridge weight per particle pair exceeds the resolution, in units of the weight scale).
OBJECTIVES = ("modularity", "cpm")
#: Default resolution per objective. CPM 0.01 (a bridge weight per pair, in two fines' contact capillary
#: forces): size-independent d50 and planted ARI 0.86-0.90 at 1-9x the bed (docs/bench/size_independence.md);
#: at 1 it leaves ~95 % of the particles single.
DEFAULT_RESOLUTION = {"modularity": 1.0, "cpm": 0.01}
#: Partition.param prefix per objective.
_SYMBOL = {"modularity": "gamma", "cpm": "cpm"}

#: ``n_iterations="auto"``: 2 Leiden iterations (leidenalg's default), 1 above this many bridges.
#: Measured (``granuflow bench leiden``, README): at 1e6 particles the second iteration costs ~2 s
#: (of a 12 s analysis) and moves the GSD less than changing the seed does; on the study's beds
#: (1e4 particles) it costs milliseconds and cuts the seed-to-seed scatter by a quarter.
AUTO_ONE_ITERATION_EDGES = 1_000_000


def resolve_iterations(n_iterations, n_edges: int) -> int:
    """The Leiden iteration count for a setting (an int, or "auto") on a graph of n_edges."""
    if n_iterations == "auto":
        return 1 if n_edges > AUTO_ONE_ITERATION_EDGES else 2
    try:
        value = int(n_iterations)
    except (TypeError, ValueError):
        value = 0
    if value < -1 or value == 0 or str(value) != str(n_iterations).strip():
        raise ConfigError(f"Leiden iterations '{n_iterations}' not allowed; allowed: auto, -1 (until stable) "
                          "or an integer >= 1")
    return value


@dataclass
class Partition:
    """Granule label per particle, the method that made it and what it measured."""

    labels: np.ndarray
    method: str
    param: str
    info: dict = field(default_factory=dict)

    @property
    def n_granules(self) -> int:
        return int(self.labels.max(initial=-1)) + 1


def relabel(labels: np.ndarray, mass: np.ndarray | None = None) -> np.ndarray:
    """Labels renumbered 0..G-1 by decreasing granule mass (or size), ties by first member row."""
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    weight = np.bincount(inverse, weights=mass) if mass is not None else np.bincount(inverse).astype(float)
    order = np.lexsort((first, -weight))  # heaviest first, then by first row
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse]


def components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected-component label per node (scipy csgraph; 3-4x faster than igraph here)."""
    graph = coo_matrix((np.ones(len(i), np.int8), (i, j)), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def strongest_edges(weight: np.ndarray, zeta: float) -> np.ndarray:
    """Indices of the edges left after dropping the weakest fraction ``zeta`` (ties: stable order)."""
    if not 0.0 <= zeta < 1.0:
        raise ConfigError(f"zeta={zeta:g} must be in [0, 1)")
    drop = int(np.floor(zeta * len(weight)))
    weight = np.asarray(weight)
    if drop == 0:
        return np.arange(len(weight))
    if weight.dtype.kind != "f" or np.isnan(weight).any():
        return np.sort(np.argsort(weight, kind="stable")[drop:])
    # the same edges as the stable argsort, without sorting: the drop-th smallest weight t is
    # the threshold; of the edges at exactly t, the first ones (by index) are dropped
    t = np.partition(weight, drop - 1)[drop - 1]
    below = int(np.count_nonzero(weight < t))
    keep = weight > t
    at = np.flatnonzero(weight == t)
    keep[at[drop - below:]] = True
    return np.flatnonzero(keep)


def component_granules(net: BridgeNetwork, zeta: float = 0.6, mass=None) -> Partition:
    """The study's component detection: drop the weakest zeta of bridges, granules = components."""
    keep = strongest_edges(net.weight, zeta)
    labels = components(net.n_particles, net.i[keep], net.j[keep])
    threshold = float(net.weight[keep].min()) if len(keep) else 0.0
    return Partition(relabel(labels, mass), "component", f"zeta={zeta:g}",
                     {"zeta": zeta, "threshold_force_N": threshold, "edges_kept": int(len(keep))})


def morton_order(x: np.ndarray, bits: int = 10) -> np.ndarray:
    """Node order along a Z-order curve of the positions: neighbours get near ids, which makes
    igraph's Leiden ~1.4x faster on a million particles (see the analysis notes)."""
    if len(x) == 0:
        return np.zeros(0, np.int64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    q = ((x - lo) / np.where(hi > lo, hi - lo, 1.0) * (2**bits - 1)).astype(np.uint64)
    if bits == 10:  # spread each axis' bits to every third position ("magic numbers"): same code
        code = np.zeros(len(x), np.uint64)
        for axis in range(3):
            v = q[:, axis] & np.uint64(0x3FF)
            for shift, mask in ((16, 0x30000FF), (8, 0x300F00F), (4, 0x30C30C3), (2, 0x9249249)):
                v = (v | (v << np.uint64(shift))) & np.uint64(mask)
            code |= v << np.uint64(axis)
        if len(x) < 2**34:  # code < 2^30: code * 2^34 + row is unique and sorts as (code, row), so a
            # plain sort of the keys (not an argsort) gives the stable order in its low bits
            key = code << np.uint64(34)
            key |= np.arange(len(x), dtype=np.uint64)
            key.sort()
            key &= np.uint64(2**34 - 1)
            return key.astype(np.int64)
        return np.argsort(code, kind="stable")
    code = np.zeros(len(x), np.uint64)
    for b in range(bits):
        for axis in range(3):
            code |= ((q[:, axis] >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b + axis)
    return np.argsort(code, kind="stable")


@dataclass
class LeidenGraph:
    """The weighted bridge graph as igraph takes it, built once for every seed: with positions,
    nodes are renumbered along a Morton curve (``new_id[row]``), which makes Leiden ~1.4x faster."""

    graph: object
    weights: list
    new_id: np.ndarray | None = None

    @classmethod
    def build(cls, net: BridgeNetwork, positions: np.ndarray | None = None, weight_scale: float = 1.0
              ) -> "LeidenGraph":
        """``weight_scale`` [N]: edge weights in its units (CPM's resolution is a weight density;
        modularity does not depend on it)."""
        import igraph  # imported late: it takes ~0.7 s (it loads matplotlib)

        i, j, new_id = net.i, net.j, None
        if positions is not None:
            order = morton_order(positions)
            new_id = np.empty(net.n_particles, np.int64)
            new_id[order] = np.arange(net.n_particles)
            i, j = new_id[i], new_id[j]
        g = igraph.Graph(n=net.n_particles)
        # a zip of Python ints: the fastest edge input of the (limited-API) igraph wheels, ~2x
        # an (m, 2) ndarray and ~4x Graph(n, edges=ndarray); same edges in the same order
        g.add_edges(zip(np.asarray(i).tolist(), np.asarray(j).tolist()))
        weights = np.asarray(net.weight, float) if weight_scale == 1.0 else np.asarray(net.weight, float) / weight_scale
        return cls(g, weights.tolist(), new_id)

    def subgraph(self, edges: np.ndarray, weights: np.ndarray) -> LeidenGraph:
        """Only the given bridges (increasing indices), with new weights; every node stays, in the
        same numbering. igraph's C copy keeps the edge order, so weights[k] belongs to edges[k]."""
        g = self.graph.subgraph_edges(np.asarray(edges).tolist(), delete_vertices=False)
        return LeidenGraph(g, np.asarray(weights, float).tolist(), self.new_id)

    def rows(self, labels: np.ndarray) -> np.ndarray:
        """Labels per graph node -> labels per particle row (undoes the Morton renumbering)."""
        return labels if self.new_id is None else labels[self.new_id]

    def nodes(self, labels: np.ndarray) -> np.ndarray:
        """Labels per particle row -> labels per graph node."""
        if self.new_id is None:
            return labels
        out = np.empty_like(labels)
        out[self.new_id] = labels
        return out


def _check_leiden(backend: str, resolution: float, objective: str = "modularity") -> None:
    if backend not in BACKENDS:
        raise ConfigError(f"Leiden backend '{backend}' unknown; use one of {', '.join(BACKENDS)}")
    if objective not in OBJECTIVES:
        raise ConfigError(f"Leiden objective '{objective}' unknown; use one of {', '.join(OBJECTIVES)}")
    if resolution <= 0:
        raise ConfigError(f"resolution={resolution} must be > 0")


def leiden_labels(lg: LeidenGraph, resolution=1.0, seed=0, backend="igraph", n_iterations=2, objective="modularity"):
    """Communities by Leiden (``n_iterations`` an int, see resolve_iterations) of ``objective``:
    modularity (the study's Eq. with P_ij = k_i k_j / 2m and resolution gamma) or CPM
    (sum of internal weights minus resolution x n_c (n_c - 1) / 2 per community); returns (labels
    per node of ``lg.graph``, the objective's quality). Deterministic for a given seed."""
    _check_leiden(backend, resolution, objective)
    g, w = lg.graph, lg.weights
    if backend == "igraph":
        import igraph

        random.seed(seed)  # igraph's community_leiden takes no seed: it draws from Python's random
        # the C call returns its quality: with normalize_resolution it is the modularity (checked
        # against Graph.modularity in the tests), so it need not be computed again
        membership, quality = igraph.GraphBase.community_leiden(
            g, edge_weights=w, resolution=resolution, normalize_resolution=objective == "modularity",
            n_iterations=n_iterations)
        return np.asarray(membership), float(quality) if len(w) else 0.0
    import leidenalg

    kind = leidenalg.RBConfigurationVertexPartition if objective == "modularity" else leidenalg.CPMVertexPartition
    part = leidenalg.find_partition(g, kind, weights=w, resolution_parameter=resolution, seed=seed,
                                    n_iterations=n_iterations)
    labels = np.asarray(part.membership)
    return labels, _quality(lg, labels, resolution, objective, rows=False)


def _quality(lg: LeidenGraph, labels: np.ndarray, resolution: float, objective: str, rows: bool = True) -> float:
    """The objective's value of labels (per particle row, or per graph node with rows=False)."""
    if not lg.weights:
        return 0.0
    nodes = (lg.nodes(labels) if rows else labels).tolist()
    if objective == "modularity":
        return float(lg.graph.modularity(nodes, weights=lg.weights, resolution=resolution))
    nodes = np.asarray(nodes)
    edges = np.asarray(lg.graph.get_edgelist())
    inside = nodes[edges[:, 0]] == nodes[edges[:, 1]]
    size = np.bincount(nodes).astype(float)
    return float(np.sum(np.asarray(lg.weights)[inside]) - resolution * np.sum(size * (size - 1) / 2))


def leiden_granules(net: BridgeNetwork, resolution: float = 1.0, seed: int = 0, backend: str = "igraph",
                    n_iterations="auto", positions: np.ndarray | None = None, mass=None,
                    graph: LeidenGraph | None = None, objective: str = "modularity",
                    weight_scale: float = 1.0) -> Partition:
    """Leiden communities on the weighted bridge graph; ``positions`` enable Morton renumbering
    (or pass ``graph``, a LeidenGraph of this network built with the same weight_scale, to reuse it)."""
    _check_leiden(backend, resolution, objective)
    setting, n_iterations = n_iterations, resolve_iterations(n_iterations, len(net))
    lg = graph or LeidenGraph.build(net, positions, weight_scale)
    labels, q = leiden_labels(lg, resolution, seed, backend, n_iterations, objective)
    labels = lg.rows(labels)
    info = {"resolution": resolution, "objective": objective, "seed": seed, "backend": backend,
            "n_iterations": n_iterations, "iterations_setting": setting, "quality": q}
    if objective == "modularity":
        info["modularity"] = q
    else:
        info["weight_scale_N"] = weight_scale
    return Partition(relabel(labels, mass), "leiden", f"{_SYMBOL[objective]}={resolution:g}", info)


def nmi(a: np.ndarray, b: np.ndarray) -> float:
    """Normalised mutual information of two labelings (igraph, Danon et al. 2005)."""
    import igraph

    return float(igraph.compare_communities(a.tolist(), b.tolist(), method="nmi"))


#: Consensus clustering defaults: a bridge enters the re-detection graph if its ends share a
#: granule in at least CONSENSUS_TAU of the partitions; at most CONSENSUS_MAX_ROUNDS rounds.
#: Measured (docs/bench/leiden_consensus.md): planted graphs agree after 1-3 rounds; the synthetic
#: packing, 3 seeds, after 3-4 rounds (2e4 particles), 4-6 (1e5), 5 (3e5), 5 seeds after 7 and 9:
#: each round leaves 4-8x fewer contested bridges, down to a tail of some tens. tau 0.7 (unanimity
#: for 3 seeds) shatters the packing into ~10x more granules; tau 0.3 changes little.
CONSENSUS_TAU = 0.5
CONSENSUS_MAX_ROUNDS = 10


def co_association(net: BridgeNetwork, labelings) -> np.ndarray:
    """Per bridge, the fraction of the labelings in which its two ends share a group."""
    together = np.zeros(len(net))
    for labels in labelings:
        together += labels[net.i] == labels[net.j]
    return together / len(labelings)


def derived_seed(seeds, round_: int, run: int) -> int:
    """The seed of re-detection ``run`` in consensus ``round_``: a hash of all the given seeds, so it
    repeats for the same seeds; consecutive seeds (seed + k) would repeat the input runs instead."""
    entropy = [int(s) % 2**64 for s in seeds] + [round_, run]
    return int(np.random.SeedSequence(entropy).generate_state(1, np.uint32)[0] >> 1)  # < 2^31: a C int


def _all_equal(labelings) -> bool:
    first = relabel(labelings[0])  # relabel is canonical: equal partitions give equal arrays
    return all(np.array_equal(first, relabel(labels)) for labels in labelings[1:])


def _largest_fraction(labels: np.ndarray, mass) -> float:
    weight = np.bincount(labels, weights=mass)
    return float(weight.max(initial=0.0) / weight.sum()) if len(weight) else 0.0


def consensus_granules(net: BridgeNetwork, runs: list[Partition], mass=None, *, graph: LeidenGraph | None = None,
                       tau: float = CONSENSUS_TAU, max_rounds: int = CONSENSUS_MAX_ROUNDS,
                       weighted: bool = True) -> Partition:
    """Consensus of several seeded Leiden runs by consensus clustering (Lancichinetti and Fortunato,
    Sci. Rep. 2:336, 2012) on the bridges.

    A round weights each bridge by the fraction of the current partitions that put its ends in one
    granule (times the bridge's own weight if ``weighted``), drops bridges below ``tau`` and at 0,
    and re-detects on what is left with the runs' Leiden settings, once per run (seeds from
    derived_seed). Rounds repeat until the partitions agree; that partition is the consensus (runs
    that agree already are it, after 0 rounds). Still disagreeing after ``max_rounds``: the current
    partition of highest modularity (``consensus_converged`` False) - one Leiden result, nothing
    joined across partitions, and after some rounds the others differ on a few bridges only.

    The rule it replaces, components of the bridges kept by a majority, chains majority bridges
    across the borders that each run respects: one granule of ~all the bed. ``weighted`` because on
    planted granules it gains more ARI over the single runs than the bare fraction and is less often
    below them (docs/bench/leiden_consensus.md). ``graph``: the LeidenGraph the runs used (its Morton
    order is kept), else one is built. Records the seed-to-seed NMI, the consensus-to-seed NMI, the
    bridges still contested (0 < fraction < 1) before each round and at the end, and the largest
    granule's mass fraction (particle fraction without ``mass``) of every run and of the consensus."""
    if not runs:
        raise ValueError("consensus of no runs")
    if not 0.0 <= tau <= 1.0:
        raise ConfigError(f"tau={tau:g} must be in [0, 1]")
    if max_rounds < 0:
        raise ConfigError(f"max_rounds={max_rounds} must be >= 0")
    settings = {(r.info["resolution"], r.info["backend"], r.info["n_iterations"], r.info["objective"],
                 r.info.get("weight_scale_N", 1.0)) for r in runs}
    if len(settings) > 1:
        raise ValueError(f"runs with different Leiden settings (resolution, backend, iterations, objective): {settings}")
    resolution, backend, n_iterations, objective, scale = settings.pop()
    seeds = [r.info["seed"] for r in runs]
    lg = graph or LeidenGraph.build(net, weight_scale=scale)
    weight = np.asarray(lg.weights, float)  # in the graph's units, the order of net's bridges
    labelings, rounds, contested = [r.labels for r in runs], 0, []
    while True:
        fraction = co_association(net, labelings)
        contested.append(int(np.count_nonzero((fraction > 0) & (fraction < 1))))
        converged = _all_equal(labelings)
        if converged or rounds == max_rounds:
            break
        rounds += 1
        keep = np.flatnonzero((fraction >= tau) & (fraction > 0))
        sub = lg.subgraph(keep, fraction[keep] * weight[keep] if weighted else fraction[keep])
        labelings = [sub.rows(leiden_labels(sub, resolution, derived_seed(seeds, rounds, k), backend, n_iterations,
                                            objective)[0]) for k in range(len(runs))]
    quality = [_quality(lg, labels, resolution, objective) for labels in labelings[:1 if converged else None]]
    best = int(np.argmax(quality))
    labels = relabel(labelings[best], mass)
    pairs = [nmi(a.labels, b.labels) for k, a in enumerate(runs) for b in runs[k + 1:]]
    info = dict(runs[0].info)
    info.update({"seeds": seeds, "quality_per_seed": [r.info["quality"] for r in runs],
                 "nmi_pairwise_mean": float(np.mean(pairs)) if pairs else 1.0,
                 "nmi_pairwise_min": float(np.min(pairs)) if pairs else 1.0,
                 "nmi_consensus_vs_seed": [nmi(labels, r.labels) for r in runs],
                 "consensus": "lancichinetti-fortunato", "consensus_tau": tau, "consensus_weighted": weighted,
                 "consensus_rounds": rounds, "consensus_max_rounds": max_rounds, "consensus_converged": converged,
                 "consensus_contested_bridges": contested,
                 "consensus_fallback": None if converged else
                 f"highest-{objective} partition of {'round ' + str(rounds) if rounds else 'the seeds'}",
                 "quality_consensus": quality[best],
                 "largest_granule_mass_fraction_per_seed": [_largest_fraction(r.labels, mass) for r in runs],
                 "largest_granule_mass_fraction_consensus": _largest_fraction(labels, mass)})
    if objective == "modularity":
        info.update(modularity_per_seed=info["quality_per_seed"], modularity_consensus=quality[best])
    for key in ("seed", "modularity", "quality"):
        info.pop(key, None)
    return Partition(labels, runs[0].method, runs[0].param, info)


def detect(net: BridgeNetwork, method: str, *, zeta=0.6, resolution=1.0, seed=0, n_seeds=1,
           backend="igraph", n_iterations="auto", positions=None, mass=None, objective="modularity",
           weight_scale=1.0) -> Partition:
    """One entry point for the CLI: 'component' or 'leiden' (several seeds -> consensus)."""
    if method == "component":
        return component_granules(net, zeta, mass)
    if method != "leiden":
        raise ConfigError(f"granule method '{method}' unknown; use component or leiden")
    if n_seeds < 1:
        raise ConfigError(f"n_seeds={n_seeds} must be >= 1")
    _check_leiden(backend, resolution, objective)
    graph = LeidenGraph.build(net, positions, weight_scale)  # one graph for every seed
    runs = [leiden_granules(net, resolution, seed + k, backend, n_iterations, mass=mass, graph=graph,
                            objective=objective, weight_scale=weight_scale) for k in range(n_seeds)]
    return runs[0] if n_seeds == 1 else consensus_granules(net, runs, mass, graph=graph)
