"""A report's archive of its curves: every gsd.csv it read, copied byte for byte with its record, in
``<out>/curves/<frame>/<method>_<param>/f<f>_L<L>[_r<n>]/``.

Runs (dumps, restart files) are too big to commit and do not outlive the machine they ran on; the
curves are a few kB each. An archived record keeps what the report needs once the run is gone
(``archived``: whether the drum turned the bed, the run's versions and wall time), so
``granuflow report <out>/curves results/... --out <out>`` extends a committed report with new
runs, and the archive always holds exactly the curves of the last report written.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from granuflow.errors import GranuflowError
from granuflow.io.tables import write_json
from granuflow.rundir import read_completion

if TYPE_CHECKING:
    from granuflow.report.comparison import Curve

ARCHIVE = "curves"
RUN_KEYS = ("config_hash", "granuflow", "liggghts", "np", "finished", "wall_seconds")
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._=+-]*")  # one path component, nothing that leaves the archive


def curve_dir(c: "Curve") -> Path:
    """Where a curve goes in the archive: the results layout's frame / method_param / point."""
    param = c.value or c.param
    point = f"f{c.fill:g}_L{c.liquid:g}" + (f"_r{c.replicate}" if c.replicate else "")
    parts = (c.frame, f"{c.kind}_{param}", point)
    bad = [x for x in parts if not NAME.fullmatch(x)]
    if bad:
        raise GranuflowError(f"{c.path}: {bad[0]!r} (frame, method or param of its record) cannot name a "
                             "directory of the archive: letters, digits and . _ = + - only")
    return Path(*parts)


def run_record(run) -> dict:
    """What the run behind a curve recorded on completion (versions, ranks, wall time), {} if it is gone."""
    if not run:
        return {}
    try:
        done = read_completion(run)
    except (TypeError, GranuflowError, OSError):
        return {}
    return {k: getattr(done, k) for k in RUN_KEYS}


def archived_record(c: "Curve") -> dict:
    """The curve's record with what the report would otherwise read from its run (kept from an
    earlier archive when the run is gone)."""
    earlier = c.record.get("archived")
    if isinstance(earlier, dict):
        return c.record
    return {**c.record, "archived": {"from": c.path, "bed_follows_drum": c.bed_follows_drum,
                                     "run": run_record(c.record.get("run"))}}


def layout(curves: list["Curve"]) -> dict[Path, "Curve"]:
    """Each curve's directory in the archive; GranuflowError if one cannot be named or two would share one."""
    where_of: dict = {}
    for c in curves:
        first = where_of.setdefault(curve_dir(c), c)
        if first is not c:
            raise GranuflowError(f"{c.path} and {first.path} ({c.label} and {first.label}) would share the archive's "
                                 f"{curve_dir(c)}; rename one's param")
    return where_of


def write_archive(where_of: dict[Path, "Curve"], out: str | Path) -> Path:
    """``out``/curves holding exactly these curves (``layout``); built aside and swapped in, so that
    reading from the old archive (an input of this report) and a failed write both leave a whole archive."""
    out = Path(out)
    final, build, old = out / ARCHIVE, out / f".{ARCHIVE}.new", out / f".{ARCHIVE}.old"
    shutil.rmtree(build, ignore_errors=True)
    for where, c in where_of.items():
        (build / where).mkdir(parents=True, exist_ok=True)
        (build / where / "gsd.csv").write_bytes(c.table)
        write_json(build / where / "gsd.json", archived_record(c))
    if old.exists() and not final.exists():  # an earlier swap died between its two renames
        old.rename(final)
    shutil.rmtree(old, ignore_errors=True)
    if final.exists():
        final.rename(old)
    try:
        build.rename(final)
    except OSError:
        if old.exists():
            old.rename(final)
        raise
    shutil.rmtree(old, ignore_errors=True)
    return final
