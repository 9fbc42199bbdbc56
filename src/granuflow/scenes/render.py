"""Render a scene of a study into a self-contained deck directory."""

from __future__ import annotations

import importlib
import json
import platform
from dataclasses import dataclass
from pathlib import Path

import jinja2

from granuflow import __version__
from granuflow.config import Study
from granuflow.errors import DeckError
from granuflow.resources import template_dir
from granuflow.scenes.deck import COMPLETE, DECK_FORMAT, DeckWriter, now, read_manifest, sha256

#: scene name -> module under granuflow.scenes providing prepare() (and optionally finalize()).
SCENES = {"fill": "fill", "granulate": "granulate", "sieve": "sieve"}


@dataclass(frozen=True)
class Point:
    """One sweep point. `liquid` is None for scenes that don't need it (fill)."""

    fill: float
    liquid: float | None = None

    def as_dict(self) -> dict:
        return {"fill": self.fill, "liquid": self.liquid}


def scene_module(name: str):
    if name not in SCENES:
        raise DeckError(f"scene '{name}' unknown; available scenes: {', '.join(SCENES)}")
    return importlib.import_module(f"{__package__}.{SCENES[name]}")


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir())),
        undefined=jinja2.StrictUndefined,  # a missing variable is a bug, never an empty string
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def completed_source(source: Path | None, scene: str, expect: str) -> dict:
    """Manifest of the completed run that `scene` starts from; DeckError if it is not usable."""
    if source is None:
        raise DeckError(f"scene '{scene}' starts from a '{expect}' run: pass --from DIR")
    manifest = read_manifest(source)
    if manifest["scene"] != expect:
        raise DeckError(f"--from {source} is a '{manifest['scene']}' run; scene '{scene}' needs a '{expect}' run")
    if not (Path(source) / COMPLETE).exists():
        raise DeckError(f"--from {source} has not completed (no {COMPLETE}); run it first with `granuflow run {source}`")
    return manifest


def render(study: Study, scene: str, point: Point, out: Path, source: Path | None = None) -> Path:
    """Write the deck for `scene` at `point` into `out` (replaced atomically)."""
    module = scene_module(scene)
    study.check_point(point.fill, point.liquid)
    if getattr(module, "NEEDS_LIQUID", False) and point.liquid is None:
        raise DeckError(f"scene '{scene}' needs --liquid (liquid content on the seeds, e.g. 0.12)")
    deck = DeckWriter(Path(out))
    try:
        plan = module.prepare(study, point, Path(source) if source else None, deck)
        env = environment()
        template = env.get_template(plan["template"])
        context = {**plan["context"], "scene": scene, "point": point.as_dict(),
                   "provenance": f"granuflow {__version__}, config {study.hash}"}
        deck.add_text("in.liggghts", template.render(**context, resume=False))
        if plan.get("resumable", False):
            deck.add_text("in.resume.liggghts", template.render(**context, resume=True))
        manifest = {
            "granuflow": __version__,
            "deck_format": DECK_FORMAT,
            "scene": scene,
            "point": point.as_dict(),
            "created": now(),
            "python": platform.python_version(),
            "config": {"path": str(study.path) if study.path else None, "hash": study.hash, "values": study.cfg},
            "template": {"name": plan["template"], "sha256": sha256(Path(template.filename))},
            "source": _source_info(source),
            "run": {
                "max_steps": plan["max_steps"],
                "timestep": study["simulation"]["timestep"],
                "thermo_interval": plan["context"]["thermo_interval"],
                "resumable": plan.get("resumable", False),
                "outputs": plan["outputs"],
                "derived": plan.get("derived", []),
                "resume_keeps": plan.get("resume_keeps", []),
                "vmax_limit": plan.get("vmax_limit"),
                "np": study["engine"]["np"],
                "launcher": study["engine"]["launcher"],
            },
            "expect": plan.get("expect", {}),
            "info": plan.get("info", {}),
        }
        return deck.commit(manifest)
    except BaseException:
        deck.discard()
        raise


def _source_info(source: Path | None) -> dict | None:
    if source is None:
        return None
    done = json.loads((Path(source) / COMPLETE).read_text())
    return {"dir": str(Path(source).resolve()), "scene": done.get("scene"), "completed": done.get("finished"),
            "config_hash": done.get("config_hash")}
