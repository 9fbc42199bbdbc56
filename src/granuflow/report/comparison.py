"""The method comparison across a sweep: the GSDs Snakemake lists (or every gsd.csv below a
directory), summarised and plotted.

Each GSD is identified by its own record (gsd.json beside gsd.csv: method, param, frame, sweep
point, d_f, sieve series), never by its path. Every curve is compared with sieving on the
apertures that point's sieve run had (its manifest's series, skipped sieves included).

Figures follow the study: per sweep point all methods together; per method the effect of
fill level (each L) and of liquid content (each f); and, for the network methods, the
granulated state against the wetted, unrotated control.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from granuflow.analysis.gsd import GSD, distances, read_gsd_csv, shift_log
from granuflow.errors import GranuflowError
from granuflow.io.records import read_json_record
from granuflow.io.tables import write_csv
from granuflow.report.archive import ARCHIVE, layout, write_archive
from granuflow.report.figures import plot_fit, plot_gsd
from granuflow.rundir import read_completion, read_manifest

RECORD_KEYS = ("method", "param", "frame", "point", "fine_diameter_mm", "sieve_series_mm")


@dataclass(frozen=True)
class Curve:
    method: str
    param: str  # as gsd.csv writes it: zeta=0.6, gamma=1, or the shaking mode
    frame: str
    fill: float
    liquid: float
    gsd: GSD
    fine_diameter_mm: float
    sieve_series_mm: tuple[float, ...]
    spanning: float = float("nan")  # mass fraction in granules that wrap the periodic slab (lower-bound sizes)
    path: str = ""
    replicate: int = 0  # sweep.replicates: another insertion of the same point (the run-to-run scatter)
    bed_follows_drum: str = ""  # "yes" / "no" for the granulate run behind the GSD, "" where unknown
    record: dict = field(default_factory=dict, compare=False, repr=False)  # gsd.json as read
    table: bytes = field(default=b"", compare=False, repr=False)  # gsd.csv as read, byte for byte (the archive's copy)

    @property
    def key(self) -> tuple:
        """What makes a curve one result: method, param, frame, point."""
        return (self.method, self.param, self.frame, self.fill, self.liquid, self.replicate)

    @property
    def archived(self) -> bool:
        """Read from a report's archive (its run may be gone)."""
        return isinstance(self.record.get("archived"), dict)

    @property
    def value(self) -> str:
        """The parameter's value alone (0.6 for zeta=0.6); empty for sieving."""
        return self.param.split("=", 1)[-1] if self.method != "sieve" else ""

    @property
    def kind(self) -> str:
        """The method as the sweep names it: component, leiden (modularity), cpm (Leiden's CPM), sieve, settle."""
        return "cpm" if self.param.startswith("cpm=") else self.method

    @property
    def label(self) -> str:
        return f"{self.method} {self.param}" if self.method != "sieve" else "sieve"


def read_curve(gsd_csv: str | Path) -> Curve:
    """A gsd.csv and its record; GranuflowError naming the file (and key) if the record is missing, not
    JSON, incomplete or holds a value of the wrong type, or the gsd.csv is not a distribution."""
    gsd_csv = Path(gsd_csv)
    rec_path = gsd_csv.with_suffix(".json")
    redo = "re-run the step that wrote it"
    rec = read_json_record(rec_path, f"{gsd_csv}: no record {rec_path.name} beside it; {redo} (granuflow granules / sieve)",
                           redo)
    missing = [k for k in RECORD_KEYS if rec.get(k) is None]
    if missing:
        raise GranuflowError(f"{rec_path}: the record has no {', '.join(missing)}; only GSDs of granuflow runs "
                             "can be compared across a sweep")
    for key in ("method", "param", "frame"):
        if not isinstance(rec[key], str) or not rec[key]:
            raise GranuflowError(f"{rec_path}: {key} = {rec[key]!r} is not a name; {redo}")
    point = rec["point"]
    if not isinstance(point, dict):
        raise GranuflowError(f"{rec_path}: point = {point!r} is not a mapping of fill and liquid; {redo}")

    def number(value, key):
        """float(value), or an error naming the record and the key (a value json would take: no bool)."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise GranuflowError(f"{rec_path}: {key} = {value!r} is not a number; {redo}")

    for key in ("fill", "liquid"):
        if point.get(key) is None:
            raise GranuflowError(f"{rec_path}: point has no {key}; {redo}")
    fill, liquid = number(point["fill"], "point.fill"), number(point["liquid"], "point.liquid")
    if not (0 <= fill <= 1 and 0 <= liquid <= 1):
        raise GranuflowError(f"{rec_path}: point fill = {fill!r}, liquid = {liquid!r} are not fractions in [0, 1]; {redo}")
    series = rec["sieve_series_mm"]
    if not isinstance(series, list):
        raise GranuflowError(f"{rec_path}: sieve_series_mm = {series!r} is not a list of apertures; {redo}")
    series = tuple(number(a, f"sieve_series_mm[{k}]") for k, a in enumerate(series))
    spanning = rec.get("spanning_mass_fraction")
    replicate = point.get("replicate", 0)  # records before replicates: the config's seed
    if not isinstance(replicate, int) or isinstance(replicate, bool) or replicate < 0:
        raise GranuflowError(f"{rec_path}: point.replicate = {replicate!r} is not a replicate number (0, 1, ...); {redo}")
    _, gsd, _ = read_gsd_csv(gsd_csv, rec["method"], rec["param"])
    archived = rec.get("archived")  # a curve from a report's archive: its run is gone, its record says how it went
    follows = archived.get("bed_follows_drum", "") if isinstance(archived, dict) else bed_follows_drum(rec.get("run"))
    return Curve(rec["method"], rec["param"], rec["frame"], fill, liquid, gsd,
                 number(rec["fine_diameter_mm"], "fine_diameter_mm"), series,
                 float("nan") if spanning is None else number(spanning, "spanning_mass_fraction"), str(gsd_csv),
                 replicate, follows, rec, gsd_csv.read_bytes())


def bed_follows_drum(run) -> str:
    """Whether the drum turned the bed in the granulate run behind a GSD (a sieve or settle run is
    followed to its source): "no" when that run's completion warns that the bed did not follow the
    wall (it rocked on a slipping wall), "yes" when it does not, "" when the run is not at hand."""
    from granuflow.engine.runner import BED_NOT_FOLLOWING

    path = Path(run) if run else None
    for _ in range(3):
        try:
            manifest, done = read_manifest(path), read_completion(path)
        except (TypeError, GranuflowError, OSError):
            return ""
        if manifest.scene == "granulate":
            return "no" if any(BED_NOT_FOLLOWING in w for w in done.warnings) else "yes"
        if not manifest.source:
            return ""
        path = Path(manifest.source["dir"])
    return ""


def collect(inputs, notes: list | None = None) -> list[Curve]:
    """The curves of the given gsd.csv files; a directory stands for every gsd.csv below it, except
    inside a report's archive (``is_archive``) unless that archive is passed itself, and a
    half-written one.

    Every copy of a result is gathered before one is chosen. Runs' copies must agree; they win over
    archived copies, a differing archived copy being said in ``notes`` (a point re-run). Without a
    run's copy, the archived ones must agree. Among agreeing copies the one that still knows
    whether the drum turned the bed is kept."""
    files = []
    for item in map(Path, inputs):
        if not item.is_dir():
            files.append(item)
            continue
        for f in sorted(item.rglob("gsd.csv")):
            inner = f.relative_to(item).parents
            if any(part.startswith(".curves.") for part in f.parts) or any(
                    is_archive(item / d) for d in inner if d != Path(".")):
                continue
            files.append(f)
    if not files:
        raise GranuflowError(f"no gsd.csv in {', '.join(map(str, inputs))}; run the sweep first (`snakemake`)")
    copies: dict = {}
    for c in map(read_curve, files):
        copies.setdefault(c.key, []).append(c)
    chosen = {}
    for key, found in copies.items():
        runs = [c for c in found if not c.archived]
        pool = runs or found
        for c in pool[1:]:
            if not same_result(pool[0], c):
                raise GranuflowError(
                    f"{c.path} and {pool[0].path} hold different results for the same curve ({c.label}, {c.frame}, "
                    f"f = {c.fill:g}, L = {c.liquid:g}, replicate {c.replicate}; config "
                    f"{c.record.get('config_hash')} vs {pool[0].record.get('config_hash')}); "
                    + ("report one of them (delete or move the other)" if runs else
                       "two archives disagree: pass one, or the run it came from"))
        if runs and notes is not None:
            notes += [f"{runs[0].path} replaces the archived {a.path} ({a.label}, {a.frame}, f = {a.fill:g}, "
                      f"L = {a.liquid:g}, replicate {a.replicate}; config {a.record.get('config_hash')} -> "
                      f"{runs[0].record.get('config_hash')})"
                      for a in found if a.archived and not same_result(runs[0], a)]
        agreeing = [c for c in found if same_result(pool[0], c)]
        chosen[key] = max(agreeing, key=lambda x: (x.bed_follows_drum != "", not x.archived))
    return [chosen[k] for k in sorted(chosen, key=sort_key)]  # an order of their own, not their paths'


def is_archive(path: Path) -> bool:
    """A report's archive of curves: ``curves/`` beside the report's summary.csv."""
    return path.name == ARCHIVE and (path.parent / "summary.csv").exists()


def sort_key(key: tuple) -> tuple:
    """Curves in method, parameter (by value: gamma 2 before 10), frame, point order."""
    method, param, *rest = key
    value = param.split("=", 1)[-1]
    try:
        return (method, param.split("=", 1)[0] if "=" in param else "", 0, float(value), "", *rest)
    except ValueError:
        return (method, "", 1, 0.0, param, *rest)


def same_result(a: Curve, b: Curve) -> bool:
    """Two reads of one result: the same record (where they were found aside) and, byte for byte, the same table."""
    def bare(rec):  # as text: a NaN in a record equals itself
        return json.dumps({k: v for k, v in rec.items() if k != "archived"}, sort_keys=True)
    return bare(a.record) == bare(b.record) and a.table == b.table


def summary(curves: list[Curve]) -> dict[str, np.ndarray]:
    """One row per curve: quantiles, KS / W1(log size) against the sieve at the same point
    (network GSDs binned first on the apertures that point's sieve run had), and the mass fraction whose size is only a
    lower bound because its granule wraps the periodic slab."""
    sieve = {(c.fill, c.liquid, c.replicate): c for c in curves if c.method == "sieve"}
    rows = []
    for c in curves:
        ref = sieve.get((c.fill, c.liquid, c.replicate))
        if ref is not None and c.method != "sieve":  # binned on the apertures that point's sieve run had
            d = distances(c.gsd.on_sieves(ref.sieve_series_mm), ref.gsd, ref.sieve_series_mm)
        else:
            d = {"ks": np.nan, "w1_log": np.nan}
        q = c.gsd.quantiles()
        rows.append((c.kind, c.value, c.frame, c.fill, c.liquid, c.replicate, q["d10_mm"], q["d50_mm"], q["d90_mm"],
                     c.gsd.censored_above_mm, d["ks"], d["w1_log"], c.spanning, *landmarks(c), c.bed_follows_drum))
    # d.._mm = inf: the quantile lies above the top sieve (censored_above_mm), a size no sieve measured
    names = ["method", "param", "frame", "fill", "liquid", "replicate", "d10_mm", "d50_mm", "d90_mm", "censored_above_mm",
             "ks_vs_sieve", "w1_log_vs_sieve", "spanning_mass_fraction", "pan", "below_4df", "4df_to_top_sieve",
             "above_top_sieve", "bed_follows_drum"]
    cols = list(zip(*rows))
    return {n: np.array(v) for n, v in zip(names, cols)}


def landmarks(c: Curve) -> tuple[float, float, float, float]:
    """The mass fractions the study reads off its figures, on the curve's sieve series: on the pan
    (below the smallest aperture; free fines for a network method), below 4 d_f (the seed size in the
    study), between 4 d_f and the top sieve (the plateau of component detection), above the top sieve."""
    series = np.asarray([a for a in c.sieve_series_mm if a > 0], float)
    if not len(series):
        return (np.nan,) * 4
    g = c.gsd.on_sieves(c.sieve_series_mm)
    pan, top = float(g.at(series[0])), float(g.at(series[-1]))
    seed = float(g.at(4 * c.fine_diameter_mm))
    return pan, seed, top - seed, 1.0 - top


def _references(curves: list[Curve]) -> tuple[dict, dict]:
    """The physical references (sieving, each settling backend) in the final state, and each point's
    sieve (whose apertures every comparison there uses)."""
    refs = {(c.method, c.param, c.fill, c.liquid, c.replicate): c for c in curves
            if c.method in ("sieve", "settle") and c.frame == "final"}
    sieves = {(c.fill, c.liquid, c.replicate): c for c in curves if c.method == "sieve" and c.frame == "final"}
    return refs, sieves


def against_references(curves: list[Curve]) -> dict[str, np.ndarray]:
    """Per point (and replicate): every other final GSD there against each physical reference (sieving,
    settling), on that point's sieve apertures: W1 and KS, and the signed shift (> 0: the method is coarser
    than the reference). How similar in shape the methods are (claim 6), sieving against settling included."""
    refs, sieves = _references(curves)
    rows = []
    for (_, _, f, q, r), ref in sorted(refs.items(), key=lambda kv: kv[0]):
        series = sieves.get((f, q, r), ref).sieve_series_mm
        b = ref.gsd.on_sieves(series)
        others = sorted((c for c in curves if c.frame == "final" and c is not ref
                         and (c.fill, c.liquid, c.replicate) == (f, q, r)), key=lambda c: sort_key(c.key))
        for c in others:
            a = c.gsd.on_sieves(series)
            d = distances(a, b, series)
            rows.append((f, q, r, ref.label, c.label, d["w1_log"], d["ks"], shift_log(b, a, series)))
    names = ["fill", "liquid", "replicate", "reference", "method", "w1_log", "ks", "shift_log"]
    cols = list(zip(*rows)) if rows else [()] * len(names)
    return {n: np.array(v) for n, v in zip(names, cols)}


class Fit(NamedTuple):
    """One point's (and replicate's) Leiden objective against one reference."""
    point: tuple  # (fill, liquid, replicate)
    ref: Curve
    kind: str  # leiden | cpm
    mine: list  # the objective's final curves, sorted by resolution
    d: list  # each one's distances to ref on the point's sieve apertures


def fits(curves: list[Curve]) -> list[Fit]:
    """Every point's Leiden objectives against each of its references (sieving, each settling backend)."""
    refs, sieves = _references(curves)  # each settling backend its own reference
    out = []
    for (_, _, f, q, r), ref in sorted(refs.items(), key=lambda kv: kv[0]):
        series = sieves.get((f, q, r), ref).sieve_series_mm
        for kind in ("leiden", "cpm"):
            mine = sorted((c for c in curves if c.kind == kind and c.frame == "final"
                           and (c.fill, c.liquid, c.replicate) == (f, q, r)), key=lambda c: float(c.value))
            if mine:
                out.append(Fit((f, q, r), ref, kind, mine,
                               [distances(c.gsd.on_sieves(series), ref.gsd.on_sieves(series), series) for c in mine]))
    return out


def best_fit(found: list[Fit]) -> dict[str, np.ndarray]:
    """Per point (and replicate) and per Leiden objective, the resolution whose final GSD is closest
    (W1 on ln size, on that point's sieve apertures) to sieving and to settling: which gamma would
    have measured what the physical methods measured (beyond the study, issue 14)."""
    rows = []
    for (f, q, r), ref, kind, mine, d in found:
        # ties (a coarse sieve grid) go to the smaller KS, then to the smaller resolution
        k = min(range(len(mine)), key=lambda i: (round(d[i]["w1_log"], 12), round(d[i]["ks"], 12), i))
        rows.append((f, q, r, ref.label, kind, mine[k].value, d[k]["w1_log"], d[k]["ks"], len(mine),
                     " ".join(c.value for c in mine)))
    names = ["fill", "liquid", "replicate", "reference", "objective", "best_param", "w1_log", "ks", "candidates",
             "params_tried"]
    cols = list(zip(*rows)) if rows else [()] * len(names)
    return {n: np.array(v) for n, v in zip(names, cols)}


RESOLUTION_LABEL = {"leiden": "modularity resolution $\\gamma$", "cpm": "CPM resolution"}
#: A point gets its fit figure (W1 against the resolution) once an objective has this many resolutions.
FIT_FIGURE_MIN = 3


def fit_figures(found: list[Fit], out: Path) -> list[Path]:
    """fit_f*_L*[_rK].png: W1 to each reference against the resolution, one panel per Leiden objective, at
    every point where an objective was run at FIT_FIGURE_MIN resolutions or more (a resolution scan)."""
    panels: dict = {}
    for point, ref, kind, mine, d in found:
        if len(mine) >= FIT_FIGURE_MIN:
            panels.setdefault(point, {}).setdefault(kind, {})[ref.label] = (
                [float(c.value) for c in mine], [x["w1_log"] for x in d])
    made = []
    for (f, q, r), by_kind in sorted(panels.items()):
        name = f"fit_f{f:g}_L{q:g}{f'_r{r}' if r else ''}.png"
        made.append(plot_fit([(RESOLUTION_LABEL[k], lines) for k, lines in sorted(by_kind.items(), reverse=True)],
                             Path(out) / name, f"closest resolution to each reference, f = {f:g}, L = {q:g}"
                             + (f", replicate {r}" if r else "")))
    return made


def shifts(curves: list[Curve]) -> dict[str, np.ndarray]:
    """How far each method's GSD moves between sweep points that differ in one factor (fill level at
    a liquid content, liquid content at a fill level; in the final state and in the wetted, unrotated
    control) and from the control to the final state, against the run-to-run scatter. shift_log: the signed shift on ln size
    (analysis.gsd.shift_log, > 0: coarser at `to`), the mean over the replicates both points have;
    scatter_log: the rms shift between replicate 0 and each other replicate, over both points
    (nan with one replicate). Both on the first point's sieve apertures, so as the study's sieve
    series sees them: nothing above the top sieve counts. shift_log_full, scatter_log_full: the same
    on the curves' own sizes (above the top sieve too, where settling and the network methods put
    much of their mass; a censored curve, the sieve's, still only up to its top sieve)."""
    groups: dict = {}
    for c in curves:
        groups.setdefault((c.label, c.frame, c.fill, c.liquid), {})[c.replicate] = c

    def moved_and_scatter(a, b, common, grid):
        """grid None: on the curves' own sizes."""
        def sh(x, y):
            return shift_log(x.gsd, y.gsd) if grid is None else shift_log(x.gsd.on_sieves(grid),
                                                                          y.gsd.on_sieves(grid), grid)
        noise = [sh(reps[0], c) for reps in (a, b) if 0 in reps for r, c in sorted(reps.items()) if r]
        mean = float(np.mean([sh(a[r], b[r]) for r in common]))
        scatter = float(np.sqrt(np.mean(np.square(noise)))) if noise else np.nan
        return mean, scatter

    def row(label, factor, a_at, b_at, a, b):
        """a_at, b_at: (frame, fill, liquid) of the two points."""
        common = sorted(set(a) & set(b))
        if not common:
            return None
        mean, scatter = moved_and_scatter(a, b, common, next(iter(a.values())).sieve_series_mm)
        full, full_scatter = moved_and_scatter(a, b, common, None)
        return (label, factor, a_at[1], b_at[1], a_at[2], b_at[2], a_at[0], b_at[0], mean, len(common), scatter,
                abs(mean) / scatter if scatter > 0 else np.nan,
                float(np.mean([a[r].gsd.quantile(0.5) for r in common])),
                float(np.mean([b[r].gsd.quantile(0.5) for r in common])),
                full, full_scatter, abs(full) / full_scatter if full_scatter > 0 else np.nan)

    rows = []
    for label in sorted({k[0] for k in groups}):
        # the control (frame start) too: its shift with f is network size alone, nothing has granulated
        for frame in ("start", "final"):
            at = {(f, q): reps for (lab, fr, f, q), reps in groups.items() if lab == label and fr == frame}
            for q in sorted({q for _, q in at}):
                fills = sorted(f for f, qq in at if qq == q)
                for i, f1 in enumerate(fills):
                    for f2 in fills[i + 1:]:
                        rows.append(row(label, "fill", (frame, f1, q), (frame, f2, q), at[(f1, q)], at[(f2, q)]))
            for f in sorted({f for f, _ in at}):
                liquids = sorted(q for ff, q in at if ff == f)
                for i, q1 in enumerate(liquids):
                    for q2 in liquids[i + 1:]:
                        rows.append(row(label, "liquid", (frame, f, q1), (frame, f, q2), at[(f, q1)], at[(f, q2)]))
        final = {(f, q): reps for (lab, fr, f, q), reps in groups.items() if lab == label and fr == "final"}
        for (f, q), reps in sorted(final.items()):
            start = groups.get((label, "start", f, q))
            if start:
                rows.append(row(label, "rotation", ("start", f, q), ("final", f, q), start, reps))
    rows = [r for r in rows if r is not None]
    names = ["method", "factor", "fill_from", "fill_to", "liquid_from", "liquid_to", "frame_from", "frame_to",
             "shift_log", "replicates", "scatter_log", "shift_over_scatter", "d50_from_mm", "d50_to_mm",
             "shift_log_full", "scatter_log_full", "full_over_scatter"]
    cols = list(zip(*rows)) if rows else [()] * len(names)
    return {n: np.array(v) for n, v in zip(names, cols)}


def figures(curves: list[Curve], out: Path) -> list[Path]:
    """The study's figures; the replicates of a curve (other insertions) are drawn dashed in its colour,
    the wetted, unrotated control of each network method's curve (replicate 0) dotted."""
    out = Path(out)
    made = []
    final = sorted((c for c in curves if c.frame == "final"), key=lambda c: c.replicate)
    d_f = curves[0].fine_diameter_mm
    series = {(c.fill, c.liquid): c.sieve_series_mm for c in curves if c.method == "sieve"}
    ticks = series.get((curves[0].fill, curves[0].liquid), curves[0].sieve_series_mm)
    starts = {(c.method, c.param, c.fill, c.liquid, c.replicate): c for c in curves if c.frame == "start"}

    def start_of(c):
        return starts.get((c.method, c.param, c.fill, c.liquid, c.replicate))

    def plot(sel, labels, name, title, point=None, with_controls=True):
        label_of = dict(zip(map(id, sel), labels))
        ctrl = [(label_of[id(c)], start_of(c)) for c in sel if with_controls and not c.replicate and start_of(c)]
        title += "\n(dotted: the wetted, unrotated control)" if ctrl else ""
        made.append(plot_gsd([*zip(labels, (c.gsd for c in sel)), *((lab, s.gsd) for lab, s in ctrl)], out / name,
                             d_f, title, series.get(point, ticks), [c.spanning for c in sel] + [s.spanning for _, s in ctrl],
                             [c.replicate for c in sel] + [0] * len(ctrl), [False] * len(sel) + [True] * len(ctrl)))

    for f, q in sorted({(c.fill, c.liquid) for c in final}):
        here = [c for c in final if (c.fill, c.liquid) == (f, q)]
        plot(here, [c.label for c in here], f"methods_f{f:g}_L{q:g}.png",
             f"all methods, f = {f:g}, L = {q:g}, final state", (f, q))
    for key in sorted({(c.kind, c.value) for c in final}):
        mine = [c for c in final if (c.kind, c.value) == key]
        name = f"{key[0]}{'_' + key[1] if key[1] else ''}"
        for q in sorted({c.liquid for c in mine}):
            sel = sorted((c for c in mine if c.liquid == q), key=lambda c: (c.replicate, c.fill))
            if len({c.fill for c in sel}) > 1:
                plot(sel, [f"f = {c.fill:g}" for c in sel], f"{name}_fill_L{q:g}.png",
                     f"{sel[0].label}: effect of fill level, L = {q:g}, final state")
        for f in sorted({c.fill for c in mine}):
            sel = sorted((c for c in mine if c.fill == f), key=lambda c: (c.replicate, c.liquid))
            if len({c.liquid for c in sel}) > 1:
                plot(sel, [f"L = {c.liquid:g}" for c in sel], f"{name}_liquid_f{f:g}.png",
                     f"{sel[0].label}: effect of liquid content, f = {f:g}, final state")
    for c in final:
        s = start_of(c)
        if s is not None:
            suffix = f"_r{c.replicate}" if c.replicate else ""
            plot([c, s], ["granulated (final)", "wetted, not rotated (start)"],
                 f"control_{c.kind}_{c.value}_f{c.fill:g}_L{c.liquid:g}{suffix}.png",
                 f"{c.label}: final state vs wetted, unrotated control, f = {c.fill:g}, L = {c.liquid:g}"
                 + (f", replicate {c.replicate}" if c.replicate else ""), (c.fill, c.liquid), with_controls=False)
    return made


def report(inputs, out: Path, notes: list | None = None) -> tuple[Path, list[Path]]:
    """summary.csv, best_fit.csv and against_references.csv (no rows where no point has sieving or
    settling), shifts.csv (the effect of f, of L and of the rotation against the replicate scatter) and
    the figures in ``out``
    from the given gsd.csv files (or directories), and every curve it read in ``out``/curves
    (report.archive): a later report can start from them once the runs are gone."""
    curves = collect(inputs, notes=notes)
    archive = layout(curves)  # before anything is written: a curve the archive cannot hold stops the report
    table = write_csv(Path(out) / "summary.csv", summary(curves))
    found = fits(curves)
    write_csv(Path(out) / "best_fit.csv", best_fit(found))  # always: an old file must not outlive its inputs
    write_csv(Path(out) / "against_references.csv", against_references(curves))
    write_csv(Path(out) / "shifts.csv", shifts(curves))
    made = figures(curves, out) + fit_figures(found, out)
    write_archive(archive, out)  # last: the archive is the curves of a report that was written
    return table, made
