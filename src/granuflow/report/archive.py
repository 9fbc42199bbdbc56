"""A report's archive of its curves: every gsd.csv it read, copied byte for byte with its record, in
``<out>/curves/<frame>/<method>_<param>/f<f>_L<L>[_r<n>]/``.

Runs (dumps, restart files) are too big to commit and do not outlive the machine they ran on; the
curves are a few kB each. An archived record keeps what the report needs once the run is gone
(``archived``: whether the drum turned the bed, the run's versions and wall time), so
``granuflow report <out>/curves results/... --out <out>`` extends a committed report with new
runs, and the archive always holds exactly the curves of the last report written.
"""

from __future__ import annotations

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


def curve_dir(c: "Curve") -> Path:
    """Where a curve goes in the archive: the results layout's frame / method_param / point."""
    param = c.value or c.param
    point = f"f{c.fill:g}_L{c.liquid:g}" + (f"_r{c.replicate}" if c.replicate else "")
    return Path(c.frame) / f"{c.kind}_{param}" / point


def run_record(run) -> dict:
    """What the run behind a curve recorded on completion (versions, ranks, wall time), {} if it is gone."""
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


def write_archive(curves: list["Curve"], out: str | Path) -> Path:
    """``out``/curves holding exactly these curves; built aside and swapped in, so that reading from
    the old archive (an input of this report) and a failed write both leave a whole archive."""
    out = Path(out)
    final, build = out / ARCHIVE, out / f".{ARCHIVE}.new"
    shutil.rmtree(build, ignore_errors=True)
    for c in curves:
        where = build / curve_dir(c)
        where.mkdir(parents=True, exist_ok=True)
        (where / "gsd.csv").write_text(c.table)
        write_json(where / "gsd.json", archived_record(c))
    old = out / f".{ARCHIVE}.old"
    shutil.rmtree(old, ignore_errors=True)
    if final.exists():
        final.rename(old)
    build.rename(final)
    shutil.rmtree(old, ignore_errors=True)
    return final
