"""Read a LIGGGHTS log as it grows: thermo rows, errors, granuflow markers, run summary."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

_MARKER = re.compile(r"^GRANUFLOW (\w+)(.*)$")
_KV = re.compile(r"(\w+)=(\S+)")


@dataclass
class LogState:
    """What the log has shown so far. `problem` is set on the first sign of failure."""

    columns: list[str] = field(default_factory=list)
    last: dict[str, float] = field(default_factory=dict)
    last_line: str = ""
    atoms_max: int = 0
    warnings: list[str] = field(default_factory=list)
    markers: dict[str, dict[str, str]] = field(default_factory=dict)
    version: str = ""
    bed_rotation: list[float] = field(default_factory=list)  # thermo column wbed, if the deck prints it
    problem: str | None = None
    problem_line: str = ""


class LogWatcher:
    """Incrementally parse `log.liggghts`; call `poll()` repeatedly, then `poll()` once more at exit."""

    def __init__(self, path: Path, vmax_limit: float | None = None):
        self.path = Path(path)
        self.vmax_limit = vmax_limit
        self.state = LogState()
        self._offset = 0
        self._partial = ""
        self._warning_open = False

    def poll(self) -> LogState:
        if not self.path.exists():
            return self.state
        with open(self.path, errors="replace") as fh:
            fh.seek(self._offset)
            chunk = fh.read()
            self._offset = fh.tell()
        text = self._partial + chunk
        lines = text.split("\n")
        self._partial = lines.pop()  # an unfinished line waits for the next poll
        for line in lines:
            self._line(line.rstrip())
        return self.state

    def _fail(self, why: str, line: str) -> None:
        if self.state.problem is None:
            self.state.problem, self.state.problem_line = why, line.strip()

    def _line(self, line: str) -> None:
        s = self.state
        stripped = line.strip()
        if not stripped:
            return
        if line.startswith("\t") and s.warnings and self._warning_open:
            s.warnings[-1] = f"{s.warnings[-1]} {stripped}".replace(":  ", ": ")
            return
        self._warning_open = False
        if stripped.startswith("LIGGGHTS (Version"):
            s.version = stripped
        if stripped.startswith("ERROR"):
            self._fail("LIGGGHTS reported an error", stripped)
            return
        if stripped.startswith("WARNING"):
            s.warnings.append(stripped)
            self._warning_open = True  # LIGGGHTS continues some warnings on tab-indented lines
            if "time step too large or skin too small" in stripped:
                self._fail("unstable: timestep too large or skin too small", stripped)
            return
        m = _MARKER.match(stripped)
        if m:
            s.markers[m.group(1)] = dict(_KV.findall(m.group(2)))
            return
        if stripped.startswith("Dangerous builds"):
            n = int(stripped.split("=")[-1])
            if n > 0:
                self._fail("unstable: neighbour list rebuilt after particles moved more than half the skin", stripped)
            return
        words = stripped.split()
        if words[0] == "Step" and len(words) > 1:
            s.columns = words
            return
        if s.columns and len(words) == len(s.columns) and _numeric(words[0]):
            self._thermo(words, stripped)

    def _thermo(self, words: list[str], line: str) -> None:
        s = self.state
        try:
            row = dict(zip(s.columns, (float(w) for w in words)))
        except ValueError:
            return
        s.last, s.last_line = row, line
        if any(math.isnan(v) or math.isinf(v) for v in row.values()):
            self._fail("NaN or infinite value in the thermo output", line)
        atoms = int(row.get("Atoms", 0))
        if atoms < s.atoms_max:
            self._fail(f"lost atoms: {s.atoms_max - atoms} particles left the simulation", line)
        s.atoms_max = max(s.atoms_max, atoms)
        if "wbed" in row:  # LIGGGHTS prints c_wbed as wbed
            s.bed_rotation.append(row["wbed"])
        vmax = row.get("vmaxc")  # LIGGGHTS prints c_vmaxc as vmaxc
        if self.vmax_limit and vmax is not None and vmax > self.vmax_limit:
            self._fail(f"unstable: a particle moves at {vmax:.3g} m/s, above the {self.vmax_limit:.3g} m/s "
                       "that this scene can produce", line)


def _numeric(word: str) -> bool:
    try:
        float(word)
        return True
    except ValueError:
        return False
