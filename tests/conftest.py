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


def fake_run(directory: Path, scene: str, study, point, frames: dict) -> Path:
    """Records of a completed run (manifest + completion) for files a test wrote itself: what
    `render --from` and the analyses read. Everything else about the run is nominal."""
    from granuflow import rundir
    from granuflow.scenes import registry

    spec = registry.get(scene)
    part = study.restrict(spec.reads)
    manifest = rundir.Manifest(
        format=rundir.FORMAT, scene=scene, backend=spec.backend, point=point,
        config=rundir.ConfigSlice(spec.reads, part.cfg, part.hash, None), template={"name": "test", "sha256": ""},
        source=None, bridge_model=study.bridge_model if spec.wet else None,
        sieve_series_mm=study.sieve_series_mm() if spec.wet else (), fine_type=1, seed_type=2,
        fine_diameter=study["particles"]["fines"]["diameter"],
        run=rundir.RunPlan(1, 1e-6, 1, False, tuple(v["atoms"] for v in frames.values()), (), 0, frames, None, {}, 1,
                           "mpirun", None),
        info={}, files={}, created=rundir.now(), granuflow="test", python="")
    rundir.write_manifest(directory, manifest)
    rundir.write_completion(directory, rundir.Completion(
        scene=scene, point=point, config_hash=part.hash, granuflow="test", liggghts=None, np=1, launcher="mpirun",
        started="", finished=rundir.now(), wall_seconds=0.0, resumed_from_step=0, steps=0, end_reason=None,
        end_time=None, markers={}))
    return directory
