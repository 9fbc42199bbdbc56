"""CSV tables (columns as named numpy arrays) and the provenance record written beside them."""

from __future__ import annotations

import csv
import hashlib
import json
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from . import __version__

FLOAT_FORMAT = "{:.9g}"  # 9 significant digits: ample for forces and sizes


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write columns in order; integers as integers, floats with FLOAT_FORMAT, text as is.

    One str.format per row over Python lists: ~3x faster than np.savetxt."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = [np.asarray(v) for v in columns.values()]
    row = ",".join("{:d}" if a.dtype.kind in "iub" else "{}" if a.dtype.kind in "US" else FLOAT_FORMAT
                   for a in arrays)
    with open(path, "w", newline="") as fh:
        fh.write(",".join(columns) + "\n")
        if arrays and len(arrays[0]):
            lists = [a.astype(np.int64).tolist() if a.dtype.kind == "b" else a.tolist() for a in arrays]
            fh.write("\n".join(map(row.format, *lists)))
            fh.write("\n")
    return path


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a small CSV; numeric columns become float arrays."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ValueError(f"{path}: empty CSV")
    header, body = rows[0], rows[1:]
    out = {}
    for k, name in enumerate(header):
        values = [r[k] for r in body]
        try:
            out[name] = np.array(values, float)
        except ValueError:
            out[name] = np.array(values)
    return out


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 22), b""):
            h.update(chunk)
    return h.hexdigest()


def provenance(inputs: dict[str, str | Path | None], parameters: dict, **results) -> dict:
    """What made an output: granuflow and library versions, input hashes, parameters, results."""
    import igraph
    import scipy

    return {
        "granuflow": __version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv),
        "python": platform.python_version(),
        "libraries": {"numpy": np.__version__, "scipy": scipy.__version__, "igraph": igraph.__version__},
        "inputs": {k: {"path": str(p), "sha256": file_sha256(p)} for k, p in inputs.items() if p is not None},
        "parameters": parameters,
        **results,
    }


def write_json(path: str | Path, record: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2, default=_jsonable) + "\n")
    return path


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
