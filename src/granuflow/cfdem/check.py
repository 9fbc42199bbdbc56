"""`granuflow check-case DIR`: validate a CFDEM case by every means short of running the coupled solver.

Stages, each on a scratch copy (DIR is never modified):
1. every dictionary under CFD/0, CFD/constant, CFD/system: read strictly here (repeated keys, a
   missing ``;``), then by ``foamDictionary -expand`` (exit code, any warning), and every entry
   read back from OpenFOAM's reading with the value written;
2. the CFDEM rules no OpenFOAM tool checks (granuflow.cfdem.rules) and the fields the models need;
3. ``blockMesh`` (if the case has no mesh) and ``checkMesh`` ("Mesh OK."), ``foamToVTK`` (reads
   every field against the mesh), ``decomposePar`` (ranks > 1), ``pisoFoam -dry-run``;
4. the DEM deck standalone in LIGGGHTS from CFD/ (as CFDEM runs it), for the steps it runs before
   CFDEM takes over (zero production steps), with its couple/cfd fixes when this LIGGGHTS has
   them (Debian's does: forces stay zero) and without them otherwise; then the DEM box against the
   mesh and the placed bed against the mesh.
Each problem names the file, the key or rule, and the tool's own message.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granuflow.cfdem import deck as deckmod
from granuflow.cfdem import foam, models, tools
from granuflow.cfdem.rules import CP, DP, RULES, Case, Problem, field_problems
from granuflow.engine import launch
from granuflow.errors import DeckError

DICT_DIRS = ("CFD/0", "CFD/constant", "CFD/system")
SCRIPTS = ("Allrun.sh", "parCFDDEMrun.sh", "Allrun", "parDEMrun.sh")
#: More DEM ranks than this are not started here: the deck's processors grid is then set to `* * *`
#: and it runs on one rank (noted in the report).
MAX_LOCAL_RANKS = 4
#: DEM outputs not copied into the scratch case (dumps can be large; the deck rewrites them).
_SKIP_DEM = shutil.ignore_patterns("dump*", "*.atoms", "*.pairs", "*.vtk", "*.vtu", "log.*")
_BBOX = re.compile(r"Overall domain bounding box \(([^)]*)\) \(([^)]*)\)")
_BOX_MARK = "GRANUFLOW_CHECK box"


@dataclass
class Report:
    case: Path
    problems: list[Problem] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    passed: list[str] = field(default_factory=list)  # what ran clean, one line per stage

    @property
    def ok(self) -> bool:
        return not self.problems


def check_case(case: str | Path, *, dem: bool = True, keep: Path | None = None) -> Report:
    """Check the CFDEM case in `case`; `keep`: use this scratch directory and leave it for inspection."""
    case = Path(case)
    if not (case / "CFD").is_dir():
        raise DeckError(f"{case} is not a CFDEM case: no CFD/ directory (layout of CFDEM's tutorials: CFD/, DEM/)")
    tools.require("foamDictionary", "blockMesh", "checkMesh", "foamToVTK", "pisoFoam", "decomposePar")
    if keep is not None:
        keep = Path(keep)
        if keep.resolve().is_relative_to(case.resolve()) or (keep.exists() and any(keep.iterdir())):
            raise DeckError(f"--keep {keep}: must be a new or empty directory outside {case}")
    report = Report(case)
    scratch = keep if keep is not None else Path(tempfile.mkdtemp(prefix="granuflow-check-"))
    try:
        _copy(case, scratch)
        c = Case(dir=scratch)
        _dictionaries(c, report)
        _deck(c, report)
        for rule in RULES:
            report.problems += list(rule(c))
        patches = _mesh(c, report)
        report.problems += list(field_problems(c, patches))
        if patches is not None:
            _openfoam(c, report)
        if dem and c.deck is not None:
            _dem_run(c, report)
    finally:
        if keep is None:
            shutil.rmtree(scratch, ignore_errors=True)
    # name the case, not the scratch copy, in the tools' messages
    here = lambda text: text.replace(str(scratch.resolve()), str(case)).replace(str(scratch), str(case))  # noqa: E731
    report.problems = list(dict.fromkeys(Problem(p.file, p.rule, here(p.message)) for p in report.problems))
    report.notes = [here(n) for n in report.notes]
    return report


def _copy(case: Path, scratch: Path) -> None:
    """CFD's 0/, constant/, system/ (no time or processor directories), DEM/ without dumps, the scripts."""
    scratch.mkdir(parents=True, exist_ok=True)
    for sub in DICT_DIRS:
        if (case / sub).is_dir():
            shutil.copytree(case / sub, scratch / sub, dirs_exist_ok=True)
    if (case / "DEM").is_dir():
        shutil.copytree(case / "DEM", scratch / "DEM", ignore=_SKIP_DEM, dirs_exist_ok=True)
    for name in SCRIPTS:
        if (case / name).is_file():
            shutil.copy2(case / name, scratch / name)


def _dict_files(root: Path) -> list[str]:
    """OpenFOAM dictionaries (files with a FoamFile header) under the dictionary directories."""
    out = []
    for sub in DICT_DIRS:
        base = root / sub
        if not base.is_dir():
            continue
        for p in sorted(base.iterdir()):
            if p.is_file() and "FoamFile" in p.read_text(errors="replace")[:4000]:
                out.append(str(p.relative_to(root)))
    return out


def _short(words: list[str] | None, n: int = 60) -> str:
    text = "(a dictionary)" if words is None else " ".join(words)
    return text if len(text) <= n else text[:n - 3] + "..."


def _dictionaries(c: Case, report: Report) -> None:
    """Stage 1: strict reading, foamDictionary -expand, read-back of every entry."""
    files = _dict_files(c.dir)
    for rel in files:
        ours = foam.parse(c.dir / rel)
        report.problems += [Problem(rel, i.key or "syntax", f"line {i.line}: {i.message}") for i in ours.issues]
        res = tools.run("foamDictionary", "-precision", "17", "-expand", rel, cwd=c.dir)
        failure = res.failure()
        warnings, notes = res.warnings()
        report.notes += [f"{rel}: foamDictionary: {n}" for n in notes]
        if failure:
            report.problems.append(Problem(rel, "foamDictionary -expand", failure))
            c.dicts[rel] = ours.root  # the rules still read what was written
            continue
        report.problems += [Problem(rel, "foamDictionary -expand", f"warning: {w}") for w in warnings]
        theirs = foam.parse_text(res.stdout, c.dir / rel).root
        c.dicts[rel] = theirs
        read_back = foam.flatten(theirs)
        for key, written in foam.flatten(ours.root).items():
            if key not in read_back:
                report.problems.append(Problem(rel, key, "written but not read by OpenFOAM (foamDictionary -expand)"))
            elif (written is None) != (read_back[key] is None) or (
                    written is not None and not foam.same_value(written, read_back[key])):
                report.problems.append(Problem(rel, key, f"reads back as '{_short(read_back[key])}', written "
                                                         f"'{_short(written)}' (foamDictionary -expand)"))
    report.passed.append(f"{len(files)} dictionaries read strictly and by foamDictionary -expand, every entry read back")
    for name in SCRIPTS:
        if (c.dir / name).is_file():
            c.scripts[name] = (c.dir / name).read_text(errors="replace")


def _deck(c: Case, report: Report) -> None:
    props = c.props(c.d(CP).word("dataExchangeModel") or "twoWayMPI")
    path = props.word("liggghtsPath") if props is not None else None
    if path is None:
        report.notes.append("no liggghtsPath in couplingProperties: the DEM deck is not checked")
        return
    full = (c.dir / "CFD" / path).resolve()
    if full.is_file():
        c.deck = deckmod.read(full)
        c.deck_rel = str(full.relative_to(c.dir.resolve()))


def _patches(c: Case) -> dict[str, str]:
    text = (c.dir / "CFD/constant/polyMesh/boundary").read_text(errors="replace")
    return {m.group(1): m.group(2) for m in re.finditer(r"^\s*(\w+)\s*\{\s*type\s+(\w+);", text, flags=re.M)}


def _tool(c: Case, report: Report, rel: str, rule: str, *args: str) -> tools.Result:
    """Run an OpenFOAM tool in the scratch CFD/; its failure and warnings become problems (notes for
    v1912's complaints about OpenFOAM-6 syntax)."""
    res = tools.run(*args, cwd=c.dir / "CFD")
    warnings, notes = res.warnings()
    report.notes += [f"{rel}: {args[0]}: {n}" for n in notes]
    named = res.fatal_file()
    if named is not None and named.resolve().is_relative_to(c.dir.resolve()):
        rel = str(named.resolve().relative_to(c.dir.resolve()))  # the file the tool names
    failure = res.failure()
    ext = re.search(r"Unknown \w+ type (\w+)", res.fatal or "")
    if ext and ext.group(1) in models.OPENFOAM_EXTENSIONS:
        report.notes.append(f"{rel}: {args[0]} stops at {ext.group(1)}, which CFDEM's own libraries provide: "
                            "the rest of this tool's check did not run")
        return res
    # a fault every later tool trips over again is reported once, by the first tool
    if failure and not any(res.fatal and res.fatal in p.message for p in report.problems):
        report.problems.append(Problem(rel, rule, failure))
    report.problems += [Problem(rel, rule, f"{args[0]}: warning: {w}") for w in warnings]
    return res


def _mesh(c: Case, report: Report) -> dict[str, str] | None:
    """Stage 3a: blockMesh (when the case has no mesh), checkMesh; the mesh's patches, None if none."""
    rel = "CFD/system/blockMeshDict"
    if not (c.dir / "CFD/constant/polyMesh/points").exists():
        if not (c.dir / rel).exists():
            report.problems.append(Problem(rel, "mesh", "missing, and the case has no constant/polyMesh"))
            return None
        n = len(report.problems)
        _tool(c, report, rel, "blockMesh", "blockMesh")
        if len(report.problems) > n or not (c.dir / "CFD/constant/polyMesh/points").exists():
            return None
    res = _tool(c, report, "CFD/constant/polyMesh", "checkMesh", "checkMesh")
    if res.failure():
        return None
    if "Mesh OK." not in res.stdout:
        failed = [ln.strip() for ln in res.stdout.splitlines() if ln.strip().startswith("***")]
        summary = next((ln.strip() for ln in res.stdout.splitlines() if "Failed" in ln and "mesh check" in ln), "")
        report.problems.append(Problem("CFD/constant/polyMesh", "checkMesh",
                                       f"no 'Mesh OK.': {summary} {' '.join(failed)}".strip()))
    m = _BBOX.search(res.stdout)
    if m:
        c.bbox = np.array([[float(x) for x in m.group(1).split()], [float(x) for x in m.group(2).split()]]).T
    report.passed.append("blockMesh + checkMesh: Mesh OK." if "Mesh OK." in res.stdout else "checkMesh ran")
    return _patches(c)


def _openfoam(c: Case, report: Report) -> None:
    """Stage 3b: foamToVTK reads every field against the mesh; decomposePar; pisoFoam -dry-run."""
    n = len(report.problems)
    _tool(c, report, "CFD/0", "foamToVTK (reads every field)", "foamToVTK", "-time", "0")
    nsub = c.number(DP, "numberOfSubdomains")
    if nsub is not None and nsub > 1:
        _tool(c, report, DP, "decomposePar", "decomposePar", "-force")
    _tool(c, report, "CFD", "pisoFoam -dry-run", "pisoFoam", "-dry-run")
    if len(report.problems) == n:
        report.passed.append("foamToVTK, " + ("decomposePar, " if nsub and nsub > 1 else "") + "pisoFoam -dry-run: ok")


def _dem_run(c: Case, report: Report) -> None:
    """Stage 4: the deck standalone, from CFD/, then the DEM box and the placed bed against the mesh."""
    deck_path = c.dir / c.deck_rel
    text = deck_path.read_text(errors="replace")
    styles = tools.liggghts_styles()
    if "couple/cfd" not in styles:
        text = "\n".join(ln for ln in text.splitlines() if not re.match(r"\s*fix\s+\S+\s+\S+\s+couple/cfd", ln))
        report.notes.append(f"{c.deck_rel}: this LIGGGHTS has no couple/cfd: its fixes were left out of the run")
    nsub = int(c.number(DP, "numberOfSubdomains") or 1)
    ranks = nsub
    if nsub > MAX_LOCAL_RANKS:
        text = re.sub(r"^(\s*processors\s+).*$", r"\1* * *", text, flags=re.M)
        ranks = 1
        report.notes.append(f"{c.deck_rel}: run on 1 rank here (processors * * *), not {nsub}")
    text += ("\n# granuflow check-case: the box and the placed particles\n"
             f'print "{_BOX_MARK} $(xlo) $(xhi) $(ylo) $(yhi) $(zlo) $(zhi)"\n'
             "write_dump all custom ../granuflow-check.atoms id x y z radius\n")
    deck_path.write_text(text)
    (c.dir / "DEM/post").mkdir(parents=True, exist_ok=True)  # the case's Allrun creates it
    cmd = ["liggghts", "-in", os.path.relpath(deck_path, c.dir / "CFD")]  # from CFD/, as CFDEM runs it
    if ranks > 1:
        cmd = ["mpirun", "--bind-to", "none", "--oversubscribe", "-np", str(ranks), *cmd]
    else:
        cmd = [*launch.single_rank_prefix(), *cmd]  # inside a SLURM job step: a step of its own
    res = tools.run(*cmd, cwd=c.dir / "CFD", timeout=600)
    out = res.stdout + "\n" + res.stderr
    errors = [ln.strip() for ln in out.splitlines() if ln.strip().startswith("ERROR")]
    if res.returncode != 0 or errors:
        msg = errors[0] if errors else tools.last_lines(out)
        report.problems.append(Problem(c.deck_rel, "LIGGGHTS run (standalone)", f"exit {res.returncode}: {msg}"))
        return
    report.passed.append(f"{c.deck_rel}: runs standalone in LIGGGHTS ({ranks} rank(s), zero production steps)")
    _dem_geometry(c, report, out)


def _dem_geometry(c: Case, report: Report, out: str) -> None:
    """Rules 3 and 12: the DEM box encloses the mesh (a periodic axis spans it exactly), the placed
    particles lie inside the mesh (outside every CFD cell they get no fluid force)."""
    bbox = c.bbox
    line = next((ln for ln in out.splitlines() if ln.startswith(_BOX_MARK)), None)
    if bbox is None or line is None:
        return
    box = np.array([float(x) for x in line.split()[2:8]]).reshape(3, 2)
    size = float(np.max(bbox[:, 1] - bbox[:, 0]))
    tol = 1e-9 * size
    periodic = [b == "p" for b in (c.deck.boundary() or ("f", "f", "f"))]
    for k, axis in enumerate("xyz"):
        lo, hi = box[k]
        mlo, mhi = bbox[k]
        if lo > mlo + tol or hi < mhi - tol:
            report.problems.append(Problem(c.deck_rel, "DEM box", f"{axis} [{lo:g}, {hi:g}] does not enclose the mesh "
                                           f"{axis} [{mlo:g}, {mhi:g}]"))
        elif periodic[k] and (abs(lo - mlo) > tol or abs(hi - mhi) > tol):
            report.problems.append(Problem(c.deck_rel, "DEM box", f"periodic {axis} [{lo:g}, {hi:g}] differs from "
                                           f"the mesh {axis} [{mlo:g}, {mhi:g}]"))
    atoms = c.dir / "granuflow-check.atoms"
    if not atoms.exists():
        return
    rows = _dump_rows(atoms)
    if rows.size == 0:
        report.notes.append(f"{c.deck_rel}: no particles at the end of the deck (inserted later?)")
        return
    x = rows[:, 1:4]
    outside = np.any((x < bbox[:, 0] - tol) | (x > bbox[:, 1] + tol), axis=1)
    if outside.any():
        i = int(np.argmax(outside))
        report.problems.append(Problem(c.deck_rel, "placed bed", f"{int(outside.sum())} of {len(x)} particles lie "
                                       f"outside the mesh (e.g. id {int(rows[i, 0])} at ({', '.join(f'{v:g}' for v in x[i])}));"
                                       " they would get no fluid force"))
    else:
        report.passed.append(f"DEM box encloses the mesh; all {len(x)} placed particles inside it")


def _dump_rows(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS")) + 1
    body = [ln.split() for ln in lines[start:] if ln.strip()]
    return np.array(body, float) if body else np.zeros((0, 5))
