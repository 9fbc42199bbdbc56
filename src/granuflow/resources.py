"""Where the package's non-Python files live: the deck templates and the config schema.

They are kept at the repository root (`templates/`, `workflow/schemas/`, beside the
Snakefile) and installed inside the package as `granuflow.templates` and
`granuflow.schemas` (pyproject's package-dir), so that an installed granuflow finds
them from any directory.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from granuflow.errors import GranuflowError

#: In a checkout (editable install) the same folders, where setuptools' editable finder does not map them.
_CHECKOUT = {"granuflow.templates": "templates", "granuflow.schemas": "workflow/schemas"}


def _package_dir(package: str) -> Path:
    try:  # data directories are namespace packages (no __init__.py): take their one location
        spec = importlib.util.find_spec(package)
    except ModuleNotFoundError:
        spec = None
    path = Path(list(spec.submodule_search_locations)[0]) if spec and spec.submodule_search_locations else None
    if path is None or not path.is_dir():
        path = Path(__file__).resolve().parents[2] / _CHECKOUT[package]
    if not path.is_dir():
        raise GranuflowError(f"granuflow's {package} data is missing from this installation; "
                             "reinstall with `pip install .` (or `pip install -e .`) from the repository")
    return path


def schema_path() -> Path:
    return _package_dir("granuflow.schemas") / "config.schema.yaml"


def template_dir(engine: str = "liggghts") -> Path:
    return _package_dir("granuflow.templates") / engine
