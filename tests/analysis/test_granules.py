"""Granule detection: components on a hand-made graph; Leiden separates planted groups."""

import itertools

import numpy as np
import pytest

from granuflow.analysis.bridges import BridgeNetwork
from granuflow.analysis.granules import component_granules, detect, leiden_granules, morton_order, relabel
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
