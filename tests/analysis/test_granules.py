"""Granule detection: components on a hand-made graph; Leiden separates planted groups."""

import itertools

import numpy as np
import pytest

from granuflow.analysis.bridges import BridgeNetwork
from granuflow.analysis.granules import (
    LeidenGraph,
    component_granules,
    components,
    consensus_granules,
    detect,
    leiden_granules,
    morton_order,
    relabel,
)
from granuflow.errors import ConfigError


def network(n, edges, weights):
    e = np.array(edges, np.int64).reshape(-1, 2)
    w = np.asarray(weights, float)
    z = np.zeros(len(w))
    return BridgeNetwork(n, e[:, 0], e[:, 1], e[:, 0] + 1, e[:, 1] + 1, z, w, z, z, w)


def test_components_on_hand_made_graph():
    # 0-1-2 strong chain, 2-3 weak, 3-4 strong; 5 isolated; 6-7 medium
    net = network(8, [(0, 1), (1, 2), (2, 3), (3, 4), (6, 7)], [5.0, 4.0, 1.0, 6.0, 2.0])
    p = component_granules(net, zeta=0.0)
    assert p.n_granules == 3  # {0..4}, {6,7}, {5}
    assert len(set(p.labels[:5])) == 1 and p.labels[6] == p.labels[7] != p.labels[0]
    p = component_granules(net, zeta=0.2)  # drops the weakest 1 of 5 edges: 2-3
    groups = {frozenset(np.flatnonzero(p.labels == g)) for g in range(p.n_granules)}
    assert groups == {frozenset({0, 1, 2}), frozenset({3, 4}), frozenset({5}), frozenset({6, 7})}
    assert p.labels[0] == 0  # largest granule first
    assert p.info["threshold_force_N"] == 2.0 and p.info["edges_kept"] == 4
    p = component_granules(net, zeta=0.4)  # also drops 6-7
    assert p.n_granules == 5
    with pytest.raises(ConfigError, match=r"zeta=1 must be in \[0, 1\)"):
        component_granules(net, zeta=1.0)


def planted_groups(n_groups=4, size=12, bridges=2, seed=0):
    """Dense groups (all pairs bonded, weights ~1) joined in a ring by a few equally strong bridges,
    plus three unbonded particles."""
    rng = np.random.default_rng(seed)
    edges, truth = [], []
    for g in range(n_groups):
        nodes = range(g * size, (g + 1) * size)
        edges += list(itertools.combinations(nodes, 2))
        truth += [g] * size
    for g in range(n_groups):
        a, b = g * size, ((g + 1) % n_groups) * size
        edges += [(a + k, b + size - 1 - k) for k in range(bridges)]
    n = n_groups * size + 3
    truth += [n_groups, n_groups + 1, n_groups + 2]
    return network(n, edges, rng.uniform(0.8, 1.2, len(edges))), np.array(truth)


def same_partition(a, b):
    return len(set(zip(a, b))) == len(set(a)) == len(set(b))


@pytest.mark.parametrize("backend", ["igraph", "leidenalg"])
def test_leiden_recovers_planted_groups_that_components_merge(backend):
    net, truth = planted_groups()
    comp = component_granules(net, zeta=0.0)
    assert comp.n_granules == 4  # one merged granule + three singlets
    leiden = leiden_granules(net, resolution=1.0, seed=3, backend=backend)
    assert same_partition(leiden.labels, truth)
    assert leiden.info["modularity"] > 0.6
    assert leiden.info["backend"] == backend


def test_leiden_is_deterministic_and_consensus_reports_nmi():
    net, truth = planted_groups(n_groups=6, size=10, bridges=3, seed=1)
    a = detect(net, "leiden", resolution=1.0, seed=11)
    b = detect(net, "leiden", resolution=1.0, seed=11)
    np.testing.assert_array_equal(a.labels, b.labels)
    cons = detect(net, "leiden", resolution=1.0, seed=11, n_seeds=3)
    assert same_partition(cons.labels, truth)
    assert cons.info["seeds"] == [11, 12, 13]
    assert cons.info["nmi_pairwise_mean"] == pytest.approx(1.0)
    assert cons.info["consensus_rounds"] == 0 and cons.info["consensus_converged"]  # the runs agree: no re-detection
    # a higher resolution splits the planted groups further
    fine = detect(net, "leiden", resolution=8.0, seed=11)
    assert fine.n_granules > cons.n_granules


def test_morton_renumbering_keeps_the_partition():
    net, truth = planted_groups()
    positions = np.random.default_rng(2).random((net.n_particles, 3))
    p = leiden_granules(net, resolution=1.0, seed=5, positions=positions)
    assert same_partition(p.labels, truth)
    order = morton_order(positions)
    assert sorted(order) == list(range(net.n_particles))


def test_relabel_orders_by_mass_then_first_row():
    labels = np.array([7, 7, 3, 9, 9, 9, 3])
    mass = np.array([1.0, 1.0, 5.0, 0.1, 0.1, 0.1, 0.0])
    np.testing.assert_array_equal(relabel(labels, mass), [1, 1, 0, 2, 2, 2, 0])
    np.testing.assert_array_equal(relabel(labels), [1, 1, 2, 0, 0, 0, 2])  # tie 7 vs 3: first row wins


def test_unknown_method_and_backend():
    net, _ = planted_groups()
    with pytest.raises(ConfigError, match="granule method 'louvain' unknown"):
        detect(net, "louvain")
    with pytest.raises(ConfigError, match="Leiden backend 'nx' unknown"):
        detect(net, "leiden", backend="nx")


def test_reported_modularity_is_igraphs_modularity_of_the_labels():
    import igraph

    net, _ = planted_groups(n_groups=5, size=9, bridges=4, seed=2)
    for gamma in (0.5, 1.0, 2.0):
        p = leiden_granules(net, resolution=gamma, seed=1)
        g = igraph.Graph(n=net.n_particles, edges=np.c_[net.i, net.j].tolist())
        expected = g.modularity(p.labels.tolist(), weights=net.weight.tolist(), resolution=gamma)
        assert p.info["modularity"] == pytest.approx(expected, rel=1e-12, abs=1e-14)


def test_iteration_setting_auto_and_explicit(monkeypatch):
    from granuflow.analysis import granules

    net, truth = planted_groups()
    assert granules.resolve_iterations("auto", 10) == 2
    assert granules.resolve_iterations("auto", granules.AUTO_ONE_ITERATION_EDGES + 1) == 1
    assert granules.resolve_iterations(-1, 10) == -1 and granules.resolve_iterations("3", 10) == 3
    for bad in (0, -2, "two", 1.5):
        with pytest.raises(ConfigError, match=f"Leiden iterations '{bad}' not allowed; allowed: auto"):
            granules.resolve_iterations(bad, 10)
    p = leiden_granules(net, seed=3)
    assert p.info["n_iterations"] == 2 and p.info["iterations_setting"] == "auto"
    monkeypatch.setattr(granules, "AUTO_ONE_ITERATION_EDGES", 10)  # this graph now counts as large
    p = leiden_granules(net, seed=3)
    assert p.info["n_iterations"] == 1 and same_partition(p.labels, truth)


def lattice_bed(m=10, seed=0):
    """A dense wet bed without granules: every particle bonded to its 6 cubic-lattice neighbours,
    lognormal bridge forces. Where Leiden draws its borders depends on the seed."""
    rng = np.random.default_rng(seed)
    idx = np.arange(m**3).reshape(m, m, m)
    i = np.concatenate([idx[:-1].ravel(), idx[:, :-1].ravel(), idx[:, :, :-1].ravel()])
    j = np.concatenate([idx[1:].ravel(), idx[:, 1:].ravel(), idx[:, :, 1:].ravel()])
    return network(m**3, np.c_[i, j], rng.lognormal(0.0, 1.0, len(i)))


def planted_grid(k=100, sizes=(8, 40), p_in=0.4, touching=8.0, seed=0):
    """k granules (random bonds within, weights ~1) on a square grid, each touching its grid
    neighbours through Poisson(touching) bridges as strong as its own: Leiden's runs disagree."""
    rng = np.random.default_rng(seed)
    size = rng.integers(sizes[0], sizes[1] + 1, k)
    start = np.r_[0, np.cumsum(size)]
    edges = []
    for g in range(k):
        a, b = np.triu_indices(size[g], 1)
        bonded = rng.random(len(a)) < p_in
        edges.append(start[g] + np.c_[a[bonded], b[bonded]])
    side = int(np.ceil(np.sqrt(k)))
    for g in range(k):
        for h in (g + 1 if g % side + 1 < side else k, g + side):
            if h < k:
                n_b = rng.poisson(touching)
                edges.append(np.c_[start[g] + rng.integers(0, size[g], n_b), start[h] + rng.integers(0, size[h], n_b)])
    e = np.unique(np.sort(np.vstack(edges), axis=1), axis=0)  # one bridge per pair
    return network(start[-1], e, rng.uniform(0.5, 1.5, len(e))), np.repeat(np.arange(k), size)


def largest(labels):
    return np.bincount(labels).max()


def ari(a, b):
    """Adjusted Rand index (Hubert and Arabie 1985) of two labelings."""
    import igraph

    return igraph.compare_communities(a.tolist(), b.tolist(), method="adjusted_rand")


@pytest.mark.parametrize("backend", ["igraph", "leidenalg"])
def test_consensus_does_not_join_granules_that_no_run_joined(backend):
    net = lattice_bed()
    runs = [leiden_granules(net, 1.0, s, backend) for s in range(3)]
    # the replaced rule, components of the bridges kept by a majority, chains borders into one granule
    together = sum((r.labels[net.i] == r.labels[net.j]).astype(int) for r in runs)
    majority = components(net.n_particles, net.i[together >= 2], net.j[together >= 2])
    biggest_run = max(largest(r.labels) for r in runs)
    assert largest(majority) > 4 * biggest_run
    cons = detect(net, "leiden", seed=0, n_seeds=3, backend=backend)
    assert largest(cons.labels) <= 1.1 * biggest_run
    info = cons.info
    assert info["consensus_converged"] and info["consensus_rounds"] >= 1 and info["consensus_tau"] == 0.5
    assert info["largest_granule_mass_fraction_per_seed"] == [largest(r.labels) / net.n_particles for r in runs]
    assert info["largest_granule_mass_fraction_consensus"] == largest(cons.labels) / net.n_particles
    assert len(info["nmi_consensus_vs_seed"]) == 3 and info["nmi_pairwise_min"] <= info["nmi_pairwise_mean"] < 1
    # each consensus granule is connected through its own bridges (Leiden on a subgraph of them)
    inside = cons.labels[net.i] == cons.labels[net.j]
    pieces = components(net.n_particles, net.i[inside], net.j[inside])
    assert len(set(zip(cons.labels, pieces))) == cons.n_granules


@pytest.mark.parametrize("graph_seed", [0, 3])
def test_consensus_finds_planted_granules_at_least_as_well_as_single_seeds(graph_seed):
    net, truth = planted_grid(seed=graph_seed)
    runs = [leiden_granules(net, 2.0, s) for s in range(3)]
    single = np.mean([ari(r.labels, truth) for r in runs])
    assert single < 0.75  # the runs do make mistakes here
    cons = detect(net, "leiden", resolution=2.0, seed=0, n_seeds=3)
    assert ari(cons.labels, truth) >= single
    assert largest(cons.labels) <= max(largest(r.labels) for r in runs)


def test_consensus_is_deterministic_and_one_seed_is_unchanged():
    net = lattice_bed(m=8, seed=1)
    positions = np.random.default_rng(4).random((net.n_particles, 3))
    mass = np.random.default_rng(5).uniform(1.0, 64.0, net.n_particles)
    a = detect(net, "leiden", seed=5, n_seeds=3, positions=positions, mass=mass)
    b = detect(net, "leiden", seed=5, n_seeds=3, positions=positions, mass=mass)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert a.info == b.info and a.info["seeds"] == [5, 6, 7]
    heaviest = np.bincount(a.labels, mass)
    assert a.info["largest_granule_mass_fraction_consensus"] == pytest.approx(heaviest[0] / mass.sum())
    assert heaviest[0] == heaviest.max()  # granule 0 is the heaviest
    one = detect(net, "leiden", seed=5, positions=positions)
    ref = leiden_granules(net, seed=5, positions=positions)
    np.testing.assert_array_equal(one.labels, ref.labels)
    assert one.info == ref.info and "consensus_rounds" not in one.info


def test_consensus_falls_back_to_the_best_partition_when_rounds_run_out():
    net = lattice_bed(m=8, seed=1)
    lg = LeidenGraph.build(net)
    runs = [leiden_granules(net, 1.0, s, graph=lg) for s in range(3)]
    best = runs[int(np.argmax([r.info["modularity"] for r in runs]))]
    p = consensus_granules(net, runs, graph=lg, max_rounds=0)  # no round: the best seed
    np.testing.assert_array_equal(p.labels, best.labels)
    assert not p.info["consensus_converged"]
    assert p.info["consensus_fallback"] == "highest-modularity partition of the seeds"
    assert p.info["modularity_consensus"] == pytest.approx(best.info["modularity"])
    assert len(p.info["consensus_contested_bridges"]) == 1 and p.info["consensus_contested_bridges"][0] > 0
    done = consensus_granules(net, runs, graph=lg)
    assert done.info["consensus_converged"] and done.info["consensus_contested_bridges"][-1] == 0
    assert len(done.info["consensus_contested_bridges"]) == done.info["consensus_rounds"] + 1
    net = lattice_bed()  # needs 2 rounds; after 1, the best partition of that round
    runs = [leiden_granules(net, 1.0, s) for s in range(3)]
    p = consensus_granules(net, runs, max_rounds=1)
    assert not p.info["consensus_converged"]
    assert p.info["consensus_fallback"] == "highest-modularity partition of round 1"
    assert 0 < p.info["consensus_contested_bridges"][1] < p.info["consensus_contested_bridges"][0]
    assert largest(p.labels) <= 1.1 * max(largest(r.labels) for r in runs)
    with pytest.raises(ConfigError, match=r"tau=1.5 must be in \[0, 1\]"):
        consensus_granules(net, runs, tau=1.5)


def test_leiden_subgraph_keeps_edges_weights_and_numbering():
    net = lattice_bed(m=5)
    positions = np.random.default_rng(0).random((net.n_particles, 3))
    lg = LeidenGraph.build(net, positions)
    keep = np.flatnonzero(np.random.default_rng(1).random(len(net)) < 0.5)
    sub = lg.subgraph(keep, np.arange(len(keep), dtype=float))
    assert sub.graph.vcount() == net.n_particles and sub.graph.ecount() == len(keep)
    for k, (u, v) in enumerate(sub.graph.get_edgelist()):  # weight k belongs to bridge keep[k]
        assert {u, v} == {lg.new_id[net.i[keep[k]]], lg.new_id[net.j[keep[k]]]} and sub.weights[k] == k
    labels = np.arange(net.n_particles)
    np.testing.assert_array_equal(lg.rows(lg.nodes(labels)), labels)
