"""Render a scene of a study into a self-contained run directory (deck + manifest)."""

from __future__ import annotations

import copy
import logging
import platform
from pathlib import Path

import jinja2

from granuflow import __version__
from granuflow.config import Study
from granuflow.errors import DeckError
from granuflow.resources import template_dir
from granuflow.rundir import (FORMAT, RESUME_DECK, ConfigSlice, Manifest, Point, RunPlan, now, read_completion,
                              read_manifest, sha256)
from granuflow.scenes import common, registry
from granuflow.scenes.base import Scene
from granuflow.scenes.deck import DeckWriter

log = logging.getLogger(__name__)


def environment(backend: str = "liggghts") -> jinja2.Environment:
    """Jinja for a backend's templates (templates/<backend>/, then templates/liggghts/: every backend's
    DEM deck includes the shared LIGGGHTS blocks such as _materials.j2 by name)."""
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader([str(template_dir(backend)), str(template_dir())]),
        undefined=jinja2.StrictUndefined,  # a missing variable is a bug, never an empty string
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def render(study: Study, scene: str, point: Point, out: Path, source: Path | None = None,
           force: bool = False, backend: str | None = None) -> Path:
    """Write the deck for `scene` (with `backend`, default the scene's first) at `point` into `out`
    (replaced atomically)."""
    spec = registry.get(scene, backend)
    study.check_point(point.fill, point.liquid)
    if spec.needs_liquid and point.liquid is None:
        raise DeckError(f"scene '{scene}' needs --liquid (liquid content on the seeds, e.g. 0.12)")
    if not spec.needs_liquid:
        point = Point(point.fill, None, point.replicate)
    src = spec.source(Path(source) if source else None)
    if src is not None and src.manifest.point.replicate != point.replicate:
        raise DeckError(f"--from {src.dir} is replicate {src.manifest.point.replicate}, not {point.replicate}; "
                        f"pass --replicate {src.manifest.point.replicate} or the run of replicate {point.replicate}")
    extends = None if force else _extended_run(study, spec, point, Path(out), src)
    deck = DeckWriter(Path(out))
    try:
        plan = spec.prepare(study.restrict(spec.reads), point, src, deck)
        if extends is not None:
            log.info("%s: extending the %s run from %s = %s to %s (from its restart files)", out, spec.name,
                     spec.length_key, extends, _value(study.cfg, spec.length_key))
        return deck.commit(build_manifest(study, spec, point, plan, deck, src), force=force,
                           extend=extends is not None)
    except BaseException:
        deck.discard()
        raise


def write_run(study: Study, spec: Scene, point: Point, plan, deck: DeckWriter, src=None, force: bool = False) -> Path:
    """The deck of a prepared plan (templates rendered) and its manifest, committed into place."""
    return deck.commit(build_manifest(study, spec, point, plan, deck, src), force=force)


def _value(cfg: dict, key: str):
    section, _, sub = key.partition(".")
    return cfg.get(section, {}).get(sub)


def _extended_run(study: Study, spec: Scene, point: Point, out: Path, src) -> object | None:
    """The old length when ``out`` holds a run of this deck with only ``spec.length_key`` raised (its
    restart files can carry it on); None otherwise. Decided by rendering the deck again at the old
    length: the run extends only if that render is the deck on disk."""
    if spec.length_key is None:
        return None
    try:
        old = read_manifest(out)
    except (DeckError, OSError):
        return None
    if old.scene != spec.name or old.backend != spec.backend or not old.run.resumable:
        return None
    if not any((out / "restart").glob("*.restart")):
        log.info("%s: no restart file to extend the run from; it starts over", out)
        return None
    before, now_ = _value(old.config.values, spec.length_key), _value(study.cfg, spec.length_key)
    if before is None or now_ is None or not now_ > before:
        return None
    cfg = copy.deepcopy(study.cfg)
    section, _, sub = spec.length_key.partition(".")
    cfg[section][sub] = before
    shorter = Study(cfg, study.path)
    probe = DeckWriter(out)
    try:
        plan = spec.prepare(shorter.restrict(spec.reads), point, src, probe)
        same = old.same_deck(probe.staged(build_manifest(shorter, spec, point, plan, probe, src)))
    finally:
        probe.discard()
    return before if same else None


def build_manifest(study: Study, spec: Scene, point: Point, plan, deck: DeckWriter, src=None) -> Manifest:
    """Render a prepared plan's templates into the deck and describe it (the manifest to commit)."""
    scene = spec.name
    part = study.restrict(spec.reads)
    template = environment(spec.backend).get_template(plan.template)
    context = {**plan.context, "scene": scene, "point": point.to_json(),
               "provenance": f"granuflow {__version__}, config {part.hash}"}
    deck.add_text("in.liggghts", template.render(**context, resume=False))
    if plan.resumable:
        deck.add_text(RESUME_DECK, template.render(**context, resume=True))
    engine = study["engine"]
    manifest = Manifest(
        format=FORMAT, scene=scene, backend=spec.backend, point=point,
        config=ConfigSlice(keys=study.present(spec.reads), values=part.cfg, hash=part.hash,
                           path=str(study.path) if study.path else None),
        template={"name": plan.template, "sha256": sha256(Path(template.filename))},
        source=_source_info(src.dir) if src else None,
        bridge_model=study.bridge_model if spec.wet else None,
        sieve_series_mm=study.sieve_series_mm() if spec.wet else (),
        fine_type=common.FINES, seed_type=common.SEEDS,
        fine_diameter=study["particles"]["fines"]["diameter"],
        run=RunPlan(max_steps=plan.max_steps, timestep=study["simulation"]["timestep"],
                    thermo_interval=plan.context["thermo_interval"], resumable=plan.resumable,
                    outputs=tuple(plan.outputs), resume_keeps=tuple(plan.resume_keeps), step_offset=plan.step_offset,
                    frames=plan.frames,
                    vmax_limit=plan.vmax_limit, expect=plan.expect, np=1 if plan.driver else engine["np"],
                    launcher="none" if plan.driver else engine["launcher"], driver=plan.driver),
        info=plan.info, files={}, created=now(), granuflow=__version__, python=platform.python_version())
    return manifest


def _source_info(source: Path) -> dict:
    done = read_completion(source)
    return {"dir": str(Path(source).resolve()), "scene": done.scene, "completed": done.finished,
            "config_hash": done.config_hash}

