"""CLI verbs (analysis)."""

from . import cli  # noqa: F401
