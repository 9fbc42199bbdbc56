"""A key given twice in a config YAML is an error naming both lines and the key path (YAML
itself lets the last one win, silently)."""

from __future__ import annotations

import re

import pytest
from conftest import SMOKE

from granuflow import config
from granuflow.cli import main
from granuflow.errors import ConfigError


def with_line(tmp_path, after: str, line: str):
    """The smoke config with ``line`` inserted after the first line that starts with ``after``."""
    lines = SMOKE.read_text().splitlines(keepends=True)
    k = next(n for n, text in enumerate(lines) if text.startswith(after))
    path = tmp_path / "dup.yaml"
    path.write_text("".join(lines[:k + 1] + [line + "\n"] + lines[k + 1:]))
    return path, k + 2  # the inserted line's number


def line_of(prefix: str) -> int:
    return next(n for n, text in enumerate(SMOKE.read_text().splitlines(), 1) if text.startswith(prefix))


def test_duplicate_nested_key_names_both_lines_and_the_key_path(tmp_path, capsys):
    path, new = with_line(tmp_path, "  rpm:", "  rpm: 30")
    first = line_of("  rpm:")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: drum.rpm is given twice, at lines {first} and {new}; "
                                                    "keep one (YAML would silently use the last)")):
        config.load(path)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: drum.rpm is given twice") and len(err.strip().splitlines()) == 1


def test_duplicate_top_level_and_flow_keys(tmp_path):
    path, new = with_line(tmp_path, "seed:", "seed: 8")
    with pytest.raises(ConfigError, match=rf"seed is given twice, at lines {line_of('seed:')} and {new};"):
        config.load(path)
    path, new = with_line(tmp_path, "  fines:", "  other: {diameter: 2.0e-3, density: 2900, density: 3000}")
    with pytest.raises(ConfigError, match=rf"particles\.other\.density is given twice, at lines {new} and {new};"):
        config.load(path)
    # the same key in two different mappings is fine
    path, _ = with_line(tmp_path, "  fines:", "  # fines and seeds both have a diameter")
    assert config.load(path).species("fines")["diameter"] == 1.0e-3


def test_duplicate_section(tmp_path):
    path = tmp_path / "two_drums.yaml"
    path.write_text(SMOKE.read_text() + "\ndrum:\n  rpm: 30\n")
    last = len(path.read_text().splitlines()) - 1
    with pytest.raises(ConfigError, match=rf"{re.escape(str(path))}: drum is given twice, at lines "
                                          rf"{line_of('drum:')} and {last};"):
        config.load(path)


def test_read_yaml_keeps_merge_keys_and_names_its_source():
    text = "base: &b {a: 1, b: 2}\nother:\n  <<: *b\n  b: 3\n"
    assert config.read_yaml(text) == {"base": {"a": 1, "b": 2}, "other": {"a": 1, "b": 3}}
    with pytest.raises(ConfigError, match=r"^x\.yaml: items\[1\]\.k is given twice, at lines 3 and 4;"):
        config.read_yaml("items:\n  - {k: 1}\n  - k: 1\n    k: 2\n", source="x.yaml")
