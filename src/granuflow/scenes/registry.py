"""Every scene by name: the one place the engine, the CLI and the workflow look scenes up."""

from __future__ import annotations

from granuflow.errors import DeckError
from granuflow.scenes import fill, granulate, settle_cfdem, settle_liggghts, sieve
from granuflow.scenes.base import Scene

#: Every (scene, backend); a scene's first backend here is its default.
_ALL: tuple[Scene, ...] = (fill.SCENE, granulate.SCENE, sieve.SCENE, settle_liggghts.SCENE, settle_cfdem.SCENE)
SCENES: dict[str, list[Scene]] = {}
for _s in _ALL:
    SCENES.setdefault(_s.name, []).append(_s)


def get(name: str, backend: str | None = None) -> Scene:
    """The scene ``name`` with ``backend`` (default: the scene's first)."""
    if name not in SCENES:
        raise DeckError(f"scene '{name}' unknown; available scenes: {', '.join(SCENES)}")
    options = SCENES[name]
    if backend is None:
        return options[0]
    for s in options:
        if s.backend == backend:
            return s
    raise DeckError(f"scene '{name}' has no backend '{backend}'; available: {', '.join(s.backend for s in options)}")
