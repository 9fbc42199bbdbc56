"""CLI verbs (engine)."""

from . import cli  # noqa: F401
