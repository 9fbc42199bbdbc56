"""bench planted: ARI is right, the pair-force weight is the pair dump's, and a tiny real bed scores."""

import re

import numpy as np
import pytest
from click.testing import CliRunner

from granuflow.bench.planted import (
    TINY_BED,
    ari,
    bed_facts,
    build_bed,
    edge_weight,
    load_bed,
    make_bed,
    run_benchmark,
    score_bed,
    with_weight,
)
from granuflow.engine.launch import find_engine
from granuflow.errors import ConfigError, EngineError

try:
    find_engine()
    HAVE_ENGINE = True
except EngineError:
    HAVE_ENGINE = False


def test_ari_matches_igraph_and_is_one_for_the_same_partition():
    import igraph

    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b = rng.integers(0, 7, 300), rng.integers(0, 4, 300)
        b[:150] = a[:150]
        assert ari(a, b) == pytest.approx(igraph.compare_communities(a.tolist(), b.tolist(), method="adjusted_rand"),
                                          abs=1e-12)
        assert ari(a, 10 * a + 3) == 1.0  # names do not matter
    assert ari(np.arange(5), np.arange(5)) == 1.0 and ari(np.zeros(5), np.zeros(5)) == 1.0


def test_planted_bed_has_no_contact_and_every_fine_within_bridge_range():
    bed = make_bed(TINY_BED)
    assert bed.seed.sum() == TINY_BED.n_clusters and len(np.unique(bed.truth)) == TINY_BED.n_clusters
    for k in range(TINY_BED.n_clusters):
        m = bed.truth == k
        x, r = bed.x[m], bed.radius[m]
        delta = x[:, None] - x[None]
        delta[..., :2] -= TINY_BED.box_side * np.round(delta[..., :2] / TINY_BED.box_side)  # periodic x, y
        d = np.linalg.norm(delta, axis=2) - r[:, None] - r[None]
        np.fill_diagonal(d, np.inf)
        assert d.min() > 0  # never in exact contact (NaN forces)
        assert np.all(np.min(d / (r[:, None] + r[None]), axis=1) < 0.1)  # inside maxSep 1.1's cutoff


def test_unknown_weight_and_pair_weight_without_dump_are_refused():
    with pytest.raises(ConfigError, match="edge weight 'bogus' unknown; use one of bridge, pair, capillary, unit"):
        run_benchmark([TINY_BED], weights=("bogus",))
    from granuflow.analysis.bridges import BridgeNetwork

    net = BridgeNetwork(2, *(np.zeros(0, int),) * 4, *(np.zeros(0),) * 5)
    with pytest.raises(ConfigError, match="it needs the pair dump"):
        edge_weight(net, "pair")


def test_cli_refuses_unknown_weights_and_reuse_without_workdir():
    import granuflow.cli.bench_planted  # noqa: F401  (adds `bench planted`)
    from granuflow.cli import _register, cli

    _register()
    result = CliRunner().invoke(cli, ["bench", "planted", "--bed", "tiny", "--weights", "bridge,force"])
    assert result.exit_code != 0 and "unknown edge weight(s) force" in result.output
    result = CliRunner().invoke(cli, ["bench", "planted", "--bed", "tiny", "--reuse"])
    assert result.exit_code != 0 and "give --workdir" in result.output


@pytest.fixture(scope="module")
def tiny_bed(tmp_path_factory):
    if not HAVE_ENGINE:
        pytest.skip("LIGGGHTS not installed")
    root = tmp_path_factory.mktemp("planted")
    build_bed(TINY_BED, root / TINY_BED.name)
    return root


@pytest.mark.engine
def test_tiny_bed_is_connected_and_its_truth_scores_one(tiny_bed):
    state, pairs, truth, net = load_bed(tiny_bed / "tiny")
    facts = bed_facts(state, truth, net)
    assert facts["particles"] == len(make_bed(TINY_BED)) and facts["granules"] == TINY_BED.n_clusters
    assert facts["largest_component"] == 1.0 and facts["between"] > 0  # pressed into one network
    assert facts["ari_components"] < 0.1 and ari(truth, truth) == 1.0
    # pair weight = the dump's |F|: on bridge-only pairs (no contact) that is the bridge force itself
    w = with_weight(net, "pair", pairs, state)
    assert w.weight is w.edge_weights and np.array_equal(w.f_bridge, net.f_bridge)
    apart = net.gap > 0
    assert apart.sum() >= 5
    np.testing.assert_allclose(w.weight[apart], net.f_bridge[apart], rtol=1e-5)


@pytest.mark.engine
def test_table_has_every_method_and_weight_and_aris_in_range(tiny_bed):
    text = run_benchmark([TINY_BED], tiny_bed, tiny_bed / "t.md", build=False, n_seeds=2,
                         weights=("bridge", "pair", "capillary", "unit"), gammas=(1.0,), cpm=(0.01,), zetas=(0.0, 0.6))
    assert (tiny_bed / "t.md").read_text() == text
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if re.match(r"\| (component|leiden)", line)]
    assert len(rows) == 4 * 4
    assert {r[2] for r in rows} == {"bridge", "pair", "capillary", "unit"}
    assert {r[1] for r in rows} == {"zeta 0", "zeta 0.6", "gamma 1", "CPM res. 0.01"}
    for r in rows:
        assert -1.0 <= float(r[3].split()[0]) <= 1.0
    state, pairs, truth, net = load_bed(tiny_bed / "tiny")
    scores = score_bed(state, pairs, truth, net, weights=("bridge",), zetas=(0.0,), gammas=(), cpm=())
    assert scores[0]["ari"] == pytest.approx(ari(np.zeros(len(state)), truth))  # one component: everything
