"""The analysis of one frame end to end, as the CLI, the workflow and the benchmarks run it:
run directory or dumps -> state (+ pair frame) -> bridge network -> granules -> table + GSDs -> files.

What a frame was simulated with (bridge model, seed type, d_f, sieve series) comes from its run
directory's manifest (granuflow.rundir); explicit overrides win; a dump outside any run is
analysed with the study's defaults, said on stderr.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from granuflow import physics
from granuflow.analysis.bridges import (
    BridgeModel,
    BridgeNetwork,
    network_from_state,
    pair_dump_columns,
    with_weight,
)
from granuflow.analysis.granules import Partition, detect
from granuflow.analysis.gsd import GranuleTable, continuous_gsd, granule_table, gsd_rows, seed_mask, write_gsd
from granuflow.errors import DumpError
from granuflow.io.dump import (
    DEFAULT_PAIR_KEYWORDS,
    AtomDumpReader,
    Frame,
    PairDumpReader,
    check_pair_positions,
    state_from_frame,
)
from granuflow.io.tables import provenance, write_csv, write_json
from granuflow.rundir import Manifest, Point, find_run, read_manifest
from granuflow.state import ParticleState

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FrameInput:
    """One frame to analyse and what it was simulated with."""

    atoms: Path
    pairs: Path | None
    frame: int  # index in the atom dump (-1 = last)
    model: BridgeModel
    seed_type: int | None  # None: seeds by size (the larger class)
    fine_diameter: float | None  # d_f [m]; None: the smallest diameter
    sieve_series_mm: tuple[float, ...]
    run_dir: Path | None = None
    frame_name: str | None = None  # the run's declared frame (start, final, ...)
    manifest: Manifest | None = None

    @property
    def point(self) -> Point | None:
        return self.manifest.point if self.manifest else None

    def record(self) -> dict:
        """Where a result came from, written beside it (the report reads this, not paths)."""
        m = self.manifest
        return {"run": str(self.run_dir) if self.run_dir else None, "scene": m.scene if m else None,
                "point": m.point.to_json() if m else None, "frame": self.frame_name,
                "config_hash": m.config.hash if m else None, "sieve_series_mm": list(self.sieve_series_mm)}


def frame_input(target: str | Path, frame: str | int | None = None, pairs: str | Path | None = None,
                overrides: dict | None = None, seed_type: int | None = None,
                fine_diameter: float | None = None) -> FrameInput:
    """What to analyse: ``target`` is a run directory (``frame`` names one of its declared frames,
    default final) or an atom dump (``frame`` an index, default -1). Inside a run the model, seed
    type, d_f and sieve series come from its manifest; ``overrides`` (bridge-model fields),
    ``seed_type`` and ``fine_diameter`` win over it."""
    from granuflow.config import sieve_series_mm

    target = Path(target)
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    if target.is_dir():
        run_dir, manifest = target, read_manifest(target)
        name = "final" if frame is None else str(frame)
        frames = manifest.run.frames
        if name not in frames:
            raise DumpError(f"{target}: no frame '{name}'; this {manifest.scene} run declares "
                            f"{', '.join(frames) or 'none'}")
        atoms = run_dir / frames[name]["atoms"]
        pairs = pairs if pairs is not None else (run_dir / frames[name]["pairs"] if frames[name]["pairs"] else None)
        index = -1
    else:
        run_dir = find_run(target)
        manifest = read_manifest(run_dir) if run_dir else None
        atoms, name = target, None
        try:
            index = -1 if frame is None else int(frame)
        except ValueError:
            raise DumpError(f"--frame {frame}: a frame index of {target} (an integer; names like 'final' "
                            "need a run directory)") from None
        if manifest is not None:
            name = next((k for k, v in manifest.run.frames.items() if run_dir / v["atoms"] == target.resolve()
                         or Path(run_dir, v["atoms"]).resolve() == target.resolve()), None)
    if manifest is not None and manifest.bridge_model is not None:
        model = dataclasses.replace(manifest.bridge_model, **overrides) if overrides else manifest.bridge_model
        return FrameInput(atoms, Path(pairs) if pairs else None, index, model,
                          manifest.seed_type if seed_type is None else seed_type,
                          manifest.fine_diameter if fine_diameter is None else fine_diameter,
                          manifest.sieve_series_mm, run_dir, name, manifest)
    if manifest is not None:
        why = f"{run_dir} is a dry '{manifest.scene}' run (no bridge model)"
    else:
        why = f"{target} is not inside a granuflow run"
    if len(overrides) < len(dataclasses.fields(BridgeModel)):
        print(f"granuflow: {why}: bridge model = the study's defaults (Table 3; config schema) except the "
              f"flags given{': ' + ', '.join(sorted(overrides)) if overrides else ''}", file=sys.stderr)
    return FrameInput(atoms, Path(pairs) if pairs else None, index, BridgeModel.study(**overrides), seed_type,
                      fine_diameter, sieve_series_mm(), run_dir, name, manifest)


def load_frame(atoms: str | Path, pairs: str | Path | None = None, frame: int = -1,
               pair_keywords=DEFAULT_PAIR_KEYWORDS, density: float | None = None,
               pair_columns=None) -> tuple[ParticleState, Frame | None]:
    """The atom state of frame ``frame`` and, if a pair dump is given, its frame at the same step,
    checked to list the atoms where the atom frame has them (io.dump.check_pair_positions): this
    is where both files are known, so the error can name them. Of the pair dump only
    ``pair_columns`` are read if given (None: all; load_network reads what the network needs,
    bridges.pair_dump_columns: 9 of the 33 columns, a fifth of the memory)."""
    atom_frame = AtomDumpReader(atoms)[frame]
    if not atom_frame.has("liquid"):
        raise DumpError(f"{atoms}: frame {atom_frame.index} has no liquid column (f_surfaceLiquidContent[0]); "
                        "without it no bridge can form: dump it with the atoms")
    state = state_from_frame(atom_frame, density)
    pair_frame = PairDumpReader(pairs, pair_keywords).frame_at_step(state.timestep, pair_columns) if pairs else None
    if pair_frame is not None:
        check_pair_positions(pair_frame, atom_frame)
    return state, pair_frame


def fine_diameter_mm(state: ParticleState) -> float:
    """d_f for s/d_f: the smallest particle diameter (the fines)."""
    return float(2e3 * state.radius.min()) if len(state) else 1.0


def write_edges(net: BridgeNetwork, path: str | Path, inputs: dict, model: BridgeModel, source: str) -> Path:
    path = write_csv(path, net.table())
    write_json(Path(f"{path}.json"), provenance(
        inputs, {"bridge_model": model.as_dict(), "pair_source": source},
        n_particles=net.n_particles, n_edges=len(net),
        f_bridge_N={"min": float(net.f_bridge.min(initial=0)),
                    "median": float(np.median(net.f_bridge)) if len(net) else 0.0,
                    "max": float(net.f_bridge.max(initial=0))}))
    return path


@dataclass
class GranuleResult:
    state: ParticleState
    network: BridgeNetwork
    partition: Partition
    table: GranuleTable
    fine_diameter_mm: float
    sieve_series_mm: tuple[float, ...]

    def gsd(self):
        """The continuous GSD (computed once; the table is not expected to change)."""
        return self._gsd

    @cached_property
    def _gsd(self):
        return continuous_gsd(self.table.size * 1e3, self.table.mass)

    def sieve_gsd(self):
        """The GSD on the run's sieve series."""
        return self._sieve_gsd

    @cached_property
    def _sieve_gsd(self):
        return self.gsd().on_sieves(self.sieve_series_mm)

    def summary(self) -> dict:
        """Counts, fractions and quantiles for summary.json (computed once, as the GSDs)."""
        return self._summary

    @cached_property
    def _summary(self) -> dict:
        t = self.table
        singlets = t.n_particles == 1
        return {
            "method": self.partition.method, "param": self.partition.param, **self.partition.info,
            "n_particles": len(self.state), "n_edges": len(self.network), "n_granules": len(t),
            "n_singlets": int(singlets.sum()), "singlet_mass_fraction": float(t.mass[singlets].sum() / t.mass.sum()),
            "largest_granule_mass_fraction": float(t.mass.max() / t.mass.sum()),
            "n_spanning_period": int(t.spans_period.sum()),
            "fine_diameter_mm": self.fine_diameter_mm,
            "gsd": self.gsd().quantiles(),
            "volume_diameter": continuous_gsd(t.volume_diameter * 1e3, t.mass).quantiles(),
        }


def find_granules(state: ParticleState, net: BridgeNetwork, method: str, inp: FrameInput,
                  **detect_args) -> GranuleResult:
    """Granules by ``method`` (see granules.detect), their table, and d_f."""
    if detect_args.get("objective") == "cpm" and getattr(net, "weight_kind", "bridge") == "unit":
        detect_args = {**detect_args, "weight_scale": 1.0}  # a bridge count per particle pair
    if detect_args.get("objective") == "cpm" and "weight_scale" not in detect_args:
        # CPM's resolution in physical terms: a bridge weight per particle pair, in units of two
        # fines' contact capillary force (the strongest bridge two fines can hold)
        r_f = inp.fine_diameter / 2 if inp.fine_diameter else float(state.radius.min())
        detect_args = {**detect_args, "weight_scale": float(physics.contact_capillary_force(
            r_f, r_f, inp.model.surface_tension, inp.model.theta))}
    part = detect(net, method, positions=state.x, mass=state.mass, **detect_args)
    table = granule_table(state, part.labels, seed_mask(state, inp.seed_type))
    d_f = inp.fine_diameter * 1e3 if inp.fine_diameter else fine_diameter_mm(state)  # fine_diameter is in m
    return GranuleResult(state, net, part, table, d_f, inp.sieve_series_mm)


def write_granules(result: GranuleResult, out: str | Path, inp: FrameInput, parameters: dict) -> dict[str, Path]:
    """labels.csv, granules.csv, gsd.csv (continuous; its record gsd.json), gsd_sieve.csv (the run's
    sieve series), summary.json."""
    out = Path(out)
    p, d_f = result.partition, result.fine_diameter_mm
    t = result.table
    record = {**inp.record(), "timestep": result.state.timestep,
              "spanning_mass_fraction": float(t.mass[t.spans_period].sum() / t.mass.sum())}
    files = {
        "labels": write_csv(out / "labels.csv", {"id": result.state.id, "granule": p.labels}),
        "granules": write_csv(out / "granules.csv", result.table.columns()),
        "gsd": write_gsd(out / "gsd.csv", result.gsd(), p.method, p.param, d_f, record),
        "gsd_sieve": write_csv(out / "gsd_sieve.csv", gsd_rows(result.sieve_gsd(), p.method, p.param, d_f)),
    }
    files["summary"] = write_json(out / "summary.json", provenance(
        {"atoms": inp.atoms, "pairs": inp.pairs}, parameters, timestep=result.state.timestep,
        source=inp.record(), results=result.summary(), outputs=sorted(f.name for f in files.values())))
    return files


def load_network(inp: FrameInput, pair_keywords=DEFAULT_PAIR_KEYWORDS, density=None, weight: str = "bridge"
                 ) -> tuple[ParticleState, BridgeNetwork]:
    """The state of one frame and its bridge network (pairs from the pair dump if given, else KD-tree),
    weighted by ``weight`` (bridges.EDGE_WEIGHTS; bridge = the study's |F_cap + F_visc|)."""
    state, pair_frame = load_frame(inp.atoms, inp.pairs, inp.frame, pair_keywords, density, pair_dump_columns(weight))
    net = network_from_state(state, inp.model, pair_frame)
    return state, net if weight == "bridge" else with_weight(net, weight, pair_frame, state)


def analyse(inp: FrameInput, *, method="leiden", pair_keywords=DEFAULT_PAIR_KEYWORDS, **detect_args) -> GranuleResult:
    """A frame -> granules, in one call (the library form of ``granuflow granules``)."""
    state, net = load_network(inp, pair_keywords)
    return find_granules(state, net, method, inp, **detect_args)


def largest_cluster_size(state: ParticleState, model: BridgeModel) -> float:
    """The largest sieve-equivalent size [m] of any cluster joined by active bridges (every bridge
    kept), by the network's own bridge test and size definition: no granule of any method is
    larger. Infinite if a cluster wraps a periodic axis (tiled, it becomes an endless rod)."""
    from granuflow.analysis.granules import components

    single = float(2 * state.radius.max(initial=0.0))
    if not np.any(state.liquid > 0):
        return single  # dry: every granule is one particle
    periodic = state.box.length[state.box.periodic_mask]
    if len(periodic) and model.max_separation_ratio * single >= periodic.min():
        return float("inf")  # a particle could bridge to its own image: no bound
    net = network_from_state(state, model)
    labels = components(len(state), net.i, net.j)
    table = granule_table(state, labels, np.zeros(len(state), bool))
    multi = table.n_particles > 1
    if np.any(table.spans_period[multi]):
        return float("inf")
    return float(max(table.size[multi].max(initial=0.0), single))
