"""Shared fixtures: the smoke study and real LIGGGHTS runs of its fill and granulate scenes."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from granuflow import config
from granuflow.engine.runner import run
from granuflow.scenes.render import Point, render

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "config" / "smoke.yaml"
STUDY = ROOT / "config" / "config.yaml"
SMOKE_FILL, SMOKE_LIQUID = 0.1, 0.12


@pytest.fixture(scope="session")
def smoke_study():
    return config.load(SMOKE)


@pytest.fixture
def smoke_raw():
    """The smoke config as a dict, to modify in a test."""
    return copy.deepcopy(config.read_yaml(SMOKE.read_text()))


@pytest.fixture(scope="session")
def fill_run(smoke_study, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "fill"
    render(smoke_study, "fill", Point(SMOKE_FILL), out)
    run(out)
    return out


@pytest.fixture(scope="session")
def granulate_run(smoke_study, fill_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "granulate"
    render(smoke_study, "granulate", Point(SMOKE_FILL, SMOKE_LIQUID), out, source=fill_run)
    run(out)
    return out
