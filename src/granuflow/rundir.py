"""The run directory and its hand-off records: ``manifest.json`` (what a scene rendered, from
what) and ``run.complete.json`` (how its engine run ended).

Scenes write the manifest; the engine, every analysis and the report read it. It carries
everything downstream needs to know about a run, so nothing is re-sent, re-guessed or
re-parsed: the config slice the scene read and its hash, the bridge model of the deck,
the sieve series, the atom types of fines and seeds, d_f, the launch plan, the declared
outputs and frames. Readers never fill in defaults: a record without a field is refused.

Layout of a run directory::

    manifest.json        this module's Manifest
    in.liggghts          the deck for a fresh run (+ in.resume.liggghts)
    meshes/*.stl         generated walls and sieves
    inputs/              state carried from the previous scene
    -- written by the run --
    log.liggghts, restart/, post/ (declared outputs), run.complete.json (written last)
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field, fields
from datetime import datetime, timezone
from pathlib import Path

from granuflow.errors import DeckError
from granuflow.io.records import read_json_record
from granuflow.physics.bridge import BridgeModel

#: Bump when a record changes incompatibly; older run directories are then re-rendered.
FORMAT = 2
MANIFEST = "manifest.json"
COMPLETE = "run.complete.json"
FAILED = "run.failed.json"
LOCK = "run.lock"  # held by the live `granuflow run` (engine.runner.RunLock)
PIECES = "pieces.jsonl"  # one line per engine attempt: a run in pieces keeps its whole wall time
RESUME_DECK = "in.resume.liggghts"  # the deck a run resumed from a restart file reads


def sha256(path: str | Path) -> str:
    """SHA-256 of a file, read in 4 MB chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 22), b""):
            h.update(chunk)
    return h.hexdigest()


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _build(cls, data: dict, where: str):
    """cls(**data) with every field present: readers never fill in defaults."""
    if not isinstance(data, dict):
        raise DeckError(f"{where}: expected a record, got {type(data).__name__}; re-render the run")
    names = [f.name for f in fields(cls)]
    missing = [n for n in names if n not in data]
    if missing:
        raise DeckError(f"{where}: missing {', '.join(missing)}; re-render the run with this granuflow")
    return cls(**{n: data[n] for n in names})


@dataclass(frozen=True)
class Point:
    """One sweep point: fill level f and liquid content L on the seeds (None where a scene has none),
    and its replicate (sweep.replicates): 0 inserts the bed with the config's seed, k > 0 with seeds
    derived from it and k: the run-to-run scatter."""

    fill: float
    liquid: float | None = None
    replicate: int = 0

    def to_json(self) -> dict:
        """Replicate 0 is written as no key: runs rendered before replicates existed keep their identity."""
        out = asdict(self)
        if not self.replicate:
            out.pop("replicate")
        return out

    @classmethod
    def from_json(cls, data, where: str) -> "Point":
        if isinstance(data, dict) and "replicate" not in data:
            data = {**data, "replicate": 0}
        return _build(cls, data, where)

    @property
    def suffix(self) -> str:
        """The point's folder-name suffix: '' for replicate 0, '_r<k>' otherwise (as the Snakefile names it)."""
        return f"_r{self.replicate}" if self.replicate else ""


@dataclass(frozen=True)
class ConfigSlice:
    """The part of the config a scene reads (``values``, keys in ``keys``), its hash and where it came from."""

    keys: tuple[str, ...]
    values: dict
    hash: str
    path: str | None


@dataclass(frozen=True)
class RunPlan:
    """How the engine runs the deck and what it must leave behind."""

    max_steps: int
    timestep: float
    thermo_interval: int
    resumable: bool
    outputs: tuple[str, ...]  # files the deck writes; all must exist and be non-empty
    resume_keeps: tuple[str, ...]  # outputs written before the first restart (kept for a resume)
    step_offset: int  # steps before the scene's own run (not counted in Completion.steps)
    frames: dict  # name -> {"atoms": path, "pairs": path or None}: the states analyses read
    vmax_limit: float | None
    expect: dict  # what the log must show: inserted counts; a bed's angular velocity to follow
    np: int
    launcher: str
    driver: str | None  # a granuflow module run as the engine process instead of LIGGGHTS (one rank)


@dataclass(frozen=True)
class Manifest:
    """What a run directory was rendered with (see the module docstring)."""

    format: int
    scene: str
    backend: str  # liggghts (granuflow run), cfdem (a case for cfdemSolverPiso)
    point: Point
    config: ConfigSlice
    template: dict  # {"name", "sha256"}
    source: dict | None  # the run this scene started from: {"dir", "scene", "config_hash", "completed"}
    bridge_model: BridgeModel | None  # None: a dry scene
    sieve_series_mm: tuple[float, ...]  # the config's apertures, ascending, 0 = pan
    fine_type: int
    seed_type: int
    fine_diameter: float  # d_f [m]
    run: RunPlan
    info: dict  # scene-specific facts for people and for that scene's analysis
    files: dict  # rendered file -> sha256
    created: str
    granuflow: str
    python: str

    #: What makes two renders the same deck (the rest records when and by what).
    IDENTITY = ("format", "scene", "backend", "point", "config", "template", "source", "bridge_model", "sieve_series_mm",
                "fine_type", "seed_type", "fine_diameter", "run", "info", "files")

    def to_json(self) -> dict:
        return json.loads(json.dumps({**asdict(self), "point": self.point.to_json()}, sort_keys=True))

    @classmethod
    def from_json(cls, data: dict, where: str = MANIFEST) -> "Manifest":
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            found = data.get("format", data.get("deck_format")) if isinstance(data, dict) else None
            raise DeckError(f"{where}: record format {found}, this granuflow reads format {FORMAT}; "
                            "re-render the run with `granuflow render`")
        m = _build(cls, data, where)
        model = _build(BridgeModel, m.bridge_model, f"{where} bridge_model") if m.bridge_model is not None else None
        plan = _build(RunPlan, m.run, f"{where} run")
        plan = RunPlan(**{**asdict(plan), "outputs": tuple(plan.outputs), "resume_keeps": tuple(plan.resume_keeps)})
        cfg = _build(ConfigSlice, m.config, f"{where} config")
        return cls(**{**{f.name: getattr(m, f.name) for f in fields(cls)},
                      "point": Point.from_json(m.point, f"{where} point"), "config": ConfigSlice(**{
                          **asdict(cfg), "keys": tuple(cfg.keys)}),
                      "bridge_model": model, "run": plan, "sieve_series_mm": tuple(m.sieve_series_mm)})

    def same_deck(self, other: "Manifest") -> bool:
        """Where the config file lay (its path) is provenance, not identity: the same keys and values
        given as another path (absolute, from another directory) still resume the run. So are the
        default ranks and launcher (`run --np` overrides them; a restart is read on any rank count)."""
        return self._identity() == other._identity()

    def same_run(self, other: "Manifest") -> bool:
        """The same deck but for its resume deck (and so its template's hash): the same fresh deck
        made the restart files, so an unfinished run carries on under the new resume deck."""
        return self._identity(resume_deck=False) == other._identity(resume_deck=False)

    def _identity(self, resume_deck: bool = True) -> dict:
        m = self.to_json()
        m["config"].pop("path", None)
        m["run"].pop("np", None)
        m["run"].pop("launcher", None)
        if not resume_deck:
            m["template"].pop("sha256", None)
            m["files"].pop(RESUME_DECK, None)
        return {k: m[k] for k in self.IDENTITY}


def write_manifest(directory: Path, manifest: Manifest) -> Path:
    path = Path(directory) / MANIFEST
    path.write_text(json.dumps(manifest.to_json(), indent=2, sort_keys=True) + "\n")
    return path


def read_manifest(run_dir: str | Path) -> Manifest:
    """The manifest of a run directory; DeckError if missing, unreadable or of another format."""
    run_dir = Path(run_dir)
    path = run_dir / MANIFEST
    if not run_dir.is_dir():
        raise DeckError(f"{run_dir} is not a directory; render one with `granuflow render CONFIG --scene S --out {run_dir}`")
    data = read_json_record(path, f"{run_dir} has no {MANIFEST}: not a rendered run directory; render it with "
                            "`granuflow render`", "re-render the run", DeckError)
    return Manifest.from_json(data, str(path))


def find_run(path: str | Path, levels: int = 3) -> Path | None:
    """The run directory holding ``path`` (a dump inside it), or None outside any run."""
    here = Path(path).resolve()
    for parent in list(here.parents)[:levels]:
        if (parent / MANIFEST).exists():
            return parent
    return None


# ---------------------------------------------------------------- how a run ended
@dataclass(frozen=True)
class Completion:
    """run.complete.json: written last, once every declared output exists."""

    scene: str
    point: Point
    config_hash: str
    granuflow: str
    liggghts: str | None
    np: int
    launcher: str
    started: str
    finished: str
    wall_seconds: float
    resumed_from_step: int
    steps: int | None  # the scene's own steps (the deck's last step minus RunPlan.step_offset)
    end_reason: str | None  # the deck's own stop criterion (e.g. steady, time_limit), if it has one
    end_time: float | None  # simulated time at the end [s]
    markers: dict
    warnings: list = field(default_factory=list)
    outputs: dict = field(default_factory=dict)  # output -> sha256

    @classmethod
    def from_json(cls, data: dict, where: str = COMPLETE) -> "Completion":
        c = _build(cls, data, where)
        return cls(**{**asdict(c), "point": Point.from_json(c.point, f"{where} point")})


def write_completion(run_dir: Path, record: Completion) -> Path:
    tmp = Path(run_dir) / (COMPLETE + ".tmp")
    tmp.write_text(json.dumps({**asdict(record), "point": record.point.to_json()}, indent=2) + "\n")
    os.replace(tmp, Path(run_dir) / COMPLETE)  # atomic: never a half-written marker
    return Path(run_dir) / COMPLETE


def add_piece(run_dir: Path, piece: dict) -> None:
    with open(Path(run_dir) / PIECES, "a") as f:
        f.write(json.dumps(piece, sort_keys=True) + "\n")


def read_pieces(run_dir: str | Path) -> list[dict]:
    """Every engine attempt of this run since it last started from step 0 (``add_piece``), oldest first
    (runs resumed from before the ledger existed lack their earlier pieces)."""
    path = Path(run_dir) / PIECES
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def read_completion(run_dir: str | Path) -> Completion:
    """The completion record; DeckError naming the command to run if the run has not completed."""
    path = Path(run_dir) / COMPLETE
    data = read_json_record(path, f"{run_dir} has not completed (no {COMPLETE}); run it with `granuflow run {run_dir}`",
                            "run it again with `granuflow run --force`", DeckError)
    return Completion.from_json(data, str(path))
