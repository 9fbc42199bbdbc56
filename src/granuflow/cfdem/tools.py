"""Running OpenFOAM's tools (Debian's v1912) and LIGGGHTS on a case, and reading what they say.

Debian's OpenFOAM needs only ``WM_PROJECT_DIR`` of OpenFOAM's environment (without it every
tool fails with "Could not find mandatory etc entry"); its bashrc is not sourced.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from granuflow.errors import EngineError

DEBIAN_OPENFOAM = "/usr/share/openfoam"
#: Tool warnings that only say v1912 prefers newer syntax than the OpenFOAM-6 CFDEM targets: notes, not faults.
COMPAT_WARNINGS = (
    re.compile(r"'convertToMeters' entry instead of 'scale'"),
    re.compile(r"Unknown compression specifier 'uncompressed'"),
)
_FATAL = re.compile(r"--> FOAM FATAL (IO )?ERROR:?")
_WARNING = re.compile(r"--> FOAM (IO)?Warning ?:")


@dataclass(frozen=True)
class Result:
    tool: str
    returncode: int
    stdout: str
    stderr: str

    @property
    def fatal(self) -> str | None:
        """OpenFOAM's FATAL ERROR message, on one line (None if there is none)."""
        return _message(self.stdout + "\n" + self.stderr, _FATAL)

    def fatal_file(self) -> Path | None:
        """The file OpenFOAM's FATAL IO ERROR names ("file: /case/0/U.boundaryField from line ..."),
        without the dictionary scope it appends."""
        m = re.search(r"^\s*file: (\S+)", self.stdout + "\n" + self.stderr, flags=re.M)
        if not m:
            return None
        path = Path(m.group(1))
        while path.suffix and not path.is_file():
            path = path.with_suffix("")
        return path if path.is_file() else None

    def warnings(self) -> tuple[list[str], list[str]]:
        """(warnings, compatibility notes) on stderr, one line each."""
        faults, notes = [], []
        for block in _blocks(self.stderr, _WARNING):
            (notes if any(p.search(block) for p in COMPAT_WARNINGS) else faults).append(block)
        return faults, notes

    def failure(self) -> str | None:
        """Why the tool failed, in the tool's own words (None if it did not)."""
        if self.returncode == 0 and self.fatal is None:
            return None
        msg = self.fatal or last_lines(self.stderr or self.stdout)
        return f"{self.tool} exited with {self.returncode}: {msg}" if self.returncode else f"{self.tool}: {msg}"


def _blocks(text: str, start: re.Pattern) -> list[str]:
    """Each message starting at `start`, up to the next blank line, joined on one line."""
    out = []
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if start.search(line):
            body = []
            for nxt in lines[i + 1:i + 12]:
                if not nxt.strip():
                    if body:
                        break
                    continue
                if start.search(nxt):
                    break
                body.append(nxt.strip())
            # "From function ..." and "in file ..." lines locate the C++ code, not the fault
            text_ = " ".join(b for b in body if not b.startswith(("From ", "in file ", "From function")))
            out.append(" ".join(text_.split()) or line.strip())
    return out


def _message(text: str, start: re.Pattern) -> str | None:
    found = _blocks(text, start)
    return found[0] if found else None


def last_lines(text: str, n: int = 3) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return " | ".join(lines[-n:]) or "no output"


def environment() -> dict:
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", DEBIAN_OPENFOAM)
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    return env


def require(*tools: str) -> None:
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        raise EngineError(f"{', '.join(missing)} not found: install Debian's OpenFOAM and LIGGGHTS "
                          "(`bash scripts/bootstrap.sh` does) to check a CFDEM case")


def run(tool: str, *args: str, cwd: Path, timeout: float = 300.0) -> Result:
    """Run an OpenFOAM tool (or any program) in `cwd`, capturing its output."""
    try:
        p = subprocess.run([tool, *args], cwd=cwd, env=environment(), capture_output=True, text=True,
                           timeout=timeout, errors="replace")
    except subprocess.TimeoutExpired:
        return Result(tool, -1, "", f"timed out after {timeout:g} s")
    return Result(tool, p.returncode, p.stdout, p.stderr)


def liggghts_styles() -> str:
    """`liggghts -h` (lists every compiled style)."""
    return run("liggghts", "-h", cwd=Path.cwd(), timeout=60).stdout
