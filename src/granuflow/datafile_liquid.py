"""Per-atom liquid content as a LAMMPS atomfile, read back with `variable q atomfile FILE`.

write_data drops the liquid content; this file carries it to the next scene exactly.
"""

from __future__ import annotations

from pathlib import Path

from .dump import read_state
from .errors import DumpError


def atomfile_from_dump(dump: Path, out: Path) -> int:
    """Write `out` from the last frame of a LIGGGHTS custom dump with id and liquid columns."""
    frame_state = read_state(dump)
    if not frame_state.liquid.any() and "surfaceLiquidContent" not in Path(dump).read_text()[:4096]:
        raise DumpError(f"{dump}: has no f_surfaceLiquidContent[0] column to carry liquid from")
    body = "\n".join(f"{i} {q:.17g}" for i, q in zip(frame_state.id, frame_state.liquid))
    Path(out).write_text(f"# per-atom surfaceLiquidContent (volume fraction), from {Path(dump).name}\n"
                         f"{len(frame_state)}\n{body}\n")
    return len(frame_state)
