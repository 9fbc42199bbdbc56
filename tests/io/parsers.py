"""Run a dump test through one table parser: polars (forced even on small inputs) or numpy."""

from __future__ import annotations

import pytest

from granuflow.io import dump


def use_parser(kind: str, monkeypatch, spied: str) -> tuple[str, list[bool]]:
    """Select the parser `kind` ('fast' or 'numpy') and spy on dump.<spied>: the returned list
    records, per call, whether the fast parser produced the result."""
    if kind == "fast":
        pytest.importorskip("polars")
        monkeypatch.setattr(dump, "FAST_PARSER_MIN_BYTES", 0)
    else:
        monkeypatch.setattr(dump, "FAST_PARSER", False)
    used = []
    real = getattr(dump, spied)

    def spy(*args):
        out = real(*args)
        used.append(out is not None)
        return out

    monkeypatch.setattr(dump, spied, spy)
    return kind, used
