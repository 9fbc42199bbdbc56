"""What a scene is: the config keys it reads, what it starts from, and the plan it renders."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from granuflow.errors import DeckError
from granuflow.rundir import COMPLETE, Manifest, read_completion, read_manifest


@dataclass(frozen=True)
class Plan:
    """A scene's rendering of one point: template and context, and what the run must do and leave."""

    template: str
    context: dict
    max_steps: int
    outputs: tuple[str, ...]
    frames: dict = field(default_factory=dict)  # name -> {"atoms": path, "pairs": path or None}
    resumable: bool = False
    resume_keeps: tuple[str, ...] = ()
    step_offset: int = 0  # steps the deck takes before the scene's own run (granulate: the wetting step)
    vmax_limit: float | None = None
    expect: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    driver: str | None = None  # e.g. granuflow.fluid.run: LIGGGHTS as a library, coupled to the fluid


@dataclass(frozen=True)
class Scene:
    """A scene: ``reads`` are the config keys its deck depends on (and nothing else may change it);
    ``starts_from`` the scene whose completed run it continues (None: starts from the config)."""

    name: str
    reads: tuple[str, ...]
    prepare: Callable  # prepare(study restricted to reads, point, Source or None, DeckWriter) -> Plan
    backend: str = "liggghts"  # what runs the deck: liggghts (granuflow run) or cfdem (a CFDEM case)
    starts_from: str | None = None
    needs_liquid: bool = False
    wet: bool = False  # the deck has liquid bridges: the manifest records the bridge model
    description: str = ""
    #: The config key that only lengthens the run (granulate: drum.revolutions): raising it extends a
    #: rendered run from its restart files instead of starting over.
    length_key: str | None = None

    def source(self, directory: Path | None) -> "Source | None":
        """The completed run this scene starts from; DeckError if it is not usable."""
        if self.starts_from is None:
            if directory is not None:
                raise DeckError(f"scene '{self.name}' starts from the config; drop --from")
            return None
        if directory is None:
            raise DeckError(f"scene '{self.name}' starts from a '{self.starts_from}' run: pass --from DIR")
        manifest = read_manifest(directory)
        if manifest.scene != self.starts_from:
            raise DeckError(f"--from {directory} is a '{manifest.scene}' run; scene '{self.name}' needs a "
                            f"'{self.starts_from}' run")
        if not (Path(directory) / COMPLETE).exists():
            raise DeckError(f"--from {directory} has not completed (no {COMPLETE}); run it first with "
                            f"`granuflow run {directory}`")
        done = read_completion(directory)
        if done.config_hash != manifest.config.hash:
            raise DeckError(f"--from {directory}: its {COMPLETE} is of a run with config {done.config_hash}, its deck "
                            f"is now {manifest.config.hash} (re-rendered since); run it again with "
                            f"`granuflow run {directory}`")
        return Source(Path(directory), manifest)


@dataclass(frozen=True)
class Source:
    """A completed run a scene starts from."""

    dir: Path
    manifest: Manifest

    def granulated_state(self):
        """(GranularData, liquid per atom) of a granulate run's final state: the data file (full state)
        and the liquid of the final atom dump (write_data drops it)."""
        from granuflow.io.datafile import read_data
        from granuflow.io.dump import read_state

        data = read_data(self.dir / "post/final.data")
        final = read_state(self.dir / "post/final.atoms")
        if not np.array_equal(final.id, data.ids):
            raise DeckError(f"{self.dir}/post/final.atoms does not list the same atom ids as post/final.data; "
                            "re-run the granulate scene")
        return data, final.liquid
