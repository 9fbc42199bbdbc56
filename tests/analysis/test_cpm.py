"""Leiden with the constant Potts model: granule sizes that do not grow with the size of the network."""

from __future__ import annotations

import json

import numpy as np
import pytest

from granuflow.analysis.bridges import BridgeNetwork
from granuflow.analysis.granules import detect


def ring_of_granules(m: int, k: int = 5) -> BridgeNetwork:
    """m granules of k particles (every pair bridged, weight 1), each joined to the next by one bridge
    of weight 1: the resolution-limit case of Fortunato and Barthelemy (PNAS 2007)."""
    i, j = [], []
    for g in range(m):
        base = g * k
        for a in range(k):
            for b in range(a + 1, k):
                i.append(base + a)
                j.append(base + b)
        i.append(base + k - 1)
        j.append(((g + 1) % m) * k)
    i, j = np.array(i), np.array(j)
    swap = i > j
    i[swap], j[swap] = j[swap], i[swap]
    ones = np.ones(len(i))
    return BridgeNetwork(m * k, i, j, i + 1, j + 1, ones * 0, ones, ones * 0, ones * 0, ones)


def largest(part) -> int:
    return int(np.bincount(part.labels).max())


@pytest.mark.parametrize("backend", ["igraph", "leidenalg"])
def test_modularity_merges_granules_in_a_big_network_cpm_does_not(backend):
    small, big = ring_of_granules(10), ring_of_granules(400)
    assert largest(detect(small, "leiden", resolution=1.0, backend=backend)) == 5
    assert largest(detect(big, "leiden", resolution=1.0, backend=backend)) > 5  # the resolution limit
    for net in (small, big):
        part = detect(net, "leiden", resolution=0.5, backend=backend, objective="cpm", n_iterations=-1)
        assert largest(part) == 5 and part.n_granules == net.n_particles // 5 and part.param == "cpm=0.5"


def test_cpm_consensus_keeps_its_objective():
    part = detect(ring_of_granules(50), "leiden", resolution=0.5, objective="cpm", n_seeds=3)
    assert part.info["objective"] == "cpm" and largest(part) == 5 and part.info["consensus_converged"]


@pytest.mark.engine
def test_cpm_on_a_run_in_units_of_the_contact_capillary_force(granulate_run, tmp_path):
    from granuflow.cli import main

    assert main(["granules", str(granulate_run), "--method", "leiden", "--objective", "cpm", "--param", "0.05",
                 "--out", str(tmp_path / "c")]) == 0
    s = json.loads((tmp_path / "c/summary.json").read_text())
    scale = s["results"]["weight_scale_N"]
    assert scale == pytest.approx(2 * np.pi * 0.25e-3 * 0.073)  # smoke fines: 1 mm, theta 0
    assert json.loads((tmp_path / "c/gsd.json").read_text())["param"] == "cpm=0.05"


@pytest.mark.engine
def test_edge_weight_choice(granulate_run, tmp_path):
    from granuflow.cli import main

    for weight in ("pair", "unit"):
        assert main(["granules", str(granulate_run), "--method", "component", "--param", "0.6", "--weight", weight,
                     "--no-plot", "--out", str(tmp_path / weight)]) == 0
        s = json.loads((tmp_path / weight / "summary.json").read_text())
        assert s["parameters"]["edge_weight"] == weight
    # unit weights have ties everywhere: the weakest 60 % are the first 60 % of bridges; a different partition
    a = (tmp_path / "pair/labels.csv").read_text()
    assert a != (tmp_path / "unit/labels.csv").read_text()
