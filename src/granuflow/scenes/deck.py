"""A rendered deck directory: LIGGGHTS inputs, meshes, copied inputs and the manifest.

Layout of a deck (and, after `granuflow run`, of its results)::

    manifest.json        what was rendered from what (config hash, template hashes, point, run plan)
    in.liggghts          the deck for a fresh run
    in.resume.liggghts   the same scene continued from restart/ (scenes that support it)
    meshes/*.stl         generated walls and sieves
    inputs/              state carried from the previous scene (data file, per-atom liquid)
    -- written by the run --
    log.liggghts, restart/, post/ (final outputs), run.complete.json (written last)
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import meshio

from granuflow import __version__
from granuflow.errors import DeckError
from granuflow.geometry.drum import write_stl

#: Bump when the deck layout or manifest changes incompatibly.
DECK_FORMAT = 1
MANIFEST = "manifest.json"
COMPLETE = "run.complete.json"
FAILED = "run.failed.json"


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass
class DeckWriter:
    """Collects a deck's files in a staging directory; `commit` moves it into place at once."""

    out: Path
    staging: Path = field(init=False)
    files: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        self.out = Path(self.out)
        parent = self.out.resolve().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.staging = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.", dir=parent))
        except OSError as exc:
            raise DeckError(f"cannot write deck into {parent}: {exc.strerror}; choose a writable --out") from None

    def path(self, rel: str) -> Path:
        p = self.staging / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def add_text(self, rel: str, text: str) -> Path:
        p = self.path(rel)
        p.write_text(text)
        self.files[rel] = sha256(p)
        return p

    def add_mesh(self, name: str, mesh: meshio.Mesh) -> str:
        rel = f"meshes/{name}.stl"
        write_stl(mesh, self.path(rel))
        self.files[rel] = sha256(self.path(rel))
        return rel

    def add_input(self, name: str, src: Path) -> str:
        rel = f"inputs/{name}"
        shutil.copyfile(src, self.path(rel))
        self.files[rel] = sha256(self.path(rel))
        return rel

    def commit(self, manifest: dict) -> Path:
        """Move the staged deck to `out`. Re-rendering an identical deck keeps the existing one,
        with its run products and restart files, so that an interrupted run can still resume."""
        manifest = {**manifest, "files": dict(sorted(self.files.items()))}
        (self.staging / MANIFEST).write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        if _same_deck(self.out, manifest):
            self.discard()
            return self.out
        if self.out.exists():
            if not (self.out / MANIFEST).exists() and any(self.out.iterdir()):
                self.discard()
                raise DeckError(f"{self.out} exists and is not a granuflow deck; choose another --out")
            shutil.rmtree(self.out)
        os.replace(self.staging, self.out)
        return self.out

    def discard(self) -> None:
        shutil.rmtree(self.staging, ignore_errors=True)


_IDENTITY = ("deck_format", "scene", "point", "config", "template", "source", "files", "run", "expect")


def _same_deck(out: Path, manifest: dict) -> bool:
    try:
        old = json.loads((out / MANIFEST).read_text())
    except (OSError, json.JSONDecodeError):
        return False
    new = json.loads(json.dumps(manifest, sort_keys=True))  # same normalisation as on disk
    return all(old.get(k) == new.get(k) for k in _IDENTITY)


def read_manifest(deck: Path) -> dict:
    """The manifest of a deck dir; DeckError if missing or rendered by an incompatible version."""
    deck = Path(deck)
    path = deck / MANIFEST
    if not deck.is_dir():
        raise DeckError(f"{deck} is not a directory; render a deck with `granuflow render CONFIG --scene S --out {deck}`")
    if not path.exists():
        raise DeckError(f"{deck} has no {MANIFEST}: not a rendered deck; render it with `granuflow render`")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DeckError(f"{path} is not valid JSON ({exc.msg}); re-render the deck") from None
    fmt = manifest.get("deck_format")
    if fmt != DECK_FORMAT:
        raise DeckError(f"{deck} was rendered by granuflow {manifest.get('granuflow', '?')} (deck format {fmt}); "
                        f"this is granuflow {__version__} (format {DECK_FORMAT}): re-render it with `granuflow render`")
    return manifest


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")
