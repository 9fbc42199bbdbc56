"""Sieving result of a completed `sieve` run: mass per level -> per-level table, GSD, plot.

Level i is the z interval the deck counted (from `level_margin` below plate i's plane up
to that far below the plate above; the pan from the box floor). The final atom dump is
classified into the same intervals here, so the table does not depend on log parsing.

GSD (sieve method): F(a) = mass that passed aperture a (everything on finer levels and
the pan) / total; F(0) = 0. If the top plate retained mass, the table ends at 1 with a last
point at the smallest skipped aperture (the bridge-network bound says everything passes it),
else at size inf: that mass is only known to be larger than the top sieve (censored), and
quantiles that fall in it are inf, never an invented size. Sizes within 0.5 % of an
entry of the run's sieve series (its manifest) are written as that entry (1.414... mm -> 1.41),
so that the step functions of the network methods and of sieving jump at the same sizes and
KS/W1 compare distributions, not rounding.

The run's end (steady or time limit, and when) is its completion record's; the levels and
masses are its manifest's: nothing here re-reads the log.

The GSD over shaking time (gsd_time.csv) comes from the deck's level-mass checks (post/levels.txt):
at every check, the GSD the run would give if it ended there, and its distance to the final one.
The sieving GSD keeps moving while granules erode, so this says what a shorter `time_limit` costs.
A run that has not finished (running, or cut off between restarts) has only those checks: `progress`
gives its GSD at each of them against the latest, never a gsd.csv. Two such tables, finished or not, are
compared at the shaking times both have reached (`compare_progress`, `granuflow sieve-compare`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow.analysis import gsd as gsdmod
from granuflow.errors import DeckError, EngineError
from granuflow.io.dump import read_state
from granuflow.io.records import read_json_record
from granuflow.io.tables import read_csv, write_csv
from granuflow.rundir import COMPLETE, read_completion, read_manifest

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
    sieve_series_mm: tuple[float, ...]
    mode: str  # shaking mode
    record: dict  # where it came from (run, point, frame, series), for gsd.json

    @property
    def total(self) -> float:
        return float(self.mass.sum())

    def gsd(self) -> gsdmod.GSD:
        return level_gsd(self.aperture_mm, self.mass, self.skipped_mm, self.sieve_series_mm)

    def level_rows(self) -> list[dict]:
        return [{"aperture_mm": a, "z_plate": z, "mass": m, "mass_fraction": m / self.total,
                 "n_particles": int(n), "n_fines": int(f), "n_seeds": int(s)}
                for a, z, m, n, f, s in zip(self.aperture_mm, self.z_plate, self.mass, self.n_particles,
                                            self.n_fines, self.n_seeds)]


def level_gsd(aperture_mm, mass, skipped_mm, series_mm) -> gsdmod.GSD:
    """The sieving GSD of the mass on each level (aperture 0 = the pan; any order)."""
    aperture_mm, mass = np.asarray(aperture_mm, float), np.asarray(mass, float)
    order = np.argsort(aperture_mm)  # pan, finest ... coarsest
    a = aperture_mm[order]
    passed = np.cumsum(mass[order]) / mass.sum()  # through plate k = levels below it
    sizes = [0.0] + list(a[1:])
    cum = [0.0] + list(passed[:-1])
    if cum[-1] < 1.0 - 1e-12:
        above = [s for s in skipped_mm if s > a[-1]]
        sizes.append(min(above) if above else math.inf)
        cum.append(1.0)
    cum = np.minimum(np.maximum.accumulate(np.array(cum)), 1.0)
    cum[-1] = 1.0 if cum[-1] > 1.0 - 1e-12 else cum[-1]
    return gsdmod.GSD(series_size(np.array(sizes), series_mm), cum)


def series_size(size_mm: np.ndarray, series_mm, rtol: float = 5e-3) -> np.ndarray:
    """Snap sizes to the sieve series' labels when within rtol (1.41421 mm -> 1.41)."""
    series = np.asarray(series_mm, float)
    out = np.asarray(size_mm, float).copy()
    for k, v in enumerate(out):
        near = np.flatnonzero(np.isclose(series, v, rtol=rtol, atol=0.0))
        if len(near):
            out[k] = series[near[0]]
    return out


def _sieve_manifest(run_dir: Path):
    manifest = read_manifest(run_dir)
    if manifest.scene != "sieve":
        raise DeckError(f"{run_dir} is a '{manifest.scene}' run; `granuflow sieve` needs a sieve run")
    return manifest


def analyse(run_dir: str | Path) -> SieveResult:
    run_dir = Path(run_dir)
    manifest = _sieve_manifest(run_dir)
    done = read_completion(run_dir)
    if done.end_reason is None:
        raise EngineError(f"{run_dir}: the completion record has no end reason: the sieve run did not finish; "
                          f"run it again with `granuflow run --force {run_dir}`")
    info = manifest.info
    state = read_state(run_dir / manifest.run.frames["final"]["atoms"])
    z = state.x[:, 2]
    rows = {k: [] for k in ("m", "n", "f", "s")}
    seen = np.zeros(len(state), bool)
    for lev in info["levels"]:
        inside = (z >= lev["zlo"]) & (z < lev["zhi"])
        seen |= inside
        rows["m"].append(float(state.mass[inside].sum()))
        rows["n"].append(int(inside.sum()))
        rows["f"].append(int((inside & (state.type == manifest.fine_type)).sum()))
        rows["s"].append(int((inside & (state.type == manifest.seed_type)).sum()))
    total, placed = info["total_mass"], info["particles"]
    if not seen.all() or len(state) != placed or abs(float(state.mass.sum()) - total) > MASS_RTOL * total:
        raise EngineError(f"{run_dir}: mass not conserved ({state.mass.sum():.6g} kg in levels vs "
                          f"{total:.6g} kg placed; {len(state)} of {placed} particles, {int((~seen).sum())} outside every "
                          "level); check the lid and the log")
    return _result(run_dir, manifest, np.array(rows["m"]), (np.array(rows["n"]), np.array(rows["f"]),
                   np.array(rows["s"])), done.end_reason, done.end_time, frame="final")


def _result(run_dir: Path, manifest, mass: np.ndarray, counts, end_reason: str, end_time: float,
            **record) -> SieveResult:
    """A SieveResult on the manifest's levels (top plate first) with its record."""
    info = manifest.info
    record = {"run": str(run_dir), "scene": "sieve", "point": manifest.point.to_json(), **record,
              "config_hash": manifest.config.hash, "sieve_series_mm": list(manifest.sieve_series_mm),
              "end_reason": end_reason, "end_time_s": end_time, "apertures_skipped_mm": info["apertures_skipped_mm"]}
    return SieveResult(np.array([lev["aperture"] * 1e3 for lev in info["levels"]]),
                       np.array([lev["z_plate"] for lev in info["levels"]]), np.asarray(mass, float), *counts,
                       end_reason, float(end_time), list(info["apertures_skipped_mm"]), manifest.fine_diameter * 1e3,
                       manifest.sieve_series_mm, info["shaking"]["mode"], record)


LEVELS_FILE = "post/levels.txt"
_RESUMED = "# resumed at t ="


def level_history(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Check times [s] and the mass on each level then [kg] (columns in the manifest's level order,
    top plate first) from the deck's post/levels.txt. After a resume the resumed run's lines replace
    the interrupted run's from the restart's time on."""
    run_dir = Path(run_dir)
    path = run_dir / LEVELS_FILE
    ids = [lev["id"] for lev in read_manifest(run_dir).info["levels"]]
    rows: dict[float, list[float]] = {}
    header = None
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if line.startswith(_RESUMED):
            t0 = float(line[len(_RESUMED):])
            rows = {t: m for t, m in rows.items() if t <= t0 * (1 + 1e-9)}
        elif line.startswith("t "):
            header = line.split()[1:]
        elif line.strip() and not line.startswith("#"):
            if header is None:
                raise DeckError(f"{path}:{n}: a level check before the header line")
            values = [float(v) for v in line.split()]
            if len(values) != len(header) + 1:
                raise DeckError(f"{path}:{n}: {len(values) - 1} level masses for {len(header)} levels")
            rows[values[0]] = values[1:]
    if header is None or sorted(header) != sorted(ids):
        raise DeckError(f"{path}: levels {header} are not the manifest's {ids}; re-render the run")
    order = [header.index(i) for i in ids]
    times = np.array(sorted(rows))
    return times, np.array([[rows[t][k] for k in order] for t in times]).reshape(len(times), len(ids))


def level_column(aperture_mm: float) -> str:
    """The over-time tables' column for the share on a level."""
    return "on_pan" if aperture_mm == 0 else f"on_{aperture_mm:.3g}mm"


def time_columns(result: SieveResult, times: np.ndarray, masses: np.ndarray, *, reference: str = "final",
                 total: float | None = None) -> dict[str, np.ndarray]:
    """gsd_time.csv: at each check the GSD's quantiles, its KS and W1 (ln size, on the sieve series) to
    ``result``'s GSD (the final one, or the latest check's: ``reference`` names it), the mass on each
    level, and the share of the mass inside the levels (the rest is in flight above the top level)."""
    final = result.gsd()
    total = result.total if total is None else total
    ks, w1 = f"ks_to_{reference}", f"w1_log_to_{reference}"
    cols: dict[str, list] = {k: [] for k in ("time_s", "counted_mass_fraction", "d10_mm", "d50_mm", "d90_mm",
                                            ks, w1)}
    names = [level_column(a) for a in result.aperture_mm]
    cols.update({k: [] for k in names})
    for t, m in zip(times, masses):
        g = dataclasses.replace(result, mass=np.asarray(m, float)).gsd()
        d = gsdmod.distances(g, final, grid=result.sieve_series_mm)
        for k, v in (("time_s", t), ("counted_mass_fraction", m.sum() / total), *g.quantiles().items(),
                     (ks, d["ks"]), (w1, d["w1_log"]), *zip(names, m / m.sum())):
            cols[k].append(v)
    return {k: np.array(v, float) for k, v in cols.items()}


def progress(run_dir: str | Path) -> tuple[SieveResult, dict[str, np.ndarray]]:
    """The level checks of a sieve run, finished or not: its latest check as a result (level masses only,
    no particle counts; end_reason "unfinished" unless the run completed, then its own) and the GSD at
    every check so far against it. A finished run's table is the one two sieves are compared by."""
    run_dir = Path(run_dir)
    manifest = _sieve_manifest(run_dir)
    done = read_completion(run_dir) if (run_dir / COMPLETE).exists() else None
    if not (run_dir / LEVELS_FILE).exists():
        raise DeckError(f"{run_dir}: no {LEVELS_FILE}: the run has not reached its first level check "
                        "(or was interrupted before its first restart file, which drops it)")
    times, masses = level_history(run_dir)
    if not len(times):
        raise DeckError(f"{run_dir}: {LEVELS_FILE} has no level check yet")
    none = np.zeros(len(masses[-1]), int)
    finished = done is not None and done.end_reason is not None
    latest = _result(run_dir, manifest, masses[-1], (none, none, none), done.end_reason if finished else "unfinished",
                     times[-1], frame="latest check")
    return latest, time_columns(latest, times, masses, reference="latest", total=manifest.info["total_mass"])


#: What a progress table's record (sieve_progress.json) must hold to rebuild its GSDs.
PROGRESS_KEYS = ("level_apertures_mm", "apertures_skipped_mm", "sieve_series_mm", "point")


def progress_record(latest: SieveResult) -> dict:
    """The record written beside a progress table: the run's, saying whether it finished, with the level
    apertures in the table's column order (so the table can be compared without its deck)."""
    finished = latest.end_reason != "unfinished"
    what = (f"the level checks of a finished DEM sieve ({latest.end_reason} at t = {latest.end_time:.6g} s); its GSD is "
            "`granuflow sieve DIR`'s gsd.csv" if finished else
            f"NOT FINISHED: the level checks of a DEM sieve up to t = {latest.end_time:.6g} s; no gsd.csv exists for it")
    return {"what": what, "finished": finished, **latest.record,
            "level_apertures_mm": latest.aperture_mm.tolist()}


@dataclass
class Progress:
    """A progress table read back: check times, the share of the levelled mass on each level, its record."""

    time_s: np.ndarray
    shares: np.ndarray  # (checks, levels), columns as record["level_apertures_mm"]
    record: dict
    path: Path

    def gsd(self, k: int) -> gsdmod.GSD:
        r = self.record
        return level_gsd(r["level_apertures_mm"], self.shares[k], r["apertures_skipped_mm"], r["sieve_series_mm"])


def read_progress(csv_path: str | Path) -> Progress:
    """sieve_progress.csv and the record beside it (same name, .json)."""
    csv_path = Path(csv_path)
    rec_path = csv_path.with_suffix(".json")
    redo = "`granuflow sieve DIR --progress` writes both"
    record = read_json_record(rec_path, f"{csv_path}: no record {rec_path.name} beside it ({redo})", redo, DeckError)
    missing = [k for k in PROGRESS_KEYS if k not in record]
    if missing:
        raise DeckError(f"{rec_path}: missing {', '.join(missing)}: cannot rebuild the GSDs of {csv_path.name}")
    cols = read_csv(csv_path)
    names = [level_column(a) for a in record["level_apertures_mm"]]
    absent = [n for n in names if n not in cols]
    if absent:
        raise DeckError(f"{csv_path}: no column {', '.join(absent)} for the record's level apertures")
    return Progress(np.asarray(cols["time_s"], float), np.column_stack([cols[n] for n in names]).astype(float),
                    record, csv_path)


def compare_progress(a: Progress, b: Progress, rtol: float = 1e-6) -> dict[str, np.ndarray]:
    """Two sieves at the same shaking times (the checks both have): d50 of each and b against a, the signed
    shift on ln size (> 0: b coarser), KS and W1, on the sieve series both share."""
    grid = sorted(set(a.record["sieve_series_mm"]) & set(b.record["sieve_series_mm"]))
    if not grid:
        raise DeckError(f"{a.path} and {b.path} share no sieve aperture")
    ka, kb = [], []
    for i, t in enumerate(a.time_s):
        j = np.flatnonzero(np.isclose(b.time_s, t, rtol=rtol, atol=0.0))
        if len(j):
            ka.append(i)
            kb.append(int(j[0]))
    if not ka:
        raise DeckError(f"{a.path} and {b.path} have no check time in common")
    cols: dict[str, list] = {k: [] for k in ("time_s", "d50_a_mm", "d50_b_mm", "shift_log_b_vs_a", "ks", "w1_log")}
    for i, j in zip(ka, kb):
        ga, gb = a.gsd(i), b.gsd(j)
        d = gsdmod.distances(ga, gb, grid=grid)
        for k, v in (("time_s", a.time_s[i]), ("d50_a_mm", ga.quantile(0.5)), ("d50_b_mm", gb.quantile(0.5)),
                     ("shift_log_b_vs_a", gsdmod.shift_log(ga, gb, grid=grid)), ("ks", d["ks"]),
                     ("w1_log", d["w1_log"])):
            cols[k].append(v)
    return {k: np.array(v, float) for k, v in cols.items()}


def compare_replicated(a: list[Progress], b: list[Progress]) -> dict[str, np.ndarray]:
    """Two sweep points sieved at several insertions each (a[r] and b[r] the same insertion r), at the
    check times every table has: the shift of b against a per insertion and its mean, against the
    insertion scatter as the report computes it (comparison.shifts): the rms shift between insertion 0
    and each other insertion, at both points. > 0: b coarser."""
    if len(a) != len(b) or len(a) < 2:
        raise DeckError(f"replicated comparison needs the same number (>= 2) of insertions per point, "
                        f"not {len(a)} and {len(b)}")
    pairs = [compare_progress(x, y) for x, y in zip(a, b)]
    spread = [compare_progress(a[0], x) for x in a[1:]] + [compare_progress(b[0], y) for y in b[1:]]
    times = pairs[0]["time_s"]
    for c in pairs[1:] + spread:
        times = times[np.isclose(times[:, None], c["time_s"][None, :], rtol=1e-6, atol=0.0).any(axis=1)]
    if not len(times):
        raise DeckError("the insertions' progress tables have no check time in common")

    def at(c, key):
        keep = [int(np.flatnonzero(np.isclose(c["time_s"], t, rtol=1e-6, atol=0.0))[0]) for t in times]
        return c[key][keep]

    moved = np.array([at(c, "shift_log_b_vs_a") for c in pairs])
    scatter = np.sqrt(np.mean(np.square([at(c, "shift_log_b_vs_a") for c in spread]), axis=0))
    mean = moved.mean(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(scatter > 0, np.abs(mean) / scatter, np.nan)
    cols = {"time_s": times, "shift_log_b_vs_a": mean, "scatter_log": scatter, "shift_over_scatter": ratio}
    cols.update({f"shift_log_r{r}": m for r, m in enumerate(moved)})
    cols.update({f"ks_r{r}": at(c, "ks") for r, c in enumerate(pairs)})
    return cols


def write_time_csv(path: str | Path, result: SieveResult) -> Path:
    return write_csv(path, time_columns(result, *level_history(result.record["run"])))


def write_gsd_csv(path: str | Path, result: SieveResult, param: str | None = None) -> Path:
    """gsd.csv (method `sieve`, param = the shaking mode) and its record, as the network methods write theirs."""
    param = result.mode if param is None else param
    return gsdmod.write_gsd(path, result.gsd(), "sieve", param, result.fine_diameter_mm, result.record)


def write_levels_csv(path: str | Path, result: SieveResult) -> Path:
    rows = result.level_rows()
    return write_csv(path, {k: np.array([r[k] for r in rows]) for k in LEVEL_COLUMNS})


def plot(path: str | Path, result: SieveResult, title: str = "") -> Path:
    """Mass fraction per level (bars) and the cumulative GSD (drawn as every other GSD is)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from granuflow.report.figures import draw_gsd, save_figure

    point = result.record.get("point") or {}
    rep = f", replicate {point['replicate']}" if point.get("replicate") else ""
    where = f"f = {point['fill']:g}, L = {point['liquid']:g}{rep}, " if point.get("fill") is not None else ""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    labels = ["pan" if a == 0 else f"{a:g}" for a in result.aperture_mm]
    ax1.bar(labels, result.mass / result.total)
    ax1.set_xlabel("retained on sieve (mm)")
    ax1.set_ylabel("mass fraction")
    draw_gsd(ax2, [(f"sieve {result.mode}", result.gsd())], result.fine_diameter_mm, result.sieve_series_mm)
    fig.suptitle(title or f"sieving, {where}final state ({result.end_reason} at t = {result.end_time:.3g} s)",
                 fontsize=9)
    return save_figure(fig, path, dpi=120)
