"""The CFDEM rules no OpenFOAM tool checks, over a case's dictionaries (as OpenFOAM read them) and
its DEM deck. Each rule is a small function yielding Problems; RULES lists them in order.

Numbers in the rule names refer to the list in docs/settling-cfdem.md.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from granuflow.cfdem import foam, models
from granuflow.cfdem.deck import Deck

CP = "CFD/constant/couplingProperties"
LC = "CFD/constant/liggghtsCommands"
CD = "CFD/system/controlDict"
DP = "CFD/system/decomposeParDict"
G = "CFD/constant/g"
#: Relative tolerance of the timing and gravity comparisons (CFDEM's own is SMALL = 1e-15 absolute).
RTOL = 1e-9

REQUIRED = {
    CP: ("modelType", "couplingInterval", "voidFractionModel", "locateModel", "meshMotionModel", "IOModel",
         "probeModel", "dataExchangeModel", "averagingModel", "clockModel", "smoothingModel", "forceModels",
         "momCoupleModels", "turbulenceModelType"),
    LC: ("liggghtsCommandModels",),
    CD: ("application", "startTime", "endTime", "deltaT", "writeControl", "writeInterval"),
    "CFD/constant/transportProperties": ("transportModel", "nu"),
    "CFD/constant/turbulenceProperties": ("simulationType",),
    G: ("dimensions", "value"),
    DP: ("numberOfSubdomains", "method"),
}


@dataclass(frozen=True)
class Problem:
    file: str  # relative to the case directory
    rule: str  # the key or rule
    message: str

    def __str__(self) -> str:
        return f"{self.file}: {self.rule}: {self.message}"


@dataclass
class Case:
    """What the rules read: dictionaries by case-relative path, the DEM deck, the run scripts."""

    dir: Path
    dicts: dict = field(default_factory=dict)  # rel -> foam.Dict
    deck: Deck | None = None
    deck_rel: str | None = None
    scripts: dict = field(default_factory=dict)  # rel -> text
    bbox: object = None  # the mesh's bounding box (3, 2) from checkMesh

    def d(self, rel: str) -> foam.Dict:
        return self.dicts.get(rel) or foam.Dict()

    def list_of(self, rel: str, key: str) -> list[str] | None:
        """Words of a list entry `key (a b c)` (None if absent or not a list)."""
        w = self.d(rel).words(key)
        if not w or w[0] != "(" or w[-1] != ")":
            return None
        return [x.strip('"') for x in w[1:-1]]

    def props(self, name: str) -> foam.Dict | None:
        """couplingProperties' <name>Props, also through a regex key such as "(twoWayMPIProps|M2MProps)"."""
        want = name + "Props"
        for key, value in self.d(CP).entries.items():
            if not isinstance(value, foam.Dict):
                continue
            k = key.strip('"')
            if k == want or (key.startswith('"') and _fullmatch(k, want)):
                return value
        return None

    def number(self, rel: str, key: str) -> float | None:
        w = self.d(rel).word(key)
        return float(w) if w is not None and foam.is_number(w) else None


def _fullmatch(pattern: str, text: str) -> bool:
    try:
        return re.fullmatch(pattern, text) is not None
    except re.error:
        return False


def _allowed(name: str, names) -> str:
    close = difflib.get_close_matches(name, names, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"'{name}' is not a CFDEM model name{hint}; allowed: {', '.join(names)}"


def _on(word: str | None) -> bool | None:
    if word is None:
        return None
    w = word.lower()
    return True if w in ("on", "yes", "true", "y", "1") else False if w in ("off", "no", "false", "n", "0", "none") else None


# ---------------------------------------------------------------- rules
def required_keys(case: Case):
    for rel, keys in REQUIRED.items():
        if rel not in case.dicts:
            yield Problem(rel, "file", "missing: a CFDEM case needs it")
            continue
        for key in keys:
            if case.d(rel).get(key) is None:
                yield Problem(rel, key, "required key is missing")


def model_names(case: Case):
    """Model names from CFDEM's own lists: no OpenFOAM tool knows them."""
    cp = case.d(CP)
    for key, names in models.SELECTORS.items():
        name = cp.word(key)
        if name is not None and name not in names:
            yield Problem(CP, key, _allowed(name, names))
    mt = cp.word("modelType")
    if mt is not None and mt not in models.MODEL_TYPES:
        yield Problem(CP, "modelType", f"'{mt}' unknown; allowed: {', '.join(models.MODEL_TYPES)}")
    for key, names, rel in (("forceModels", models.FORCE_MODELS, CP), ("momCoupleModels", models.MOM_COUPLE_MODELS, CP),
                            ("liggghtsCommandModels", models.LIGGGHTS_COMMAND_MODELS, LC)):
        listed = case.list_of(rel, key)
        if case.d(rel).get(key) is not None and listed is None:
            yield Problem(rel, key, f"not a list: {' '.join(case.d(rel).words(key) or [])}")
        for name in listed or []:
            if name not in names:
                yield Problem(rel, key, _allowed(name, names))


def model_props(case: Case):
    """Every selected model that reads <name>Props has it, with the keys it reads without a default."""
    cp = case.d(CP)
    selected = [cp.word(k) for k in models.SELECTORS] + (case.list_of(CP, "forceModels") or []) + (
        case.list_of(CP, "momCoupleModels") or [])
    for name in filter(None, selected):
        props = case.props(name)
        if name in models.PROPS and props is None:
            yield Problem(CP, f"{name}Props", f"missing: model {name} reads it (CFDEM stops otherwise)")
        for key in models.PROPS_REQUIRED.get(name, ()) if props is not None else ():
            if props.get(key) is None:
                yield Problem(CP, f"{name}Props/{key}", "required key is missing")
    wl = case.d(LC).get("writeLiggghtsProps")
    if "writeLiggghts" in (case.list_of(LC, "liggghtsCommandModels") or []) and isinstance(wl, foam.Dict):
        if wl.get("overwrite") is None:
            yield Problem(LC, "writeLiggghtsProps/overwrite", "required key is missing")
        path = wl.word("path")
        if path is not None and not (case.dir / "CFD" / path).is_dir():
            yield Problem(LC, "writeLiggghtsProps/path", f"'{path}' does not exist (relative to CFD/); CFDEM stops")


def liggghts_path(case: Case):
    props = case.props(case.d(CP).word("dataExchangeModel") or "twoWayMPI")
    path = props.word("liggghtsPath") if props is not None else None
    if path is not None and not (case.dir / "CFD" / path).is_file():
        yield Problem(CP, "twoWayMPIProps/liggghtsPath", f"'{path}' not found (paths are relative to CFD/)")


def model_type(case: Case):
    """Rule 11: modelType A / Bfull need gradPForce + viscForce; B must not have them; buoyancy needs Archimedes."""
    mt = case.d(CP).word("modelType")
    forces = case.list_of(CP, "forceModels") or []
    for need in models.REQUIRES.get(mt, ()):
        if need not in forces:
            yield Problem(CP, "forceModels", f"modelType {mt} needs {need} (CFDEM stops: '{need} model not found')")
    for bad in models.FORBIDS.get(mt, ()):
        if bad in forces:
            yield Problem(CP, "forceModels", f"modelType {mt} forbids {bad} (CFDEM: 'do not use gradPForce and "
                          "viscForce with model type B')")
    if forces and "Archimedes" not in forces and "ArchimedesIB" not in forces:
        yield Problem(CP, "forceModels", "no Archimedes: cfdemSolverPiso's p has no hydrostatic part, so the "
                      "particles would feel no buoyancy")


def momentum_coupling(case: Case):
    """cfdemSolverPiso rejects explicitCouple and reads the implicitCouple model's Ksl."""
    if case.d(CD).word("application") != "cfdemSolverPiso":
        return
    couple = case.list_of(CP, "momCoupleModels") or []
    if "explicitCouple" in couple:
        yield Problem(CP, "momCoupleModels", "explicitCouple is rejected by cfdemSolverPiso (checkImCoupleM.H)")
    if couple and "implicitCouple" not in couple:
        yield Problem(CP, "momCoupleModels", "cfdemSolverPiso needs implicitCouple (it reads its Ksl)")


def fixed_timestep(case: Case):
    """Rule 8: an adjustable CFD time step is a FatalError in cfdemCloud."""
    adj = _on(case.d(CD).word("adjustTimeStep"))
    if adj and not _on(case.d(CP).word("allowAdjustTimeStep")):
        yield Problem(CD, "adjustTimeStep", "must be no: CFDEM stops on an adjustable CFD time step")


def coupling_time(case: Case):
    """Rules 1, 7, 9, 10: CFD deltaT <= couplingInterval x DEM dt (the deck's last timestep) and divides it."""
    n, dt_cfd = case.number(CP, "couplingInterval"), case.number(CD, "deltaT")
    dt_dem = case.deck.timestep() if case.deck else None
    if case.deck is not None and dt_dem is None:
        yield Problem(case.deck_rel, "timestep", "no numeric timestep command: the coupling time cannot be checked")
    if None in (n, dt_cfd, dt_dem):
        return
    tc = n * dt_dem
    if dt_cfd > tc * (1 + RTOL):
        yield Problem(CD, "deltaT", f"{dt_cfd:g} s is larger than the coupling time couplingInterval x DEM "
                      f"timestep = {n:g} x {dt_dem:g} s = {tc:g} s (CFDEM: 'CFD time-step bigger than coupling time')")
    elif abs(round(tc / dt_cfd) * dt_cfd - tc) > RTOL * tc:
        yield Problem(CD, "deltaT", f"{dt_cfd:g} s does not divide the coupling time {tc:g} s (CFDEM: 'Coupling "
                      "time ... is not a multiple of CFD time-step')")
    every = case.deck.couple_every()
    if every is not None and every != n:
        yield Problem(case.deck_rel, "couple_every", f"{every} differs from couplingInterval {n:g} (CFDEM "
                      "overrides it with couplingInterval: keep them equal)")


def gravity(case: Case):
    """Rule 2: constant/g equals the DEM deck's fix gravity."""
    w = case.d(G).words("value")
    if not w or case.deck is None:
        return
    g = [float(x) for x in w if foam.is_number(x)]
    dem = case.deck.gravity()
    if dem is None:
        yield Problem(case.deck_rel, "fix gravity", "no numeric `fix ... gravity MAG vector x y z`: cannot compare "
                      "with constant/g")
        return
    if len(g) != 3 or any(abs(a - b) > RTOL * max(1.0, abs(b)) for a, b in zip(g, dem)):
        yield Problem(G, "value", f"({' '.join(f'{x:g}' for x in g)}) differs from the DEM gravity "
                      f"({' '.join(f'{x:g}' for x in dem)}) of {case.deck_rel}")


def subdomains(case: Case):
    """Rule 4: numberOfSubdomains = MPI ranks = product of the DEM processors grid (and of the method's n)."""
    nsub = case.number(DP, "numberOfSubdomains")
    if nsub is None:
        return
    nsub = int(nsub)
    method = case.d(DP).word("method")
    coeffs = case.d(DP).words(f"{method}Coeffs/n")
    if method in ("simple", "hierarchical") and coeffs:
        n = [int(float(x)) for x in coeffs if foam.is_number(x)]
        if len(n) == 3 and math.prod(n) != nsub:
            yield Problem(DP, f"{method}Coeffs/n", f"({' '.join(map(str, n))}) makes {math.prod(n)} subdomains, "
                          f"numberOfSubdomains is {nsub}")
    grid = case.deck.processors() if case.deck else None
    if grid is not None:
        fixed = [int(x) for x in grid if x.isdigit()]
        if len(fixed) == 3 and math.prod(fixed) != nsub:
            yield Problem(case.deck_rel, "processors", f"{' '.join(grid)} makes {math.prod(fixed)} DEM ranks, "
                          f"numberOfSubdomains is {nsub} (LIGGGHTS: 'Specified processors != physical processors')")
        elif len(fixed) < 3 and fixed and nsub % math.prod(fixed):
            yield Problem(case.deck_rel, "processors", f"{' '.join(grid)} cannot split {nsub} ranks")
    for rel, text in case.scripts.items():
        for m in re.finditer(r"(?:mpirun|mpiexec|srun)\b[^\n]*?\s-(?:np|n)\s+\"?(\d+)|nrProcs=\"?(\d+)", text):
            ranks = int(m.group(1) or m.group(2))
            if ranks != nsub:
                yield Problem(rel, "ranks", f"starts {ranks} rank(s), numberOfSubdomains is {nsub}")


def force_fix(case: Case):
    """Rule 5: implForceDEM false <-> `couple/cfd/force`, true <-> `couple/cfd/force/implicit`."""
    if case.deck is None:
        return
    if not case.deck.fixes("couple/cfd"):
        yield Problem(case.deck_rel, "fix couple/cfd", "missing: CFDEM exchanges data through it")
    has_explicit = bool(case.deck.fixes("couple/cfd/force"))
    has_implicit = any(case.deck.fixes(s) for s in ("couple/cfd/force/implicit",
                                                    "couple/cfd/force/implicit/accumulated"))
    for drag in (m for m in case.list_of(CP, "forceModels") or [] if m in models.DRAG_MODELS):
        props = case.props(drag)
        impl = _on(props.word("implForceDEM")) if props is not None else None
        if impl is None:
            yield Problem(CP, f"{drag}Props/implForceDEM", "not set: its default changed from false to true after "
                          "CFDEM 3.8.0; write it, matching the deck's couple/cfd/force fix")
        elif impl and not has_implicit:
            yield Problem(case.deck_rel, "fix couple/cfd/force/implicit", f"missing: {drag}Props has implForceDEM true")
        elif not impl and not has_explicit:
            yield Problem(case.deck_rel, "fix couple/cfd/force", f"missing: {drag}Props has implForceDEM false")


RULES = (required_keys, model_names, model_props, liggghts_path, model_type, momentum_coupling, fixed_timestep,
         coupling_time, gravity, subdomains, force_fix)


def fields_needed(case: Case) -> dict[str, tuple[int, ...] | None]:
    """Fields the solver and the selected models read from 0/ (name -> dimensions, None = any)."""
    need: dict = dict(models.SOLVER_FIELDS)
    for key in models.SELECTORS:
        for name in models.MODEL_FIELDS.get(case.d(CP).word(key) or "", ()):
            need[name] = None
    return need


def field_problems(case: Case, patches: dict[str, str] | None):
    """Every needed field exists with its dimensions; its patch entries name the mesh's patches."""
    for name, dims in fields_needed(case).items():
        rel = f"CFD/0/{name}"
        if rel not in case.dicts:
            yield Problem(rel, "field", "missing: " + ("cfdemSolverPiso reads it" if name in models.SOLVER_FIELDS
                                                        else "a selected model reads it"))
            continue
        d = case.dicts[rel]
        got = [x for x in d.words("dimensions") or [] if x not in "[]"]
        if dims is not None and got and [float(x) for x in got if foam.is_number(x)] != list(map(float, dims)):
            yield Problem(rel, "dimensions", f"[{' '.join(got)}], expected [{' '.join(map(str, dims))}]")
        bf = d.get("boundaryField")
        if patches is None or not isinstance(bf, foam.Dict):
            continue
        keys = list(bf.entries)
        for key in keys:
            k = key.strip('"')
            if not key.startswith('"') and k not in patches and k not in set(patches.values()):
                yield Problem(rel, f"boundaryField/{k}", f"names no patch of the mesh (patches: {', '.join(patches)})")
        for patch, kind in patches.items():
            if not any(k.strip('"') in (patch, kind) or (k.startswith('"') and _fullmatch(k.strip('"'), patch))
                       for k in keys):
                yield Problem(rel, "boundaryField", f"no entry for patch '{patch}'")
