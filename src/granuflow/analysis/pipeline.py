"""The analysis of one frame end to end, as the CLI and the benchmark run it:
dumps -> state (+ pair frame) -> bridge network -> granules -> table + GSDs -> files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow.analysis.bridges import BridgeModel, BridgeNetwork, network_from_state
from granuflow.analysis.granules import Partition, detect
from granuflow.analysis.gsd import GranuleTable, continuous_gsd, granule_table, gsd_rows, seed_mask
from granuflow.errors import DumpError
from granuflow.io.dump import DEFAULT_PAIR_KEYWORDS, AtomDumpReader, Frame, PairDumpReader, state_from_frame
from granuflow.io.tables import provenance, write_csv, write_json
from granuflow.state import ParticleState


def load_frame(atoms: str | Path, pairs: str | Path | None = None, frame: int = -1,
               pair_keywords=DEFAULT_PAIR_KEYWORDS, density: float | None = None
               ) -> tuple[ParticleState, Frame | None]:
    """The atom state of frame ``frame`` and, if a pair dump is given, its frame at the same step."""
    atom_frame = AtomDumpReader(atoms)[frame]
    if not atom_frame.has("liquid"):
        raise DumpError(f"{atoms}: frame {atom_frame.index} has no liquid column (f_surfaceLiquidContent[0]); "
                        "without it no bridge can form: dump it with the atoms")
    state = state_from_frame(atom_frame, density)
    pair_frame = PairDumpReader(pairs, pair_keywords).frame_at_step(state.timestep) if pairs else None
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

    def gsd(self):
        """The continuous GSD (computed once; the table is not expected to change)."""
        if getattr(self, "_gsd", None) is None:
            self._gsd = continuous_gsd(self.table.size * 1e3, self.table.mass)
        return self._gsd

    def sieve_gsd(self):
        if getattr(self, "_sieve_gsd", None) is None:
            self._sieve_gsd = self.gsd().on_sieves()
        return self._sieve_gsd

    def summary(self) -> dict:
        """Counts, fractions and quantiles for summary.json (computed once, as the GSDs)."""
        if getattr(self, "_summary", None) is None:
            self._summary = self._make_summary()
        return self._summary

    def _make_summary(self) -> dict:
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


def find_granules(state: ParticleState, net: BridgeNetwork, method: str, seed_type: int | None = None,
                  fine_diameter: float | None = None, **detect_args) -> GranuleResult:
    """Granules by ``method`` (see granules.detect), their table, and d_f."""
    part = detect(net, method, positions=state.x, mass=state.mass, **detect_args)
    table = granule_table(state, part.labels, seed_mask(state, seed_type))
    d_f = fine_diameter * 1e3 if fine_diameter else fine_diameter_mm(state)  # fine_diameter is in m
    return GranuleResult(state, net, part, table, d_f)


def write_granules(result: GranuleResult, out: str | Path, inputs: dict, parameters: dict) -> dict[str, Path]:
    """labels.csv, granules.csv, gsd.csv (continuous), gsd_sieve.csv (sieve series), summary.json."""
    out = Path(out)
    p, d_f = result.partition, result.fine_diameter_mm
    files = {
        "labels": write_csv(out / "labels.csv", {"id": result.state.id, "granule": p.labels}),
        "granules": write_csv(out / "granules.csv", result.table.columns()),
        "gsd": write_csv(out / "gsd.csv", gsd_rows(result.gsd(), p.method, p.param, d_f)),
        "gsd_sieve": write_csv(out / "gsd_sieve.csv", gsd_rows(result.sieve_gsd(), p.method, p.param, d_f)),
    }
    files["summary"] = write_json(out / "summary.json", provenance(
        inputs, parameters, timestep=result.state.timestep, results=result.summary(),
        outputs=sorted(f.name for f in files.values())))
    return files


def load_network(atoms, pairs=None, frame=-1, pair_keywords=DEFAULT_PAIR_KEYWORDS, density=None,
                 model: BridgeModel | None = None) -> tuple[ParticleState, BridgeNetwork]:
    """The state of one frame and its bridge network (pairs from the pair dump if given, else KD-tree)."""
    state, pair_frame = load_frame(atoms, pairs, frame, pair_keywords, density)
    return state, network_from_state(state, model or BridgeModel(), pair_frame)


def analyse(atoms, pairs=None, *, method="leiden", model: BridgeModel | None = None, frame=-1,
            pair_keywords=DEFAULT_PAIR_KEYWORDS, seed_type=None, fine_diameter=None, **detect_args) -> GranuleResult:
    """Dumps -> granules, in one call (the library form of ``granuflow granules``)."""
    state, net = load_network(atoms, pairs, frame, pair_keywords, model=model)
    return find_granules(state, net, method, seed_type, fine_diameter, **detect_args)
