"""A rendered deck directory being written: LIGGGHTS inputs, meshes, copied inputs, then the manifest
(layout: granuflow.rundir). Files are staged and the directory replaced at once."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import meshio

from granuflow.errors import DeckError
from granuflow.geometry.drum import write_stl
from granuflow.rundir import COMPLETE, FAILED, LOCK, MANIFEST, Manifest, read_manifest, sha256, write_manifest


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
        """Where to write ``rel`` in the staging directory; register it with ``added`` once written."""
        p = self.staging / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def added(self, rel: str) -> str:
        self.files[rel] = sha256(self.staging / rel)
        return rel

    def add_text(self, rel: str, text: str) -> Path:
        self.path(rel).write_text(text)
        self.added(rel)
        return self.staging / rel

    def add_mesh(self, name: str, mesh: meshio.Mesh) -> str:
        rel = f"meshes/{name}.stl"
        write_stl(mesh, self.path(rel))
        return self.added(rel)

    def add_input(self, name: str, src: Path) -> str:
        rel = f"inputs/{name}"
        shutil.copyfile(src, self.path(rel))
        return self.added(rel)

    def staged(self, manifest: Manifest) -> Manifest:
        """``manifest`` with the files staged so far."""
        return dataclasses.replace(manifest, files=dict(sorted(self.files.items())))

    def commit(self, manifest: Manifest, force: bool = False, extend: bool = False) -> Path:
        """Move the staged deck to `out`. Re-rendering an identical deck keeps the existing one,
        with its run products and restart files, so that an interrupted run can still resume.
        ``extend``: the deck replaces the one in `out` but its run's restart files, dumps and log stay,
        so that the run carries on from its last restart (a longer run of the same deck). So does an
        unfinished run whose deck changed only in its resume deck (a newer granuflow's)."""
        manifest = self.staged(manifest)
        write_manifest(self.staging, manifest)
        old = _existing(self.out)
        if old is not None and old.same_deck(manifest):
            self.discard()
            return self.out
        _refuse_if_running(self.out, self.discard)
        unfinished = old is not None and not (self.out / COMPLETE).exists() and old.same_run(manifest)
        if old is not None and (extend or unfinished):  # unfinished: only the resume deck is new
            self._replace_deck(old)
            return self.out
        if self.out.exists():
            if not (self.out / MANIFEST).exists() and any(self.out.iterdir()):
                self.discard()
                raise DeckError(f"{self.out} exists and is not a granuflow deck; choose another --out")
            if (self.out / COMPLETE).exists() and not force:
                self.discard()
                scene = old.scene if old is not None else "another"
                raise DeckError(f"{self.out} holds a completed '{scene}' run that this render would replace; "
                                "pass --force to replace it, or choose another --out")
            shutil.rmtree(self.out)
        os.replace(self.staging, self.out)
        return self.out

    def discard(self) -> None:
        shutil.rmtree(self.staging, ignore_errors=True)

    def _replace_deck(self, old: Manifest) -> None:
        # The old run's completion goes first: until the longer run ends, the directory is not complete.
        for name in (COMPLETE, FAILED):
            (self.out / name).unlink(missing_ok=True)
        for rel in old.run.outputs:  # the shorter run's end state is not this run's
            if rel not in old.run.resume_keeps:
                (self.out / rel).unlink(missing_ok=True)
        for rel in old.files:
            (self.out / rel).unlink(missing_ok=True)
        for rel in [*self.files, MANIFEST]:
            target = self.out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.staging / rel, target)
        self.discard()


def _refuse_if_running(out: Path, cleanup) -> None:
    """DeckError (the runner's own, naming the PID) when a granuflow run holds `out`'s run.lock: its
    engine would write into the new deck."""
    from granuflow.engine.runner import RunLock

    if not (out / LOCK).exists():
        return
    try:
        with RunLock(out):
            pass
    except DeckError:
        cleanup()
        raise


def _existing(out: Path) -> Manifest | None:
    try:
        return read_manifest(out)
    except (DeckError, OSError, json.JSONDecodeError):
        return None
