"""A user's own drum state, from an atom dump, as the start of the sieve and settle scenes
(`--from-dump ATOMS [--frame K]` instead of `--from RUN`).

The placements need, per particle: ``id``, ``type``, ``radius`` (or ``diameter``), ``mass`` (or
``density``), ``x y z`` and the liquid content (``f_surfaceLiquidContent[0]``, as LIGGGHTS names
it). Velocities and spins are not read: both placements put the bed down at rest. The frame's box
must be periodic in z, a drum slab, which the placements tile along its period.

`render_from_dump` renders a scene from such a state through the same `plan` functions and
`render.write_run` as `--from`; the dump (path, frame, step, SHA-256) is recorded in the
manifest's info, since the manifest's `source` describes a completed granuflow run.
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow.config import Study
from granuflow.errors import DeckError, DumpError
from granuflow.io.datafile import GranularData
from granuflow.io.dump import AtomDumpReader
from granuflow.rundir import Point, sha256

#: What each column is for, in the messages about a missing one.
_NEEDED = {"id": "atom ids", "type": "atom types (1 fines, 2 seeds)", "x": "positions", "y": "positions",
           "z": "positions"}


@dataclass(frozen=True)
class DrumState:
    data: GranularData
    liquid: np.ndarray  # per atom of data, same order
    period: float  # the slab's z period [m]
    record: dict  # where it came from: path, frame, step, sha256


def drum_state(path: str | Path, frame: int = -1) -> DrumState:
    """The drum state in frame `frame` (default: the last) of the atom dump `path`."""
    path = Path(path)
    if not path.is_file():
        raise DumpError(f"--from-dump {path}: no such file")
    fr = AtomDumpReader(path)[frame]  # DumpError names the frames it has
    where = f"--from-dump {path}: frame {fr.index} (step {fr.timestep})"
    have = " ".join(fr.header)

    def need(name: str, *alternatives: str, why: str) -> np.ndarray:
        for n in (name, *alternatives):
            if fr.has(n):
                return fr.column(n)
        names = " or ".join((name, *alternatives))
        raise DumpError(f"{where} has no {names} column ({why}); columns: {have}")

    for col, why in _NEEDED.items():
        need(col, why=why)
    liquid = need("liquid", why="each particle's liquid content, restored exactly; dump f_surfaceLiquidContent[0] "
                               "(LIGGGHTS can dump it only after `run 0`)")
    radius = fr.column("radius") if fr.has("radius") else 0.5 * need("radius", "diameter", why="particle sizes")
    volume = np.pi / 6.0 * (2 * radius) ** 3
    density = fr.column("density") if fr.has("density") else need("mass", "density", why="particle masses") / volume
    if not fr.box.periodic[2]:
        raise DumpError(f"{where}: the box is not periodic in z; the sieve and settle placements take a drum slab "
                        "periodic along its axis z (LIGGGHTS `boundary f f p`)")
    ids = fr.column("id").astype(np.int64)
    order = np.argsort(ids, kind="stable")
    if len(np.unique(ids)) != len(ids):
        raise DumpError(f"{where}: repeated atom ids")
    types = fr.column("type").astype(np.int64)[order]
    n = len(ids)
    data = GranularData(
        box=np.column_stack([fr.box.lo, fr.box.hi]), n_types=max(3, int(types.max())), ids=ids[order],
        types=types, diameter=2 * radius[order], density=density[order],
        x=fr.box.wrap(fr.columns3(("x", "y", "z")))[order], image=np.zeros((n, 3), np.int64),
        v=np.zeros((n, 3)), omega=np.zeros((n, 3)), title=f"granuflow state from {path.name}")
    record = {"dump": str(path.resolve()), "frame": fr.index, "step": fr.timestep, "sha256": sha256(path)}
    return DrumState(data, np.asarray(liquid, float)[order], float(fr.box.length[2]), record)


def plan_of(spec):
    """The `plan(study, data, liquid, deck, *, period)` of a scene that starts from a granulate run
    (sieve, settle with either backend): what `prepare` calls once it has read the run's state."""
    fn = getattr(importlib.import_module(spec.prepare.__module__), "plan", None)
    if spec.starts_from != "granulate" or fn is None:
        raise DeckError(f"scene '{spec.name}' ({spec.backend}) cannot start from a dump; --from-dump replaces "
                        "--from for the scenes that start from a granulate run (sieve, settle)")
    return fn


def render_from_dump(study: Study, scene: str, point: Point, out: Path, dump: str | Path, frame: int = -1,
                     backend: str | None = None, force: bool = False) -> Path:
    """Render `scene` starting from frame `frame` of atom dump `dump` (instead of a completed run)."""
    from granuflow.scenes import registry
    from granuflow.scenes.deck import DeckWriter
    from granuflow.scenes.render import write_run

    spec = registry.get(scene, backend)
    plan_fn = plan_of(spec)
    study.check_point(point.fill, point.liquid)
    if point.liquid is None:
        raise DeckError(f"scene '{scene}' needs --liquid (the point the state belongs to, e.g. 0.12)")
    state = drum_state(dump, frame)
    deck = DeckWriter(Path(out))
    try:
        plan = plan_fn(study.restrict(spec.reads), state.data, state.liquid, deck, period=state.period)
        plan = dataclasses.replace(plan, info={**plan.info, "source_dump": state.record})
        return write_run(study, spec, point, plan, deck, None, force)
    except BaseException:
        deck.discard()
        raise
