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
    def build(cls, net: BridgeNetwork, positions: np.ndarray | None = None) -> "LeidenGraph":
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
        return cls(g, np.asarray(net.weight, float).tolist(), new_id)


def _check_leiden(backend: str, resolution: float) -> None:
    if backend not in BACKENDS:
        raise ConfigError(f"Leiden backend '{backend}' unknown; use one of {', '.join(BACKENDS)}")
    if resolution <= 0:
        raise ConfigError(f"resolution={resolution} must be > 0")


def leiden_labels(lg: LeidenGraph, resolution=1.0, seed=0, backend="igraph", n_iterations=2):
    """Modularity communities (the study's Eq. with P_ij = k_i k_j / 2m and resolution gamma)
    by Leiden (``n_iterations`` an int, see resolve_iterations); returns (labels per node of
    ``lg.graph``, modularity). Deterministic for a given seed."""
    _check_leiden(backend, resolution)
    g, w = lg.graph, lg.weights
    if backend == "igraph":
        import igraph

        random.seed(seed)  # igraph's community_leiden takes no seed: it draws from Python's random
        # the C call returns its quality: with normalize_resolution it is the modularity (checked
        # against Graph.modularity in the tests), so it need not be computed again
        membership, quality = igraph.GraphBase.community_leiden(
            g, edge_weights=w, resolution=resolution, normalize_resolution=True, n_iterations=n_iterations)
        return np.asarray(membership), float(quality) if len(w) else 0.0
    import leidenalg

    part = leidenalg.find_partition(g, leidenalg.RBConfigurationVertexPartition, weights=w,
                                    resolution_parameter=resolution, seed=seed, n_iterations=n_iterations)
    labels = np.asarray(part.membership)
    quality = g.modularity(labels.tolist(), weights=w, resolution=resolution) if len(w) else 0.0
    return labels, float(quality)


def leiden_granules(net: BridgeNetwork, resolution: float = 1.0, seed: int = 0, backend: str = "igraph",
                    n_iterations="auto", positions: np.ndarray | None = None, mass=None,
                    graph: LeidenGraph | None = None) -> Partition:
    """Leiden communities on the weighted bridge graph; ``positions`` enable Morton renumbering
    (or pass ``graph``, a LeidenGraph of this network, to reuse it)."""
    _check_leiden(backend, resolution)
    setting, n_iterations = n_iterations, resolve_iterations(n_iterations, len(net))
    lg = graph or LeidenGraph.build(net, positions)
    labels, q = leiden_labels(lg, resolution, seed, backend, n_iterations)
    if lg.new_id is not None:
        labels = labels[lg.new_id]
    return Partition(relabel(labels, mass), "leiden", f"gamma={resolution:g}",
                     {"resolution": resolution, "seed": seed, "backend": backend,
                      "n_iterations": n_iterations, "iterations_setting": setting, "modularity": q})


def nmi(a: np.ndarray, b: np.ndarray) -> float:
    """Normalised mutual information of two labelings (igraph, Danon et al. 2005)."""
    import igraph

    return float(igraph.compare_communities(a.tolist(), b.tolist(), method="nmi"))


def consensus_granules(net: BridgeNetwork, runs: list[Partition], mass=None) -> Partition:
    """Consensus of several seeded runs: keep a bridge if its ends share a granule in more than
    half the runs; granules = components. Records the pairwise seed-to-seed NMI."""
    together = np.zeros(len(net), int)
    for run in runs:
        together += run.labels[net.i] == run.labels[net.j]
    keep = together * 2 > len(runs)
    labels = relabel(components(net.n_particles, net.i[keep], net.j[keep]), mass)
    pairs = [nmi(a.labels, b.labels) for k, a in enumerate(runs) for b in runs[k + 1:]]
    info = dict(runs[0].info)
    info.update({"seeds": [r.info["seed"] for r in runs], "modularity_per_seed": [r.info["modularity"] for r in runs],
                 "nmi_pairwise_mean": float(np.mean(pairs)) if pairs else 1.0,
                 "nmi_pairwise_min": float(np.min(pairs)) if pairs else 1.0,
                 "nmi_consensus_vs_seed": [nmi(labels, r.labels) for r in runs]})
    info.pop("seed", None)
    info.pop("modularity", None)
    return Partition(labels, runs[0].method, runs[0].param, info)


def detect(net: BridgeNetwork, method: str, *, zeta=0.6, resolution=1.0, seed=0, n_seeds=1,
           backend="igraph", n_iterations="auto", positions=None, mass=None) -> Partition:
    """One entry point for the CLI: 'component' or 'leiden' (several seeds -> consensus)."""
    if method == "component":
        return component_granules(net, zeta, mass)
    if method != "leiden":
        raise ConfigError(f"granule method '{method}' unknown; use component or leiden")
    if n_seeds < 1:
        raise ConfigError(f"n_seeds={n_seeds} must be >= 1")
    _check_leiden(backend, resolution)
    graph = LeidenGraph.build(net, positions)  # one graph for every seed
    runs = [leiden_granules(net, resolution, seed + k, backend, n_iterations, mass=mass, graph=graph)
            for k in range(n_seeds)]
    return runs[0] if n_seeds == 1 else consensus_granules(net, runs, mass)
