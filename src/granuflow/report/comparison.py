"""The method comparison across a sweep: every gsd.csv of a results tree, summarised and plotted.

Figures follow the study: per sweep point all methods together; per method the effect of
fill level (each L) and of liquid content (each f); and, for the network methods, the
granulated state against the wetted, unrotated control.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow.analysis.gsd import GSD, distances, read_gsd_csv
from granuflow.errors import GranuflowError
from granuflow.io.tables import read_csv, write_csv
from granuflow.report.figures import plot_gsd

_NETWORK = re.compile(r"granules/(?P<frame>start|final)/(?P<method>component|leiden)_(?P<param>[^/]+)/"
                      r"f(?P<fill>[0-9.]+)_L(?P<liquid>[0-9.]+)/gsd\.csv$")
_SIEVE = re.compile(r"sieve/f(?P<fill>[0-9.]+)_L(?P<liquid>[0-9.]+)/gsd\.csv$")
_SYMBOL = {"component": "zeta", "leiden": "gamma"}


@dataclass(frozen=True)
class Curve:
    method: str
    param: str
    frame: str
    fill: float
    liquid: float
    gsd: GSD
    fine_diameter_mm: float
    binned: GSD | None = None  # on the sieve series (gsd_sieve.csv), to compare like with like
    spanning: float = float("nan")  # mass fraction in granules that wrap the periodic slab (lower-bound sizes)

    @property
    def on_sieves(self) -> GSD:
        return self.binned if self.binned is not None else self.gsd

    @property
    def label(self) -> str:
        knob = f" {_SYMBOL[self.method]}={self.param}" if self.method in _SYMBOL else ""
        return f"{self.method}{knob}"


def _spanning(granules_csv: Path) -> float:
    if not granules_csv.exists():
        return float("nan")
    t = read_csv(granules_csv)
    if "spans_period" not in t or not len(t["mass"]):
        return float("nan")
    return float(np.sum(t["mass"][t["spans_period"] > 0]) / np.sum(t["mass"]))


def collect(results: Path) -> list[Curve]:
    """Every network and sieve GSD below `results` (the layout the Snakefile writes)."""
    curves = []
    for path in sorted(Path(results).rglob("gsd.csv")):
        rel = path.relative_to(results).as_posix()
        m = _NETWORK.search(rel)
        if m:
            _, gsd, d_f = read_gsd_csv(path)
            binned_path = path.with_name("gsd_sieve.csv")
            binned = read_gsd_csv(binned_path)[1] if binned_path.exists() else None
            curves.append(Curve(m["method"], m["param"], m["frame"], float(m["fill"]), float(m["liquid"]), gsd, d_f,
                                binned, _spanning(path.with_name("granules.csv"))))
            continue
        m = _SIEVE.search(rel)
        if m:
            _, gsd, d_f = read_gsd_csv(path)
            curves.append(Curve("sieve", "", "final", float(m["fill"]), float(m["liquid"]), gsd, d_f))
    if not curves:
        raise GranuflowError(f"no gsd.csv under {results}; run the sweep first (`snakemake`)")
    return curves


def summary(curves: list[Curve]) -> dict[str, np.ndarray]:
    """One row per curve: quantiles, KS / W1(log size) against the sieve at the same point
    (network GSDs binned on the sieve series first), and the mass fraction whose size is only a
    lower bound because its granule wraps the periodic slab."""
    sieve = {(c.fill, c.liquid): c.gsd for c in curves if c.method == "sieve"}
    rows = []
    for c in curves:
        ref = sieve.get((c.fill, c.liquid))
        d = distances(c.on_sieves, ref) if ref is not None and c.method != "sieve" else {"ks": np.nan, "w1_log": np.nan}
        q = c.gsd.quantiles()
        rows.append((c.method, c.param, c.frame, c.fill, c.liquid, q["d10_mm"], q["d50_mm"], q["d90_mm"],
                     d["ks"], d["w1_log"], c.spanning))
    names = ["method", "param", "frame", "fill", "liquid", "d10_mm", "d50_mm", "d90_mm", "ks_vs_sieve",
             "w1_log_vs_sieve", "spanning_mass_fraction"]
    cols = list(zip(*rows))
    return {n: np.array(v) for n, v in zip(names, cols)}


def figures(curves: list[Curve], out: Path) -> list[Path]:
    out = Path(out)
    made = []
    final = [c for c in curves if c.frame == "final"]
    d_f = curves[0].fine_diameter_mm
    points = sorted({(c.fill, c.liquid) for c in final})
    for f, q in points:
        here = [c for c in final if (c.fill, c.liquid) == (f, q)]
        made.append(plot_gsd([(c.label, c.gsd) for c in here], out / f"methods_f{f:g}_L{q:g}.png", d_f,
                             f"all methods, f = {f:g}, L = {q:g}"))
    for key in sorted({(c.method, c.param) for c in final}):
        mine = [c for c in final if (c.method, c.param) == key]
        name = f"{key[0]}{'_' + key[1] if key[1] else ''}"
        for q in sorted({c.liquid for c in mine}):
            sel = sorted((c for c in mine if c.liquid == q), key=lambda c: c.fill)
            if len(sel) > 1:
                made.append(plot_gsd([(f"f = {c.fill:g}", c.gsd) for c in sel], out / f"{name}_fill_L{q:g}.png",
                                     d_f, f"{sel[0].label}: effect of fill level, L = {q:g}"))
        for f in sorted({c.fill for c in mine}):
            sel = sorted((c for c in mine if c.fill == f), key=lambda c: c.liquid)
            if len(sel) > 1:
                made.append(plot_gsd([(f"L = {c.liquid:g}", c.gsd) for c in sel], out / f"{name}_liquid_f{f:g}.png",
                                     d_f, f"{sel[0].label}: effect of liquid content, f = {f:g}"))
    starts = {(c.method, c.param, c.fill, c.liquid): c for c in curves if c.frame == "start"}
    for c in final:
        s = starts.get((c.method, c.param, c.fill, c.liquid))
        if s is not None:
            made.append(plot_gsd([("granulated", c.gsd), ("wetted, not rotated", s.gsd)],
                                 out / f"control_{c.method}_{c.param}_f{c.fill:g}_L{c.liquid:g}.png", d_f,
                                 f"{c.label}: granulation vs control, f = {c.fill:g}, L = {c.liquid:g}"))
    return made


def report(results: Path, out: Path) -> tuple[Path, list[Path]]:
    curves = collect(results)
    table = write_csv(Path(out) / "summary.csv", summary(curves))
    return table, figures(curves, out)
