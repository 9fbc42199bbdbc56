"""Per-atom liquid content as a LAMMPS atomfile, read back with `variable q atomfile FILE`.

write_data drops the liquid content; this file carries it to the next scene exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import DumpError

LIQUID_COLUMN = "f_surfaceLiquidContent[0]"


def atomfile_from_dump(dump: Path, out: Path) -> int:
    """Write `out` from the last frame of a LIGGGHTS custom dump with id and liquid columns."""
    lines = Path(dump).read_text().splitlines()
    try:
        start = max(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    except ValueError:
        raise DumpError(f"{dump}: no 'ITEM: ATOMS' section") from None
    names = lines[start].split()[2:]
    if "id" not in names or LIQUID_COLUMN not in names:
        raise DumpError(f"{dump}: needs columns id and {LIQUID_COLUMN}, has {' '.join(names)}")
    rows = lines[start + 1:]
    table = np.loadtxt(rows, ndmin=2) if rows else np.empty((0, len(names)))
    if table.shape[1] != len(names):
        raise DumpError(f"{dump}: {table.shape[1]} columns, header names {len(names)}")
    ids = table[:, names.index("id")].astype(np.int64)
    liquid = table[:, names.index(LIQUID_COLUMN)]
    body = "\n".join(f"{i} {q:.17g}" for i, q in zip(ids, liquid))
    Path(out).write_text(f"# per-atom surfaceLiquidContent (volume fraction), from {Path(dump).name}\n"
                         f"{len(ids)}\n{body}\n")
    return len(ids)
