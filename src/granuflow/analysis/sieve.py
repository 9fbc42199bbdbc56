"""Sieving result of a completed `sieve` run: mass per level -> per-level table, GSD, plot.

Level i is the z interval the deck counted (from `level_margin` below plate i's plane up
to that far below the plate above; the pan from the box floor). The final atom dump is
classified into the same intervals here, so the table does not depend on log parsing.

GSD (sieve method): F(a) = mass that passed aperture a (everything on finer levels and
the pan) / total; F(0) = 0. If the top plate retained mass, a last point at the next
size up (the smallest skipped aperture, else the top aperture x sqrt 2: an open bin)
makes the table end at 1, as the gsd.csv contract requires. Sizes within 0.5 % of an
entry of gsd.SIEVE_SERIES_MM are written as that entry (1.414... mm -> 1.41), so that the
step functions of the network methods and of sieving jump at the same sizes and KS/W1
compare distributions, not rounding.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow.analysis import gsd as gsdmod
from granuflow.errors import DeckError, EngineError
from granuflow.io.dump import read_state
from granuflow.io.tables import write_csv

END_RE = re.compile(r"^GRANUFLOW end reason=(\S+) step=(\d+) t=(\S+)")
LEVEL_COLUMNS = ("aperture_mm", "z_plate", "mass", "mass_fraction", "n_particles", "n_fines", "n_seeds")
#: The dump prints masses with 6 significant digits (%g): the mass check allows that
#: rounding; the particle count check is exact.
MASS_RTOL = 1e-5


@dataclass
class SieveResult:
    aperture_mm: np.ndarray  # top plate first, pan (0) last
    z_plate: np.ndarray
    mass: np.ndarray
    n_particles: np.ndarray
    n_fines: np.ndarray
    n_seeds: np.ndarray
    end_reason: str
    end_time: float
    skipped_mm: list[float]
    fine_diameter_mm: float

    @property
    def total(self) -> float:
        return float(self.mass.sum())

    def gsd(self) -> gsdmod.GSD:
        order = np.argsort(self.aperture_mm)  # pan, finest ... coarsest
        a = self.aperture_mm[order]
        passed = np.cumsum(self.mass[order]) / self.total  # through plate k = levels below it
        sizes = [0.0] + list(a[1:])
        cum = [0.0] + list(passed[:-1])
        if cum[-1] < 1.0 - 1e-12:
            above = [s for s in self.skipped_mm if s > a[-1]]
            sizes.append(min(above) if above else a[-1] * math.sqrt(2))
            cum.append(1.0)
        cum = np.minimum(np.maximum.accumulate(np.array(cum)), 1.0)
        cum[-1] = 1.0 if cum[-1] > 1.0 - 1e-12 else cum[-1]
        return gsdmod.GSD(series_size(np.array(sizes)), cum)

    def level_rows(self) -> list[dict]:
        return [{"aperture_mm": a, "z_plate": z, "mass": m, "mass_fraction": m / self.total,
                 "n_particles": int(n), "n_fines": int(f), "n_seeds": int(s)}
                for a, z, m, n, f, s in zip(self.aperture_mm, self.z_plate, self.mass, self.n_particles,
                                            self.n_fines, self.n_seeds)]


def series_size(size_mm: np.ndarray, rtol: float = 5e-3) -> np.ndarray:
    """Snap sizes to the design's sieve series labels (gsd.SIEVE_SERIES_MM) when within rtol."""
    series = np.asarray(gsdmod.SIEVE_SERIES_MM, float)
    out = np.asarray(size_mm, float).copy()
    for k, v in enumerate(out):
        near = np.flatnonzero(np.isclose(series, v, rtol=rtol, atol=0.0))
        if len(near):
            out[k] = series[near[0]]
    return out


def end_of_run(log: Path) -> tuple[str, float]:
    """(reason, time) from the deck's `GRANUFLOW end` line: steady or time_limit."""
    if not log.exists():
        raise DeckError(f"{log} not found; run the deck first with `granuflow run {log.parent}`")
    for line in reversed(log.read_text(errors="replace").splitlines()):
        m = END_RE.match(line.strip())
        if m:
            return m.group(1), float(m.group(3))
    raise EngineError(f"{log} has no 'GRANUFLOW end' line: the sieve run did not finish; re-run it")


def analyse(run_dir: str | Path) -> SieveResult:
    run_dir = Path(run_dir)
    manifest_path = run_dir / "manifest.json"
    if not manifest_path.exists():
        raise DeckError(f"{run_dir} has no manifest.json: not a sieve deck; render one with "
                        "`granuflow render CONFIG --scene sieve ...`")
    manifest = json.loads(manifest_path.read_text())
    if manifest.get("scene", "sieve") != "sieve":
        raise DeckError(f"{run_dir} is a '{manifest['scene']}' run; `granuflow sieve` needs a sieve run")
    info = manifest["info"]
    final = run_dir / "post/final.atoms"
    if not final.exists():
        raise DeckError(f"{final} not found; run the deck first with `granuflow run {run_dir}`")
    state = read_state(final)
    reason, t_end = end_of_run(run_dir / "log.liggghts")
    z = state.x[:, 2]
    rows = {k: [] for k in ("a", "zp", "m", "n", "f", "s")}
    seen = np.zeros(len(state), bool)
    for lev in info["levels"]:
        inside = (z >= lev["zlo"]) & (z < lev["zhi"])
        seen |= inside
        rows["a"].append(lev["aperture"] * 1e3)
        rows["zp"].append(lev["z_plate"])
        rows["m"].append(float(state.mass[inside].sum()))
        rows["n"].append(int(inside.sum()))
        rows["f"].append(int((inside & (state.type == 1)).sum()))
        rows["s"].append(int((inside & (state.type == 2)).sum()))
    total = info["total_mass"]
    placed = info.get("particles", len(state))
    if not seen.all() or len(state) != placed or abs(float(state.mass.sum()) - total) > MASS_RTOL * total:
        raise EngineError(f"{run_dir}: mass not conserved ({state.mass.sum():.6g} kg in levels vs "
                          f"{total:.6g} kg placed; {len(state)} of {placed} particles, {int((~seen).sum())} outside every "
                          "level); check the lid and the log")
    cfg = manifest.get("config", {}).get("values", {})
    d_f = cfg.get("particles", {}).get("fines", {}).get("diameter", float(2 * state.radius.min()))
    return SieveResult(np.array(rows["a"]), np.array(rows["zp"]), np.array(rows["m"]), np.array(rows["n"]),
                       np.array(rows["f"]), np.array(rows["s"]), reason, t_end,
                       list(info.get("apertures_skipped_mm", [])), d_f * 1e3)


def write_gsd_csv(path: str | Path, result: SieveResult, param: str = "") -> Path:
    """gsd.csv (method `sieve`), the same columns and writer as the network methods."""
    return write_csv(path, gsdmod.gsd_rows(result.gsd(), "sieve", param, result.fine_diameter_mm))


def write_levels_csv(path: str | Path, result: SieveResult) -> Path:
    rows = result.level_rows()
    return write_csv(path, {k: np.array([r[k] for r in rows]) for k in LEVEL_COLUMNS})


def plot(path: str | Path, result: SieveResult, title: str = "") -> Path:
    """Mass fraction per level (bars) and the cumulative GSD."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = result.gsd()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    labels = ["pan" if a == 0 else f"{a:.2f}" for a in result.aperture_mm]
    ax1.bar(labels, result.mass / result.total)
    ax1.set_xlabel("retained on sieve (mm)")
    ax1.set_ylabel("mass fraction")
    ax2.step(g.size_mm / result.fine_diameter_mm, g.cum_mass_fraction, where="post", marker="o")
    ax2.set_xlabel("s / d_f")
    ax2.set_ylabel("cumulative mass fraction")
    ax2.set_ylim(0, 1.02)
    fig.suptitle(title or f"sieving ({result.end_reason} at t = {result.end_time:.3g} s)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
