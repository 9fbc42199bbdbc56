"""Where the project's non-Python files live (templates, schema).

They sit at the repository root (`templates/`, `workflow/schemas/`), beside
the Snakefile that also uses them; the package is installed editable from
that checkout. GRANUFLOW_HOME overrides the root.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import GranuflowError


def project_root() -> Path:
    env = os.environ.get("GRANUFLOW_HOME")
    root = Path(env) if env else Path(__file__).resolve().parents[2]
    if not (root / "templates").is_dir() or not (root / "workflow" / "schemas").is_dir():
        raise GranuflowError(f"granuflow's templates/ and workflow/schemas/ are not under {root}; "
                             "install with `pip install -e .` from the repository or set GRANUFLOW_HOME")
    return root


def schema_path() -> Path:
    return project_root() / "workflow" / "schemas" / "config.schema.yaml"


def template_dir() -> Path:
    return project_root() / "templates" / "liggghts"
