"""CSV tables (columns as named numpy arrays) and the provenance record written beside them."""

from __future__ import annotations

import csv
import functools
import importlib.metadata
import json
import os
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from granuflow import __version__
from granuflow.errors import TableError
from granuflow.rundir import sha256

FLOAT_FORMAT = "{:.9g}"  # 9 significant digits: ample for forces and sizes


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write columns in order; integers as integers, floats with FLOAT_FORMAT, text as is.

    One str.format per row over Python lists: ~3x faster than np.savetxt."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = [_quoted(np.asarray(v)) for v in columns.values()]
    row = ",".join("{:d}" if a.dtype.kind in "iub" else "{}" if a.dtype.kind in "US" else FLOAT_FORMAT
                   for a in arrays)
    if arrays and len(arrays[0]) and all(a.dtype.kind in "ib" or (a.dtype.kind == "u" and a.itemsize < 8)
                                         for a in arrays):
        with open(path, "wb") as fh:  # integer tables (labels.csv): formatted by polars or numpy, same text
            fh.write((",".join(columns) + "\n").encode())
            fh.write(_int_rows_polars(arrays) or _int_rows(arrays))
        return path
    with open(path, "w", newline="") as fh:
        fh.write(",".join(columns) + "\n")
        if arrays and len(arrays[0]):
            if len(arrays[0]) >= _DISTINCT_MIN_ROWS and all(a.dtype.kind in "iubfUS" for a in arrays):
                fh.write("\n".join(map(",".join, zip(*map(_column_text, arrays)))))
            else:
                lists = [a.astype(np.int64).tolist() if a.dtype.kind == "b" else a.tolist() for a in arrays]
                fh.write("\n".join(map(row.format, *lists)))
            fh.write("\n")
    return path


def _quoted(a: np.ndarray) -> np.ndarray:
    """Text with a comma, quote or line break quoted as CSV wants it (a log line in bench tables);
    other columns unchanged."""
    if a.dtype.kind not in "US" or not len(a):
        return a
    text = a.astype(str)
    bad = (np.char.find(text, ",") >= 0) | (np.char.find(text, '"') >= 0) | (np.char.find(text, "\n") >= 0)
    if not bad.any():
        return a
    text = text.astype(object)
    text[bad] = ['"' + v.replace('"', '""') + '"' for v in text[bad]]
    return text.astype(str)


#: Long tables format each distinct float once (granules.csv: most granules are singlets).
_DISTINCT_MIN_ROWS = 10_000


def _column_text(a: np.ndarray) -> list[str]:
    """One column as the strings write_csv's row format gives its values."""
    if a.dtype.kind in "iub":
        return list(map(str, (a.astype(np.int64) if a.dtype.kind == "b" else a).tolist()))
    if a.dtype.kind != "f":
        return list(map(str, a.tolist()))
    a = np.ascontiguousarray(a, np.float64)
    fmt = FLOAT_FORMAT.format
    bits, inverse = np.unique(a.view(np.int64), return_inverse=True)  # bit patterns: -0.0 stays apart
    if 2 * len(bits) < len(a):
        return np.array(list(map(fmt, bits.view(np.float64).tolist())), object)[inverse.ravel()].tolist()
    return list(map(fmt, a.tolist()))


def _int_rows_polars(arrays) -> bytes | None:
    """The text of _int_rows by polars' CSV writer (~6x faster), or None without polars."""
    try:
        import polars as pl
    except ImportError:
        return None
    import io

    frame = pl.DataFrame({f"c{k}": np.asarray(a).astype(np.int64) for k, a in enumerate(arrays)})
    buf = io.BytesIO()
    frame.write_csv(buf, include_header=False, line_terminator="\n", separator=",")
    return buf.getvalue()


def _int_rows(arrays) -> bytes:
    """Rows of integer columns as "a,b\\n" text, as "{:d}" writes them (~2x faster than
    str.format): each column's decimal digits go into a fixed-width byte matrix, leading
    zeros become 0 bytes, and the 0 bytes are dropped."""
    n = len(arrays[0])
    blocks = []
    for a in arrays:
        a = np.asarray(a).astype(np.int64)
        mag = np.abs(a)
        top = int(mag.max(initial=0))
        if top < 0:  # abs(INT64_MIN) overflows
            raise OverflowError("integer column holds -2**63")
        w = len(str(top))
        dt = np.uint32 if top < 2**32 else np.uint64
        v = mag.astype(dt)
        mat = np.empty((n, w + 2), np.uint8)  # sign, w digits, separator
        ten = dt(10)
        for k in range(w, 0, -1):
            q = v // ten
            mat[:, k] = (v - q * ten).astype(np.uint8) + 48
            v = q
        digits = (np.searchsorted(10 ** np.arange(1, w, dtype=np.int64), mag, side="right") + 1 if w > 1
                  else np.ones(n, np.int64))
        mat[:, 1:w + 1][np.arange(1, w + 1) < (w + 1 - digits)[:, None]] = 0
        mat[:, 0] = np.where(a < 0, 45, 0)  # '-'
        mat[:, w + 1] = 44  # ','
        blocks.append(mat)
    mat = np.concatenate(blocks, axis=1)
    mat[:, -1] = 10  # the last separator is the newline
    flat = mat.ravel()
    return flat[flat != 0].tobytes()


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a small CSV; numeric columns become float arrays, others text. Blank lines at the
    end are ignored. TableError naming the file (and line) if it cannot be read, is empty, names a
    column twice or has a row with another number of values than the header (a cut file)."""
    try:
        with open(path, newline="") as fh:
            reader = csv.reader(fh)
            rows, lines = [], []
            for row in reader:
                rows.append(row)
                lines.append(reader.line_num)
    except OSError as exc:
        raise TableError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise TableError(f"{path}: not a text CSV ({exc.reason} at byte {exc.start})") from None
    except csv.Error as exc:
        raise TableError(f"{path}, line {reader.line_num}: {exc}") from None
    while rows and not rows[-1]:
        rows.pop()
    if not rows:
        raise TableError(f"{path}: empty file; expected a header line")
    header, body = rows[0], rows[1:]
    seen = set()
    for name in header:
        if name in seen:
            raise TableError(f"{path}, line {lines[0]}: column '{name}' appears twice")
        seen.add(name)
    ragged = [k for k, r in enumerate(body) if len(r) != len(header)]
    if ragged:
        k = ragged[0]
        raise TableError(f"{path}, line {lines[k + 1]}: {len(body[k])} value(s), the header (line {lines[0]}) "
                         f"names {len(header)}")
    out = {}
    for k, name in enumerate(header):
        values = [r[k] for r in body]
        try:
            out[name] = np.array(values, float)
        except ValueError:
            out[name] = np.array(values)
    return out


@functools.lru_cache(maxsize=256)
def _sha256_of(path: str, inode: int, size: int, mtime_ns: int) -> str:
    return sha256(path)


def file_sha256(path: str | Path) -> str:
    """rundir.sha256 of a file, remembered per (path, inode, size, mtime) within the process, so that
    the outputs of several methods on one dump hash it once."""
    st = Path(path).stat()
    return _sha256_of(str(Path(path).resolve()), st.st_ino, st.st_size, st.st_mtime_ns)


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine() -> dict:
    """The CPU and the numerical libraries a run ran on: a coupled (fluid) run is repeatable on one
    machine but not across CPUs, whose OpenBLAS kernels round differently (docs/settling.md). Never raises."""
    return dict(_machine())


@functools.lru_cache(maxsize=1)
def _machine() -> tuple:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text(errors="replace").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (("cpu", cpu or platform.machine()), ("cores", os.cpu_count()), ("numpy", np.__version__),
            ("scipy", _version("scipy")), ("blas", _blas()))


def _blas() -> str:
    """The BLAS kernels numpy and scipy run, as loaded: OpenBLAS picks them per CPU at run time
    ('Haswell', 'SkylakeX', ...), which is what makes a coupled run differ across machines."""
    try:
        import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS)
        from threadpoolctl import threadpool_info

        libs = [i for i in threadpool_info() if i.get("user_api") == "blas"]
    except Exception:  # provenance never fails a run
        return ""
    return "; ".join(f"{i.get('internal_api')} {i.get('version')} {i.get('architecture')} ({Path(i.get('filepath', '')).name})"
                     for i in libs)


def provenance(inputs: dict[str, str | Path | None], parameters: dict, **results) -> dict:
    """What made an output: granuflow and library versions, input hashes, parameters, results.
    Versions come from the installed distributions: nothing is imported for them."""
    return {
        "granuflow": __version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv),
        "python": platform.python_version(),
        "machine": {k: v for k, v in machine().items() if k in ("cpu", "cores", "blas")},  # versions: "libraries"
        "libraries": {"numpy": np.__version__, "scipy": _version("scipy"), "igraph": _version("igraph"),
                      "leidenalg": _version("leidenalg")},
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
