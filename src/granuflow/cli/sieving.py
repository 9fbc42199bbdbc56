"""CLI verbs (sieving)."""

from . import cli  # noqa: F401
