"""The package list in pyproject.toml names every package of src/granuflow (a plain `pip install .`
ships only those), and the templates and schema ship inside the package."""

from __future__ import annotations

import tomllib
from conftest import ROOT

from granuflow.resources import schema_path, template_dir


def test_every_package_is_shipped():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT / "src").parts) for p in (ROOT / "src" / "granuflow").rglob("__init__.py")}
    assert found <= listed, f"add to pyproject.toml packages: {sorted(found - listed)}"


def test_templates_and_schema_are_found():
    assert schema_path().name == "config.schema.yaml" and schema_path().exists()
    assert (template_dir() / "granulate.in.j2").exists()
