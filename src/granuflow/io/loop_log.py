"""Where a LIGGGHTS run spends its time: the summary LIGGGHTS prints after every `run` command.

A deck that runs in chunks (the sieve's level checks, `run N` in a loop) prints one summary per chunk,
so the log is a time profile: the loop time, its split into Pair / Neigh / Comm / Outpt / Other (LIGGGHTS
3.8 counts fixes, mesh walls included, in Other), the atoms per rank (Nlocal max and min: the load
balance) and the neighbour-list builds. Set-up runs of at most one step are left out. A run that a
SIGTERM cut short reports the steps it was asked for; its steps are counted from its thermo rows.
"""

from __future__ import annotations

import re

import numpy as np

from granuflow.errors import EngineError

LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M)
PART = re.compile(r"^(Pair|Neigh|Comm|Outpt|Modfy|Other)\s+time \(%\) = (\S+) \((\S+)\)", re.M)
NLOCAL = re.compile(r"^Nlocal:\s+\S+ ave (\S+) max (\S+) min", re.M)
BUILDS = re.compile(r"^Neighbor list builds = (\d+)", re.M)
DANGEROUS = re.compile(r"^Dangerous builds = (\d+)", re.M)
THERMO_HEADER = re.compile(r"^\s*Step\s.*$", re.M)
THERMO_STEP = re.compile(r"^\s*(\d+)\s+\S", re.M)
PARTS = ("Pair", "Neigh", "Comm", "Outpt", "Modfy", "Other")


NO_LOOP = "no 'Loop time of ...' line in the LIGGGHTS log: the run did not finish a run command"


def loops(text: str) -> list[tuple[float, int, int, int]]:
    """(seconds, procs, steps, atoms) of every `run` in a LIGGGHTS log, in order."""
    return [(float(t), int(p), int(s), int(n)) for t, p, s, n in LOOP.findall(text)]


def main_loop(text: str) -> tuple[float, int, int, int]:
    """(seconds, procs, steps, atoms) of the longest run in a LIGGGHTS log."""
    found = loops(text)
    if not found:
        raise EngineError(NO_LOOP)
    return max(found, key=lambda row: row[2])


def _first(pattern: re.Pattern, text: str, default: tuple):
    m = pattern.search(text)
    return m.groups() if m else default


def profile(text: str, timestep: float) -> dict[str, np.ndarray]:
    """One row per `run` of more than one step: the step and simulated time at its end, its cost per
    step, the share of each part of the loop, the atoms on the fullest and emptiest rank and the
    neighbour-list builds (per chunk, and steps per build)."""
    marks = list(LOOP.finditer(text))
    if not marks:
        raise EngineError(NO_LOOP)
    rows = []
    for i, m in enumerate(marks):
        seconds, procs, steps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
        if steps <= 1:
            continue
        before = text[marks[i - 1].end() if i else 0:m.start()]
        after = text[m.end():marks[i + 1].start() if i + 1 < len(marks) else len(text)]
        headers = list(THERMO_HEADER.finditer(before))
        thermo = THERMO_STEP.findall(before[headers[-1].end():]) if headers else []
        if not thermo:
            raise EngineError(f"no thermo row before the run summary at '{m.group(0)}': cannot tell its step")
        step = int(thermo[-1])
        # a run stopped by a SIGTERM still reports the steps it was asked for: count the ones it made
        steps = min(steps, step - int(thermo[0])) if len(thermo) > 1 else steps
        if steps < 1:
            continue
        parts = {name: float(pct) for name, _, pct in PART.findall(after)}
        nmax, nmin = _first(NLOCAL, after, (np.nan, np.nan))
        builds = int(_first(BUILDS, after, ("-1",))[0])
        rows.append((step, step * timestep, steps, procs, atoms, seconds, 1e3 * seconds / steps,
                     *(parts.get(p, np.nan) for p in PARTS), float(nmax), float(nmin),
                     builds, steps / builds if builds > 0 else np.nan, int(_first(DANGEROUS, after, ("-1",))[0])))
    names = ["step", "time_s", "steps", "procs", "atoms", "loop_s", "ms_per_step",
             *(f"{p.lower()}_pct" for p in PARTS), "atoms_rank_max", "atoms_rank_min",
             "neighbor_builds", "steps_per_build", "dangerous_builds"]
    cols = list(zip(*rows)) if rows else [()] * len(names)
    return {n: np.array(v) for n, v in zip(names, cols)}
