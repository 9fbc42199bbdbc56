"""Every scene by name: the one place the engine, the CLI and the workflow look scenes up."""

from __future__ import annotations

from granuflow.errors import DeckError
from granuflow.scenes import fill, granulate, sieve
from granuflow.scenes.base import Scene

SCENES: dict[str, Scene] = {s.name: s for s in (fill.SCENE, granulate.SCENE, sieve.SCENE)}


def get(name: str) -> Scene:
    if name not in SCENES:
        raise DeckError(f"scene '{name}' unknown; available scenes: {', '.join(SCENES)}")
    return SCENES[name]
