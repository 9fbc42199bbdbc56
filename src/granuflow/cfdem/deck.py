"""What a CFDEM case's LIGGGHTS deck sets for the coupling: its last timestep, gravity, processor
grid, couple/cfd fixes and boundary, read from the input text (comments, ``&`` continuations
and simple ``variable`` substitutions handled; anything else is left unread, never guessed).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

_VAR = re.compile(r"\$\{(\w+)\}|\$(\w)")


@dataclass(frozen=True)
class Command:
    line: int
    words: tuple[str, ...]


@dataclass
class Deck:
    path: Path
    commands: list[Command] = field(default_factory=list)

    def all(self, name: str) -> list[Command]:
        return [c for c in self.commands if c.words[0] == name]

    def fixes(self, style: str) -> list[Command]:
        """`fix ID group STYLE ...` commands of a style."""
        return [c for c in self.all("fix") if len(c.words) > 3 and c.words[3] == style]

    def timestep(self) -> float | None:
        """The last timestep: CFDEM reads the DEM timestep after running the deck."""
        steps = self.all("timestep")
        return _number(steps[-1].words[1]) if steps and len(steps[-1].words) > 1 else None

    def gravity(self) -> tuple[float, float, float] | None:
        """Gravity vector of `fix ... gravity MAG vector x y z` (None if absent or not numeric)."""
        for c in self.fixes("gravity"):
            w = c.words
            if len(w) >= 9 and w[5] == "vector":
                mag, vec = _number(w[4]), [_number(x) for x in w[6:9]]
                if mag is None or None in vec:
                    return None
                norm = math.sqrt(sum(v * v for v in vec))
                return tuple(mag * v / norm for v in vec) if norm else None
        return None

    def processors(self) -> tuple[str, ...] | None:
        c = self.all("processors")
        return tuple(c[-1].words[1:4]) if c and len(c[-1].words) >= 4 else None

    def boundary(self) -> tuple[str, ...] | None:
        c = self.all("boundary")
        return tuple(c[-1].words[1:4]) if c and len(c[-1].words) >= 4 else None

    def couple_every(self) -> int | None:
        for c in self.fixes("couple/cfd"):
            w = list(c.words)
            if "couple_every" in w and w.index("couple_every") + 1 < len(w):
                v = _number(w[w.index("couple_every") + 1])
                return int(v) if v is not None else None
        return None


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _strip_comment(line: str) -> str:
    out, quote = [], False
    for ch in line:
        if ch == '"':
            quote = not quote
        if ch == "#" and not quote:
            break
        out.append(ch)
    return "".join(out)


def read(path: str | Path) -> Deck:
    """The deck's commands, with `variable NAME equal|index|string VALUE` substituted where VALUE is one word."""
    path = Path(path)
    deck = Deck(path)
    variables: dict[str, str] = {}
    pending, start = "", 0
    for no, raw in enumerate(path.read_text(errors="replace").splitlines(), 1):
        text = _strip_comment(raw).rstrip()
        if not pending:
            start = no
        if text.endswith("&"):
            pending += text[:-1] + " "
            continue
        text, pending = pending + text, ""
        if not text.strip():
            continue
        text = _VAR.sub(lambda m: variables.get(m.group(1) or m.group(2), m.group(0)), text)
        words = tuple(w.strip('"') for w in re.findall(r'"[^"]*"|\S+', text))
        if words[0] == "variable" and len(words) == 4 and words[2] in ("equal", "index", "string"):
            variables[words[1]] = words[3]
        deck.commands.append(Command(start, words))
    return deck
