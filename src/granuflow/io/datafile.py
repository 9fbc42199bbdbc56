"""LIGGGHTS data files (``atom_style granular``) and LAMMPS atomfiles, read and written exactly.

A data file carries ids, types, diameters, densities, positions, image flags,
velocities and spins: it moves a state between scenes (``write_data`` ->
transform here -> ``read_data``). It does not carry the per-atom liquid
content, so that travels beside it as an atomfile (``variable q atomfile``;
``set group all property/atom surfaceLiquidContent v_q`` after ``run 0``).

Floats are written with 17 significant digits, so a read/write round trip
is bit-exact and masses (density x sphere volume) are kept exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow.errors import DeckError
from granuflow.state import Box, ParticleState

_HEADER_KEYS = {"atoms": "n_atoms", "atom types": "n_types"}
_SECTIONS = ("Atoms", "Velocities")


@dataclass
class GranularData:
    """Per-atom arrays of a granular data file, SI units, rows sorted by id."""

    box: np.ndarray  # (3, 2) lo/hi
    n_types: int
    ids: np.ndarray  # int64
    types: np.ndarray  # int64
    diameter: np.ndarray
    density: np.ndarray
    x: np.ndarray  # (n, 3) wrapped positions
    image: np.ndarray  # (n, 3) int periodic image flags
    v: np.ndarray  # (n, 3)
    omega: np.ndarray  # (n, 3)
    title: str = "granuflow"

    @property
    def n(self) -> int:
        return len(self.ids)

    @property
    def radius(self) -> np.ndarray:
        return 0.5 * self.diameter

    @property
    def mass(self) -> np.ndarray:
        return self.density * np.pi / 6.0 * self.diameter**3

    def state(self, liquid: np.ndarray, periodic=(False, False, True)) -> ParticleState:
        """The particles as a ParticleState (the analyses' input), with per-atom liquid."""
        return ParticleState(id=self.ids, type=self.types, radius=self.radius, mass=self.mass, x=self.x, v=self.v,
                             omega=self.omega, liquid=np.asarray(liquid, float),
                             box=Box(self.box[:, 0], self.box[:, 1], periodic))



def read_data(path: str | Path) -> GranularData:
    path = Path(path)
    if not path.exists():
        raise DeckError(f"data file {path} not found; run the scene that writes it first")
    lines = path.read_text().splitlines()
    header: dict[str, float] = {}
    box = np.zeros((3, 2))
    sections: dict[str, list[str]] = {}
    i = 1  # line 0 is the title
    current = None
    while i < len(lines):
        raw = lines[i].split("#")[0].strip()
        i += 1
        if not raw:
            continue
        word = raw.split()[0]
        if word in _SECTIONS or raw in ("Masses", "Ellipsoids", "Bonds"):
            current = word
            sections[current] = []
            continue
        if current is None:
            for key, name in _HEADER_KEYS.items():
                if raw.endswith(key):
                    header[name] = int(raw.split()[0])
            for axis, tag in enumerate(("xlo xhi", "ylo yhi", "zlo zhi")):
                if raw.endswith(tag):
                    box[axis] = [float(t) for t in raw.split()[:2]]
            continue
        sections[current].append(raw)
    if "n_atoms" not in header or "Atoms" not in sections:
        raise DeckError(f"{path} is not a LIGGGHTS data file (no 'atoms' header or Atoms section)")
    extra = set(sections) - set(_SECTIONS)
    if extra:
        raise DeckError(f"{path} has sections {sorted(extra)} that atom_style granular does not use")
    atoms = np.array([ln.split() for ln in sections["Atoms"]], dtype=float)
    if atoms.shape != (header["n_atoms"], 10):
        raise DeckError(f"{path}: expected {header['n_atoms']} granular atom lines of 10 columns "
                        f"(id type diameter density x y z ix iy iz), got {atoms.shape}")
    order = np.argsort(atoms[:, 0], kind="stable")
    atoms = atoms[order]
    ids = atoms[:, 0].astype(np.int64)
    v = np.zeros((len(ids), 3))
    omega = np.zeros((len(ids), 3))
    if "Velocities" in sections:
        vel = np.array([ln.split() for ln in sections["Velocities"]], dtype=float)
        vel = vel[np.argsort(vel[:, 0], kind="stable")]
        if vel.shape != (len(ids), 7) or not np.array_equal(vel[:, 0].astype(np.int64), ids):
            raise DeckError(f"{path}: Velocities section does not match the Atoms section")
        v, omega = vel[:, 1:4], vel[:, 4:7]
    return GranularData(box=box, n_types=int(header.get("n_types", atoms[:, 1].max())), ids=ids,
                        types=atoms[:, 1].astype(np.int64), diameter=atoms[:, 2], density=atoms[:, 3],
                        x=atoms[:, 4:7], image=atoms[:, 7:10].astype(np.int64), v=v, omega=omega,
                        title=lines[0].strip() if lines else "")


def _f(a: np.ndarray) -> list[str]:
    return [" ".join(f"{x:.17g}" for x in row) for row in np.atleast_2d(a)]


def write_data(path: str | Path, data: GranularData) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = [f"{data.title} (granuflow datafile)", "", f"{data.n} atoms", f"{data.n_types} atom types", ""]
    for axis, tag in enumerate(("xlo xhi", "ylo yhi", "zlo zhi")):
        out.append(f"{data.box[axis, 0]:.17g} {data.box[axis, 1]:.17g} {tag}")
    out += ["", "Atoms", ""]
    num = np.column_stack([data.diameter, data.density, data.x])
    for i, t, row, img in zip(data.ids, data.types, _f(num), data.image):
        out.append(f"{i} {t} {row} {img[0]} {img[1]} {img[2]}")
    out += ["", "Velocities", ""]
    for i, row in zip(data.ids, _f(np.column_stack([data.v, data.omega]))):
        out.append(f"{i} {row}")
    path.write_text("\n".join(out) + "\n")
    return path


def read_atomfile(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(ids, values) from a LAMMPS atomfile holding one set; rows sorted by id."""
    path = Path(path)
    if not path.exists():
        raise DeckError(f"atomfile {path} not found; the source scene must write it")
    rows = [ln.split("#")[0].split() for ln in path.read_text().splitlines()]
    rows = [r for r in rows if r]
    if not rows or len(rows[0]) != 1:
        raise DeckError(f"{path} is not a LAMMPS atomfile (first line must be the atom count)")
    n = int(rows[0][0])
    body = np.array(rows[1:1 + n], dtype=float)
    if body.shape != (n, 2):
        raise DeckError(f"{path}: expected {n} lines 'id value', got {body.shape}")
    order = np.argsort(body[:, 0], kind="stable")
    return body[order, 0].astype(np.int64), body[order, 1]


def write_atomfile(path: str | Path, ids, values, comment: str = "per-atom value") -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ids = np.asarray(ids, np.int64)
    values = np.asarray(values, float)
    lines = [f"# {comment}", str(len(ids))] + [f"{i} {v:.17g}" for i, v in zip(ids, values)]
    path.write_text("\n".join(lines) + "\n")
    return path
