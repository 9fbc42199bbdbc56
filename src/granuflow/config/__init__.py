"""Load a study config, validate it once (schema, then physics), and derive what scenes need.

Validation happens here and nowhere else: everything downstream trusts a `Study`.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import jsonschema
import yaml
from scipy.optimize import brentq

from granuflow import physics
from granuflow.geometry.drum import LIFTER_KEYS, tip_radius
from granuflow.errors import ConfigError
from granuflow.resources import schema_path


# ---------------------------------------------------------------- YAML
class _Loader(yaml.SafeLoader):
    """SafeLoader that reads 5.7e6 and 1e-5 as floats (YAML 1.1 wants 5.7e+6); read_yaml also
    refuses a key given twice in one mapping (YAML lets the last win, silently)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
    |[-+]?\.[0-9_]+(?:[eE][-+][0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def read_yaml(text: str, source: str = "<string>"):
    """The YAML document in ``text``; ConfigError naming ``source``, both lines and the key path if a
    mapping holds a key twice (merge keys ``<<`` may be overridden, as YAML means them to be)."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _refuse_duplicate_keys(node, source)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _refuse_duplicate_keys(root: yaml.Node, source: str) -> None:
    """Walk the composed document in order (explicit stack: no recursion limit; aliases once)."""
    stack, seen_nodes = [(root, ())], set()
    while stack:
        node, path = stack.pop()
        if id(node) in seen_nodes:
            continue
        seen_nodes.add(id(node))
        children = []
        if isinstance(node, yaml.MappingNode):
            lines: dict = {}
            for key, value in node.value:
                if key.tag == "tag:yaml.org,2002:merge":
                    continue
                if not isinstance(key, yaml.ScalarNode):  # a complex key: the constructor refuses it
                    children.append((value, path + ("?",)))
                    continue
                name = key.value
                ident = (key.tag, name)
                if ident in lines:
                    raise ConfigError(f"{source}: {_key(path + (name,))} is given twice, at lines {lines[ident]} "
                                      f"and {key.start_mark.line + 1}; keep one (YAML would silently use the last)")
                lines[ident] = key.start_mark.line + 1
                children.append((value, path + (name,)))
        elif isinstance(node, yaml.SequenceNode):
            children = [(item, path + (k,)) for k, item in enumerate(node.value)]
        stack.extend(reversed(children))


# ---------------------------------------------------------------- schema
@functools.lru_cache(maxsize=1)
def load_schema() -> dict:
    """The config schema (read once; callers must not modify it)."""
    return read_yaml(schema_path().read_text())


def _resolve(schema: dict, node: dict) -> dict:
    ref = node.get("$ref")
    if ref:
        target = schema
        for part in ref.lstrip("#/").split("/"):
            target = target[part]
        return target
    return node


def _fill_defaults(schema: dict, node: dict, data: dict) -> None:
    """Insert schema defaults for missing keys, recursively (objects only)."""
    node = _resolve(schema, node)
    for key, sub in node.get("properties", {}).items():
        sub = _resolve(schema, sub)
        if key not in data and "default" in sub:
            data[key] = copy.deepcopy(sub["default"])
        if isinstance(data.get(key), dict) and sub.get("type") == "object":
            _fill_defaults(schema, sub, data[key])


def _key(path) -> str:
    parts = [str(p) if not isinstance(p, int) else f"[{p}]" for p in path]
    return ".".join(parts).replace(".[", "[") or "(top level)"


def _unit(schema_node: dict) -> str:
    unit = schema_node.get("unit", "")
    return f" {unit}" if unit and unit != "-" else ""


def _prefix(path) -> str:
    """The dotted key of ``path`` followed by a dot ("" at the top level), to name a key inside it."""
    where = _key(path)
    return "" if where == "(top level)" else where + "."


def _describe(error: jsonschema.ValidationError) -> str:
    """One line: key, bad value, what is allowed."""
    node = error.schema if isinstance(error.schema, dict) else {}
    unit = _unit(node)
    kw, val = error.validator, error.validator_value
    if kw == "additionalProperties":
        allowed = sorted(node.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        return f"{_prefix(error.absolute_path)}{extra[0]}: unknown key; allowed keys here: {', '.join(allowed)}"
    if kw == "required":
        missing = error.message.split("'")[1]
        return f"{_prefix(error.absolute_path)}{missing}: required key is missing"
    key = _key(error.absolute_path)
    shown = json.dumps(error.instance) if not isinstance(error.instance, (dict, list)) else type(error.instance).__name__
    templates = {
        "minimum": ">= {v}{u}",
        "maximum": "<= {v}{u}",
        "exclusiveMinimum": "> {v}{u}",
        "exclusiveMaximum": "< {v}{u}",
        "type": "a value of type {v}",
        "minItems": "at least {v} item(s)",
        "uniqueItems": "no repeated values",
    }
    if "allowed" in node:
        allowed = node["allowed"].replace("\\|", "|")
    elif kw == "enum":
        allowed = "one of " + ", ".join(map(str, val))
    elif kw in templates:
        allowed = templates[kw].format(v=val, u=unit)
    else:
        allowed = error.message
    return f"{key} = {shown}{unit}: not allowed; allowed: {allowed}"


def validate(data: dict, source: str = "config") -> dict:
    """Schema-validate a raw config dict, fill defaults; raise ConfigError listing every problem."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a YAML mapping of keys, got {type(data).__name__}")
    schema = load_schema()
    data = copy.deepcopy(data)
    _fill_defaults(schema, schema, data)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: (list(map(str, e.absolute_path)), e.validator))
    if errors:
        raise ConfigError("\n".join(f"{source}: {_describe(e)}" for e in errors))
    return data


def _section(name: str) -> tuple[dict, dict]:
    schema = load_schema()
    return schema, _resolve(schema, schema["properties"][name])


def section_defaults(name: str) -> dict:
    """The schema's default of every key of section ``name`` that has one."""
    schema, node = _section(name)
    return {k: copy.deepcopy(_resolve(schema, v)["default"]) for k, v in node["properties"].items()
            if "default" in _resolve(schema, v)}


@functools.lru_cache(maxsize=None)
def _optional(section: str) -> frozenset[str]:
    """The keys of a schema section that may be left out (no default, not required)."""
    schema, node = _section(section)
    return frozenset(k for k, v in node.get("properties", {}).items()
                     if k not in node.get("required", ()) and "default" not in _resolve(schema, v))


def check_section(name: str, values: dict, source: str = "config") -> None:
    """Validate ``values`` as the complete section ``name`` (same bounds and messages as a config)."""
    schema, node = _section(name)
    wrapper = {"type": "object", "properties": {name: node}, "$defs": schema.get("$defs", {})}
    validator = jsonschema.Draft202012Validator(wrapper)
    errors = sorted(validator.iter_errors({name: values}), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        raise ConfigError("\n".join(f"{source}: {_describe(e)}" for e in errors))


def sieve_series_mm(apertures=None) -> tuple[float, ...]:
    """Sieve apertures [m] (default: the schema's, the study's series) as the series every GSD is
    binned on: ascending, pan (0) first, in mm as the study labels them (3 significant digits:
    1.41, 2.83, 5.66)."""
    apertures = section_defaults("sieve")["apertures"] if apertures is None else apertures
    return (0.0,) + tuple(sorted(float(f"{a * 1e3:.3g}") for a in apertures))


def config_hash(values: dict) -> str:
    """16 hex digits of the SHA-256 of the canonical JSON of ``values``: equal content, equal hash."""
    canon = json.dumps(values, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


# ---------------------------------------------------------------- derived quantities
def segment_height(radius: float, area: float) -> float:
    """Height h of the circular segment of `radius` with the given area (bottom of the drum)."""
    def seg(h):
        return radius**2 * math.acos((radius - h) / radius) - (radius - h) * math.sqrt(2 * radius * h - h * h) - area
    return brentq(seg, 0.0, 2.0 * radius)


@dataclass(frozen=True)
class BedCounts:
    fines: int
    seeds: int


class Study:
    """A validated config plus the quantities every scene derives from it."""

    def __init__(self, cfg: dict, path: str | Path | None = None):
        self.cfg = cfg
        self.path = Path(path) if path else None

    # -------- identity
    @cached_property
    def hash(self) -> str:
        return config_hash(self.cfg)

    def present(self, keys) -> tuple[str, ...]:
        """``keys`` without the optional ones (no default) this config leaves out: what ``restrict``
        copies, and what a manifest records, so that a new optional key leaves old decks the same."""
        def given(key):
            section, _, sub = key.partition(".")
            return not sub or sub in self.cfg[section] or sub not in _optional(section)
        return tuple(k for k in keys if given(k))

    def restrict(self, keys) -> "Study":
        """This study with only ``keys`` (sections or ``section.key``): what a scene may read. Reading
        anything else is a KeyError, so a scene's declared keys are all that can change its deck."""
        part: dict = {}
        for key in self.present(keys):
            section, _, sub = key.partition(".")
            if sub:
                part.setdefault(section, {})[sub] = copy.deepcopy(self.cfg[section][sub])
            else:
                part[section] = copy.deepcopy(self.cfg[section])
        return Study(part, self.path)

    # -------- what the analyses inherit
    @cached_property
    def bridge_model(self):
        from granuflow.physics.bridge import BridgeModel

        return BridgeModel.from_config(self.cfg["liquid"])

    def sieve_series_mm(self) -> tuple[float, ...]:
        return sieve_series_mm(self.cfg["sieve"]["apertures"])

    def __getitem__(self, key):
        return self.cfg[key]

    # -------- geometry and bed
    @property
    def radius(self) -> float:
        return self.cfg["drum"]["diameter"] / 2.0

    @property
    def drum_volume(self) -> float:
        return math.pi * self.radius**2 * self.cfg["drum"]["thickness"]

    def species(self, name: str) -> dict:
        return self.cfg["particles"][name]

    def counts(self, fill: float) -> BedCounts:
        """Particle numbers for fill level `fill` (bulk packing and seed mass share are assumptions)."""
        p = self.cfg["particles"]
        solid = fill * self.drum_volume * p["bulk_packing_fraction"]
        w = p["seed_mass_fraction"]
        rho_s, rho_f = p["seeds"]["density"], p["fines"]["density"]
        mass = solid / (w / rho_s + (1 - w) / rho_f)
        v_s = physics.particle_volume(p["seeds"]["diameter"] / 2)
        v_f = physics.particle_volume(p["fines"]["diameter"] / 2)
        return BedCounts(fines=int((1 - w) * mass / (rho_f * v_f) + 0.5),
                         seeds=int(w * mass / (rho_s * v_s) + 0.5))

    def insertion_top(self, fill: float) -> float:
        """y of the top of the loose insertion region (drum centre at the origin)."""
        c = self.counts(fill)
        p = self.cfg["particles"]
        solid = (c.fines * physics.particle_volume(p["fines"]["diameter"] / 2)
                 + c.seeds * physics.particle_volume(p["seeds"]["diameter"] / 2))
        area = solid / (self.cfg["simulation"]["insertion_packing"] * self.cfg["drum"]["thickness"])
        return segment_height(self.insertion_radius, area) - self.insertion_radius

    @property
    def insertion_radius(self) -> float:
        """The fill inserts inside the lifters' tips (insert/pack checks particles, not the wall mesh)."""
        d = self.cfg["drum"]
        return tip_radius(self.radius, d.get("lifter_height", 0.0), d.get("lifter_width", 0.0))

    def insertion_area_fraction(self, fill: float) -> float:
        p = self.cfg["particles"]
        return (fill * p["bulk_packing_fraction"] / self.cfg["simulation"]["insertion_packing"])

    # -------- time
    def rayleigh_time(self) -> float:
        """Rayleigh time of the smallest particle, which bounds the timestep."""
        m = self.cfg["material"]
        return float(min(
            physics.rayleigh_time(self.species(s)["diameter"] / 2, self.species(s)["density"],
                                  m["youngs_modulus"], m["poisson_ratio"])
            for s in ("fines", "seeds")))

    def hertz_contact_time(self) -> float:
        """Hertz contact duration of two fines meeting at the drum wall's speed [s] (LIGGGHTS's
        check/timestep/gran compares the timestep with the same quantity at the speeds it sees)."""
        m, f = self.cfg["material"], self.species("fines")
        r = f["diameter"] / 2
        mass = f["density"] * physics.particle_volume(r)
        y_eff = physics.effective_youngs_modulus(m["youngs_modulus"], m["poisson_ratio"])
        return float(physics.hertz_contact_time(physics.effective_radius(r, r), mass / 2, y_eff,
                                                self.omega * self.radius))

    @property
    def omega(self) -> float:
        return 2 * math.pi * self.cfg["drum"]["rpm"] / 60.0

    def granulate_steps(self) -> int:
        period = 60.0 / self.cfg["drum"]["rpm"]
        return max(1, round(self.cfg["drum"]["revolutions"] * period / self.cfg["simulation"]["timestep"]))

    def settle_steps(self) -> int:
        return max(1, round(self.cfg["simulation"]["settle_time"] / self.cfg["simulation"]["timestep"]))

    # -------- sweep
    def points(self) -> list[tuple[float, float]]:
        s = self.cfg["sweep"]
        return [(f, L) for f in s["fill_levels"] for L in s["liquid_contents"]]

    # -------- checks beyond the schema
    def check_point(self, fill: float, liquid: float | None = None) -> None:
        """Raise ConfigError if (fill, liquid) cannot be simulated with this study."""
        problems = self._point_problems(fill, liquid)
        if problems:
            raise ConfigError("\n".join(problems))

    def _point_problems(self, fill: float, liquid: float | None, key: str = "fill") -> list[str]:
        out = []
        src = self._src()
        if not 0.005 <= fill <= 0.4:
            out.append(f"{src}{key} = {fill}: not allowed; allowed: 0.005 <= fill level <= 0.4")
            return out
        if liquid is not None and not 0 < liquid <= 1:
            out.append(f"{src}liquid = {liquid}: not allowed; allowed: 0 < liquid content <= 1 (volume fraction)")
        frac = self.insertion_area_fraction(fill)
        room = 0.9 * (self.insertion_radius / self.radius) ** 2  # lifters leave the circle inside their tips
        if frac > room:
            top = room * self.cfg["simulation"]["insertion_packing"] / self.cfg["particles"]["bulk_packing_fraction"]
            where = "the drum" if room == 0.9 else "the circle inside the lifters' tips (drum.lifter_height)"
            out.append(f"{src}{key} = {fill}: the loose bed to insert would fill {frac / room * 0.9:.0%} of {where}; "
                       f"allowed: fill level <= {top:.3g} with simulation.insertion_packing = "
                       f"{self.cfg['simulation']['insertion_packing']}")
            return out
        c = self.counts(fill)
        if c.seeds < 1 or c.fines < 1:
            out.append(f"{src}{key} = {fill}: gives {c.seeds} seeds and {c.fines} fines in this drum; "
                       "allowed: a fill level that gives at least one particle of each kind")
        return out

    def _lifter_problems(self) -> list[str]:
        drum, src = self.cfg["drum"], self._src()
        given = [k for k in LIFTER_KEYS if k in drum]
        if not given:
            return []
        if len(given) < 3:
            missing = [k for k in LIFTER_KEYS if k not in given]
            return [f"{src}drum.{given[0]} = {drum[given[0]]}: needs {', '.join('drum.' + k for k in missing)}; "
                    "allowed: all three of drum.lifters, drum.lifter_height, drum.lifter_width, or none"]
        out = []
        if drum.get("rotation") != "moving_mesh":
            out.append(f"{src}drum.rotation = {drum.get('rotation')}: not allowed with drum.lifters; allowed: moving_mesh "
                       "(a surface velocity turns a smooth wall, not bars)")
        r = drum["diameter"] / 2
        if drum["lifter_height"] > 0.25 * r:
            out.append(f"{src}drum.lifter_height = {drum['lifter_height']} m: not allowed; allowed: <= a quarter of "
                       f"the radius = {0.25 * r:g} m")
        room = 2 * r * math.sin(math.pi / drum["lifters"])  # chord between neighbouring bar centres
        if drum["lifter_width"] >= 0.5 * room:
            out.append(f"{src}drum.lifter_width = {drum['lifter_width']} m: {drum['lifters']} bars this wide would "
                       f"touch; allowed: < half the chord between bars = {0.5 * room:.4g} m")
        return out

    def _src(self) -> str:
        return f"{self.path}: " if self.path else ""

    def semantic_problems(self) -> list[str]:
        cfg, src = self.cfg, self._src()
        out = []
        sim, drum, p = cfg["simulation"], cfg["drum"], cfg["particles"]
        d_f, d_s = p["fines"]["diameter"], p["seeds"]["diameter"]
        if d_f >= d_s:
            out.append(f"{src}particles.fines.diameter = {d_f} m: not allowed; allowed: < particles.seeds.diameter = {d_s} m")
        t_r = self.rayleigh_time()
        dt, frac = sim["timestep"], sim["max_rayleigh_fraction"]
        if dt > frac * t_r:
            out.append(f"{src}simulation.timestep = {dt:g} s is {dt / t_r:.2f} of the smallest particle's "
                       f"Rayleigh time ({t_r:.3g} s); allowed: <= {frac} x T_R = {frac * t_r:.3g} s "
                       "(simulation.max_rayleigh_fraction)")
        d_max = max(d_f, d_s)
        if drum["diameter"] < 10 * d_max:
            out.append(f"{src}drum.diameter = {drum['diameter']} m: too small for {d_max} m particles; "
                       f"allowed: >= 10 particle diameters = {10 * d_max:g} m")
        reach = d_max * cfg["liquid"]["max_separation_ratio"] + sim["skin"]
        if drum["thickness"] < 2 * reach:
            out.append(f"{src}drum.thickness = {drum['thickness']} m: a particle would meet its own periodic image; "
                       f"allowed: >= 2 x (largest diameter x max_separation_ratio + skin) = {2 * reach:.4g} m")
        out += self._lifter_problems()
        if drum["chord_tolerance"] > 0.05 * drum["diameter"]:
            out.append(f"{src}drum.chord_tolerance = {drum['chord_tolerance']} m: not allowed; "
                       f"allowed: <= 5 % of drum.diameter = {0.05 * drum['diameter']:g} m")
        if not out:
            for i, f in enumerate(cfg["sweep"]["fill_levels"]):
                out += self._point_problems(f, None, key=f"sweep.fill_levels[{i}]")
        return out


def load(path: str | Path) -> Study:
    """Read, validate and derive a study; raise ConfigError naming key, value and allowed range."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config ({exc.strerror})") from None
    try:
        raw = read_yaml(text, source=str(path))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ConfigError(f"{path}: not valid YAML{where}: {getattr(exc, 'problem', exc)}") from None
    study = Study(validate(raw, source=str(path)), path)
    problems = study.semantic_problems()
    if problems:
        raise ConfigError("\n".join(problems))
    return study
