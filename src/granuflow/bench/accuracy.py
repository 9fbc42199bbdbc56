"""``granuflow bench accuracy``: what each cost choice of the granulation costs and changes.

One choice at a time from the config (the reference): each variant is a set of config overrides
(``liquid.max_separation_ratio=1.5``, ``drum.rotation=moving_mesh``, ``drum.thickness=0.01``,
``engine.np=2``). Every run granulates the same point over the same revolutions; the final state
is analysed by every network method, and each GSD is compared with the reference's (KS and W1 on
ln size, on the sieve series) and set against the run-to-run scatter: the reference deck run again
on another MPI decomposition (``np``) or from a fill with another insertion seed (``seed``).
A variant that changes what the fill reads (the slab thickness) gets its own fill.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from granuflow import config
from granuflow.analysis.gsd import distances
from granuflow.analysis.pipeline import analyse, frame_input
from granuflow.engine.runner import run
from granuflow.errors import ConfigError
from granuflow.io.tables import write_csv
from granuflow.scenes import registry
from granuflow.scenes.render import Point, render

#: (label, method, detect arguments): the study's component detection and Leiden at gamma 1, and the
#: resolution-limit-free control (CPM 0.01, docs/bench/size_independence.md).
METHODS = (("component zeta 0.6", "component", {"zeta": 0.6}),
           ("leiden gamma 1", "leiden", {"resolution": 1.0}),
           ("cpm 0.01", "leiden", {"resolution": 0.01, "objective": "cpm"}))
SCATTERS = ("np", "seed")


@dataclass(frozen=True)
class Variant:
    label: str
    overrides: dict = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str) -> "Variant":
        """``key=value[;key=value...]`` with dotted config keys; values are YAML scalars."""
        overrides = {}
        for item in filter(None, (s.strip() for s in text.split(";"))):
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                raise ConfigError(f"--vary '{item}': expected key=value (e.g. liquid.max_separation_ratio=1.5)")
            overrides[key.strip()] = yaml.safe_load(value)
        if not overrides:
            raise ConfigError(f"--vary '{text}': no key=value in it")
        return cls(text.strip(), overrides)


def apply(study: config.Study, overrides: dict, revolutions: float | None) -> config.Study:
    """The study with `overrides` (and revolutions), validated like any config (key, value, range)."""
    cfg = copy.deepcopy(study.cfg)
    for key, value in {**overrides, **({"drum.revolutions": revolutions} if revolutions else {})}.items():
        *sections, name = key.split(".")
        target = cfg
        for part in sections:
            if not isinstance(target.get(part), dict):
                raise ConfigError(f"--vary {key}: no config section '{part}'")
            target = target[part]
        if name not in target:
            raise ConfigError(f"--vary {key}: not a config key")
        target[name] = value
    return config.Study(config.validate(cfg, f"{study.path} with {overrides}"), study.path)


def needs_own_fill(overrides: dict) -> bool:
    reads = registry.get("fill").reads
    return any(k == r or k.startswith(r + ".") or r.startswith(k + ".") for k in overrides for r in reads)


def _measure(study: config.Study, deck: Path, np_: int) -> dict:
    record = run(deck, np=np_, force=True)
    inp = frame_input(deck, "final")
    out = {"wall_s": record.wall_seconds, "steps": record.steps, "np": np_, "methods": {}}
    for label, method, args in METHODS:
        res = analyse(inp, method=method, seed=study["seed"], **args)
        t = res.table
        out["particles"] = len(res.state)
        out["bridges"] = len(res.network)
        out["methods"][label] = {
            "gsd": res.sieve_gsd(), "series": res.sieve_series_mm,
            "d10_mm": res.gsd().quantile(0.1), "d50_mm": res.gsd().quantile(0.5), "d90_mm": res.gsd().quantile(0.9),
            "wrapping": float(t.mass[t.spans_period].sum() / t.mass.sum()),
            "singlets": float(t.mass[t.n_particles == 1].sum() / t.mass.sum())}
    out["rate"] = out["particles"] * out["steps"] / max(out["wall_s"], 1e-9)
    return out


def _fill(study: config.Study, fill: float, workdir: Path, name: str, np_: int) -> Path:
    deck = workdir / name
    render(study, "fill", Point(fill), deck, force=True)
    run(deck, np=np_)
    return deck


def run_benchmark(config_path: Path, fill: float, liquid: float, variants: list[Variant], workdir: Path,
                  out: Path | None, *, revolutions: float | None = None, np: int = 1, scatter: str = "np") -> dict:
    if scatter not in SCATTERS:
        raise ConfigError(f"--scatter {scatter}: allowed {', '.join(SCATTERS)}")
    base = config.load(config_path)
    workdir = Path(workdir)
    ref_study = apply(base, {}, revolutions)
    ref_study.check_point(fill, liquid)
    point = Point(fill, liquid)
    fill_dir = _fill(ref_study, fill, workdir, "fill", np)
    runs: dict[str, dict] = {}

    def granulate(label: str, study: config.Study, source: Path, np_: int, deck_name: str) -> None:
        deck = workdir / deck_name
        render(study, "granulate", point, deck, source=source, force=True)
        runs[label] = {**_measure(study, deck, np_), "overrides": label, "load": os.getloadavg()[0]}

    granulate("reference", ref_study, fill_dir, np, "reference")
    if scatter == "np":  # the same deck on another decomposition
        granulate("scatter (np)", ref_study, fill_dir, 2 if np == 1 else 1, "reference")
    else:  # another insertion: a fill with the next seed
        seeded = apply(base, {"seed": base["seed"] + 1}, revolutions)
        granulate("scatter (seed)", seeded, _fill(seeded, fill, workdir, "fill_seed", np), np, "scatter_seed")
    for k, v in enumerate(variants):
        study = apply(base, v.overrides, revolutions)
        np_v = int(v.overrides.get("engine.np", np))
        source = _fill(study, fill, workdir, f"fill_v{k}", np_v) if needs_own_fill(v.overrides) else fill_dir
        granulate(v.label, study, source, np_v, f"variant_{k}")
    result = {"fill": fill, "liquid": liquid, "revolutions": ref_study["drum"]["revolutions"], "scatter": scatter,
              "runs": runs, "rows": _rows(runs)}
    if out:
        _write(result, Path(out))
    return result


def _rows(runs: dict) -> list[dict]:
    ref = runs["reference"]
    scatter_label = next(k for k in runs if k.startswith("scatter"))
    rows = []
    for label, r in runs.items():
        for method, m in r["methods"].items():
            row = {"variant": label, "np": r["np"], "wall_s": r["wall_s"], "rate": r["rate"], "bridges": r["bridges"],
                   "method": method, **{k: m[k] for k in ("d10_mm", "d50_mm", "d90_mm", "wrapping", "singlets")}}
            if label != "reference":
                d = distances(m["gsd"], ref["methods"][method]["gsd"], m["series"])
                row.update(ks=d["ks"], w1_log=d["w1_log"])
            rows.append(row)
    scatter_w1 = {r["method"]: r["w1_log"] for r in rows if r["variant"] == scatter_label}
    for row in rows:
        if "w1_log" in row and row["variant"] != scatter_label:
            s = scatter_w1[row["method"]]
            row["w1_over_scatter"] = row["w1_log"] / s if s > 0 else float("inf")
    return rows


COLUMNS = (("variant", "{}"), ("np", "{}"), ("wall_s", "{:.1f}"), ("rate", "{:.3g}"), ("bridges", "{:d}"),
           ("method", "{}"), ("d10_mm", "{:.3g}"), ("d50_mm", "{:.3g}"), ("d90_mm", "{:.3g}"),
           ("wrapping", "{:.2f}"), ("singlets", "{:.3f}"), ("ks", "{:.3f}"), ("w1_log", "{:.3f}"),
           ("w1_over_scatter", "{:.2g}"))


def table_markdown(result: dict) -> str:
    head = (f"granulation of f = {result['fill']:g}, L = {result['liquid']:g}, {result['revolutions']:g} rev; "
            f"scatter: the reference {'on another MPI decomposition' if result['scatter'] == 'np' else 'from another insertion seed'}; "
            "rate = particle-steps per wall second; wrapping / singlets = mass fractions; KS, W1 (ln size) vs the reference "
            "on the sieve series")
    lines = [head, "", "| " + " | ".join(c for c, _ in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for row in result["rows"]:
        lines.append("| " + " | ".join("" if row.get(c) is None else f.format(row[c]) for c, f in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def _write(result: dict, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".csv":
        cols = {c: np.array([row.get(c, np.nan) for row in result["rows"]]) for c, _ in COLUMNS}
        write_csv(out, cols)
    else:
        out.write_text(table_markdown(result))


def read_table(path: str | Path) -> list[dict]:
    """The rows of a table `table_markdown` wrote (numbers as floats, blanks as None)."""
    text = [ln.strip() for ln in Path(path).read_text().splitlines()]
    start = next((k for k, ln in enumerate(text) if ln.startswith("| variant |")), None)
    if start is None:
        raise ConfigError(f"{path}: no `granuflow bench accuracy` table (a line '| variant | ...')")
    lines = []
    for ln in text[start:]:  # the table's own lines: a document may hold other tables after it
        if not ln.startswith("|"):
            break
        lines.append(ln)
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = []
    for ln in lines[2:]:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if len(cells) != len(head):
            raise ConfigError(f"{path}: a row of {len(cells)} cells under a header of {len(head)}: {ln}")
        row = {}
        for name, cell in zip(head, cells):
            try:
                row[name] = float(cell) if cell else None
            except ValueError:
                row[name] = cell
        rows.append(row)
    return rows


def _is_scatter(variant: str) -> bool:
    """Scatter runs: the tool's own, and variants that only change the insertion seed."""
    return variant.startswith("scatter") or all(k.strip() == "seed" for k in
                                                (item.partition("=")[0] for item in variant.split(";")))


def pooled_scatter(tables: list[list[dict]]) -> dict[str, float]:
    """Per method, the rms W1 (ln size) of every seed-scatter pair in the tables; a pair in several
    tables (each run's own `scatter (seed)`: the same next seed) counts once."""
    pairs: dict[str, dict[str, float]] = {}
    for rows in tables:
        for r in rows:
            if _is_scatter(str(r["variant"])) and r.get("w1_log") is not None:
                pairs.setdefault(r["method"], {}).setdefault(str(r["variant"]), r["w1_log"])
    return {m: float(np.sqrt(np.mean(np.square(list(v.values()))))) for m, v in pairs.items()}


def plot_cost_vs_change(paths: list[Path], out: Path) -> Path:
    """Run time against error: per variant and method, wall time over its table's reference and the
    GSD distance over the pooled seed scatter (`pooled_scatter`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from granuflow.report.figures import save_figure

    tables = [read_table(p) for p in paths]
    scatter = pooled_scatter(tables)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=150)
    markers = dict(zip(sorted(scatter), "os^Dv"))
    seen = set()
    for rows in tables:
        ref = next(r["wall_s"] for r in rows if r["variant"] == "reference")
        for r in rows:
            if r["variant"] == "reference" or _is_scatter(str(r["variant"])) or r["method"] not in scatter:
                continue
            x, y = r["wall_s"] / ref, max(r["w1_log"] / scatter[r["method"]], 1e-2)
            ax.plot(x, y, markers[r["method"]], color=f"C{sorted(scatter).index(r['method'])}",
                    label=None if r["method"] in seen else f"{r['method']} (scatter {scatter[r['method']]:.3f})")
            seen.add(r["method"])
            if r["method"] == sorted(scatter)[0]:
                ax.annotate(str(r["variant"]), (x, y), fontsize=6, xytext=(4, 2), textcoords="offset points")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.text(ax.get_xlim()[0], 1.05, "seed scatter", fontsize=7, va="bottom")
    ax.set_yscale("log")
    ax.set_xlabel("wall time / reference wall time")
    ax.set_ylabel("GSD change W1(ln s) / seed scatter")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, out)
