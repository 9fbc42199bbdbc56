"""Granule sizes and the cumulative granule size distribution (GSD), with distances between GSDs.

Size definitions (all include the particles' radii):
- Periodic axes are unwrapped per granule by cutting its projection on that axis at
  the largest gap between particle centres (the wrap-around gap included). That is
  exact for every granule that does not wrap round the whole period; a granule
  whose largest gap is below 2.2 r_max is flagged ``spans_period`` (its extent is
  then a lower bound).
- Principal extents e1 >= e2 >= e3: the granule's extent along the principal axes of
  its particle centres (volume-weighted covariance), from min(p - r) to max(p + r).
- **Sieve-equivalent size** s = e2: the smallest square aperture the granule's
  principal bounding box passes with its longest axis normal to the mesh.
  A single sphere gives its diameter.
- **Volume-equivalent diameter** d_v = (6 V / pi)^(1/3), V = sum of particle volumes.

A GSD is the mass fraction of granules with size <= s (non-decreasing, ending at 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granuflow.errors import GranuflowError
from granuflow.state import ParticleState

#: Relative tolerance of "size <= aperture" (a 0.5 mm fine passes the 0.5 mm sieve).
SIZE_RTOL = 1e-9
GSD_COLUMNS = ("method", "param", "size_mm", "s_over_df", "cum_mass_fraction")


def seed_mask(state: ParticleState, seed_type: int | None = None) -> np.ndarray:
    """Seeds: atoms of ``seed_type`` or, by default, of the larger size class of a bidisperse bed
    (radius above the geometric mean of the smallest and largest)."""
    if seed_type is not None:
        return state.type == seed_type
    if not len(state):
        return np.zeros(0, bool)
    rmin, rmax = state.radius.min(), state.radius.max()
    return state.radius > np.sqrt(rmin * rmax) if rmax > 1.5 * rmin else np.zeros(len(state), bool)


def _group_starts(sorted_labels: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.r_[True, sorted_labels[1:] != sorted_labels[:-1]])


def unwrap_periodic(x, labels, box, radius):
    """Positions unwrapped per granule along periodic axes (largest-gap cut) and the
    per-granule flag of wrapping round a whole period."""
    x = np.array(x, float, copy=True)
    labels = np.asarray(labels)
    n_gran = int(labels.max(initial=-1)) + 1
    spans = np.zeros(n_gran, bool)
    axes = np.flatnonzero(box.periodic_mask)
    if not len(axes) or not len(labels):
        return x, spans
    # singlets are only folded into the box; the cut search runs on granules of 2 or more
    count = np.bincount(labels, minlength=n_gran)
    multi = count[labels] > 1
    rows = np.flatnonzero(multi)
    single = np.flatnonzero(~multi)
    lab = labels[rows]
    by_label = stable_label_order(lab)
    ls = lab[by_label]
    starts = _group_starts(ls) if len(ls) else np.zeros(0, np.int64)
    sizes = np.diff(np.r_[starts, len(ls)])
    rmax_multi = np.maximum.reduceat(radius[rows][by_label], starts) if len(ls) else np.zeros(0)
    grouped = rows[by_label]  # rows of the multi-particle granules, granule by granule
    for axis in axes:
        period = box.length[axis]
        c = box.lo[axis] + np.mod(x[:, axis] - box.lo[axis], period)
        col = c.copy()
        if len(single):
            cs1 = c[single]
            spans[labels[single]] |= (cs1 + period - cs1) < 2.2 * radius[single]
        if len(rows):
            # A granule whose wrap-around gap (min + period - max) exceeds its extent max - min
            # (which bounds every inner gap, also after rounding) is cut there: nothing moves and
            # no sort is needed. Only the others (granules across a face) are sorted.
            cg = c[grouped]
            mn, mx = np.minimum.reduceat(cg, starts), np.maximum.reduceat(cg, starts)
            wrap_gap = mn + period - mx
            easy = wrap_gap > mx - mn
            spans[ls[starts[easy]]] |= wrap_gap[easy] < 2.2 * rmax_multi[easy]
            if not easy.all():
                hard = np.flatnonzero(~easy)
                sel = np.repeat(~easy, sizes)
                _unwrap_cut(col, spans, grouped[sel], ls[sel], cg[sel], sizes[hard], rmax_multi[hard],
                            box.lo[axis], period)
        x[:, axis] = col
    return x, spans


def _unwrap_cut(col, spans, rows, lab, cr, sizes, rmax, lo, period):
    """The largest-gap cut of granules (rows grouped by granule, ``lab`` non-decreasing,
    coordinates ``cr``): writes the unwrapped coordinates into col[rows] and ORs the
    spanning flag into spans."""
    starts = np.r_[0, np.cumsum(sizes)[:-1]]
    last = starts + sizes - 1
    # order by (granule, coordinate): the order among equal coordinates does not change
    # any gap. One quicksort on granule * 2 + coordinate fraction (the labels stay in
    # order, so lab is also the sorted label sequence); where rounding could not tell two
    # coordinates of a granule apart, the exact two-pass sort takes over.
    order = np.argsort(lab * 2.0 + (cr - lo) / period)
    cs = cr[order]
    if not np.all((cs[1:] >= cs[:-1]) | (lab[1:] != lab[:-1])):
        oc = np.argsort(cr)
        order = oc[np.argsort(lab[oc], kind="stable")]
        cs = cr[order]
    gap = np.empty(len(cs))
    gap[:-1] = cs[1:] - cs[:-1]
    gap[last] = cs[starts] + period - cs[last]  # the wrap-around gap sits on each group's last element
    biggest = np.maximum.reduceat(gap, starts)
    # the first position of each group's biggest gap; the group's rows up to it move by a period
    hits = np.flatnonzero(gap == np.repeat(biggest, sizes))
    cut = hits[np.searchsorted(hits, starts)]
    moved = cut != last
    step = np.zeros(len(cs) + 1, np.int8)
    step[starts[moved]] = 1
    step[cut[moved] + 1] -= 1
    shift = np.cumsum(step[:-1], dtype=np.int8).view(bool)
    col[rows[order]] = cs + period * shift
    spans[lab[starts]] |= biggest < 2.2 * rmax


def stable_label_order(labels: np.ndarray) -> np.ndarray:
    """np.argsort(labels, kind="stable") for labels in [0, 2^31): one quicksort of
    label * 2^32 + row (unique keys, so the same order), ~5x faster than the stable sort."""
    labels = np.asarray(labels)
    n = len(labels)
    if n == 0 or n >= 2**32 or labels.dtype.kind not in "iu" or labels.min() < 0 or labels.max() >= 2**31:
        return np.argsort(labels, kind="stable")
    key = np.left_shift(labels.astype(np.int64), 32)
    key |= np.arange(n, dtype=np.int64)
    key.sort()
    key &= 0xFFFFFFFF
    return key.astype(np.intp, copy=False)


@dataclass
class GranuleTable:
    """Per-granule properties (SI, sizes also in mm); index = granule id."""

    n_particles: np.ndarray
    n_seeds: np.ndarray
    mass: np.ndarray
    liquid_volume: np.ndarray
    extents: np.ndarray  # (G, 3) principal extents e1 >= e2 >= e3 [m]
    size: np.ndarray  # sieve-equivalent size e2 [m]
    volume_diameter: np.ndarray  # [m]
    spans_period: np.ndarray

    def __len__(self) -> int:
        return len(self.mass)

    def columns(self) -> dict[str, np.ndarray]:
        """granules.csv: the design's columns first, then extras."""
        return {
            "granule": np.arange(len(self)), "n_particles": self.n_particles, "n_seeds": self.n_seeds,
            "mass": self.mass, "size_mm": self.size * 1e3, "volume_diameter_mm": self.volume_diameter * 1e3,
            "liquid_volume": self.liquid_volume, "e1_mm": self.extents[:, 0] * 1e3,
            "e2_mm": self.extents[:, 1] * 1e3, "e3_mm": self.extents[:, 2] * 1e3,
            "spans_period": self.spans_period.astype(int)}


def granule_table(state: ParticleState, labels: np.ndarray, seeds: np.ndarray | None = None) -> GranuleTable:
    """Mass, counts, liquid, principal extents and sizes of every granule (labels 0..G-1)."""
    labels = np.asarray(labels, np.int64)
    g = int(labels.max(initial=-1)) + 1
    seeds = seed_mask(state) if seeds is None else seeds
    vol = state.volume()
    x, spans = unwrap_periodic(state.x, labels, state.box, state.radius)
    count = np.bincount(labels, minlength=g)
    vsum = np.bincount(labels, vol, minlength=g)
    centre = np.column_stack([np.bincount(labels, vol * x[:, a], minlength=g) for a in range(3)]) / vsum[:, None]
    d = x - centre[labels]
    cov = np.empty((g, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            cov[:, a, b] = cov[:, b, a] = np.bincount(labels, vol * d[:, a] * d[:, b], minlength=g) / vsum
    _, axes = np.linalg.eigh(cov)  # columns are principal axes
    order = stable_label_order(labels)
    ls = labels[order]
    starts = _group_starts(ls)
    # projections row by row, taken in granule order (the axes gather then runs in sequence)
    proj = np.einsum("ni,nij->nj", d[order], axes[ls])
    r = state.radius[order, None]
    lo = np.minimum.reduceat(proj - r, starts, axis=0)
    hi = np.maximum.reduceat(proj + r, starts, axis=0)
    extents = -np.sort(-(hi - lo), axis=1)
    return GranuleTable(
        n_particles=count, n_seeds=np.bincount(labels, seeds.astype(float), minlength=g).astype(int),
        mass=np.bincount(labels, state.mass, minlength=g),
        liquid_volume=np.bincount(labels, vol * state.liquid, minlength=g),
        extents=extents, size=extents[:, 1], volume_diameter=np.cbrt(6.0 * vsum / np.pi), spans_period=spans)


# ---------------------------------------------------------------- distributions
@dataclass
class GSD:
    """A cumulative distribution: mass fraction of granules with size <= size_mm."""

    size_mm: np.ndarray
    cum_mass_fraction: np.ndarray

    def at(self, size_mm) -> np.ndarray:
        """F(s) of the right-continuous step function."""
        k = np.searchsorted(self.size_mm, np.asarray(size_mm) * (1 + SIZE_RTOL), side="right") - 1
        return np.where(k >= 0, self.cum_mass_fraction[np.clip(k, 0, None)], 0.0)

    def quantile(self, q: float) -> float:
        """Smallest size with F >= q (mm)."""
        k = np.searchsorted(self.cum_mass_fraction, q - 1e-12, side="left")
        return float(self.size_mm[min(k, len(self.size_mm) - 1)])

    def quantiles(self) -> dict[str, float]:
        """d10, d50, d90 [mm]; inf where a quantile falls in a censored class (above the top sieve)."""
        return {"d10_mm": self.quantile(0.1), "d50_mm": self.quantile(0.5), "d90_mm": self.quantile(0.9)}

    @property
    def censored_above_mm(self) -> float:
        """The size above which the mass is only known to be larger (a sieve's top aperture), or nan."""
        finite = self.size_mm[np.isfinite(self.size_mm)]
        return float(finite[-1]) if len(finite) < len(self.size_mm) and len(finite) else float("nan")

    def on_sieves(self, sieves) -> "GSD":
        """F at each aperture of a sieve series (mm, ascending, 0 = pan: a run's manifest holds it);
        a last point at the largest granule if it is above the top sieve, so that the table ends at 1."""
        sieves = np.asarray(sieves, float)
        cum = self.at(sieves)
        if self.size_mm[-1] > sieves[-1] * (1 + SIZE_RTOL):
            sieves, cum = np.r_[sieves, self.size_mm[-1]], np.r_[cum, 1.0]
        return GSD(sieves, cum)


def continuous_gsd(size_mm: np.ndarray, mass: np.ndarray) -> GSD:
    """One point per distinct granule size."""
    if len(size_mm) == 0 or np.sum(mass) <= 0:
        raise GranuflowError("cannot make a GSD of no mass")
    sizes, inverse = np.unique(np.asarray(size_mm, float), return_inverse=True)
    cum = np.cumsum(np.bincount(inverse, mass)) / np.sum(mass)
    cum[-1] = 1.0  # exact end despite rounding
    return GSD(sizes, cum)


def sieve_gsd(size_mm: np.ndarray, mass: np.ndarray, sieves) -> GSD:
    """The continuous GSD of (size, mass) on the sieve series (see GSD.on_sieves)."""
    return continuous_gsd(size_mm, mass).on_sieves(sieves)


def gsd_rows(gsd: GSD, method: str, param: str, fine_diameter_mm: float) -> dict[str, np.ndarray]:
    """gsd.csv columns (the design's contract)."""
    n = len(gsd.size_mm)
    return {"method": np.full(n, method), "param": np.full(n, param), "size_mm": gsd.size_mm,
            "s_over_df": gsd.size_mm / fine_diameter_mm, "cum_mass_fraction": gsd.cum_mass_fraction}


def write_gsd(path, gsd: GSD, method: str, param: str, fine_diameter_mm: float, record: dict) -> Path:
    """gsd.csv and its record (gsd.json beside it): method, param, d_f and where the GSD came from
    (run, point, frame, sieve series, ...). The report reads the record, never the path."""
    from granuflow.io.tables import write_csv, write_json

    path = write_csv(path, gsd_rows(gsd, method, param, fine_diameter_mm))
    write_json(Path(path).with_suffix(".json"), {"method": method, "param": param,
                                                  "fine_diameter_mm": fine_diameter_mm, **record})
    return path


def read_gsd_csv(path, method: str | None = None, param: str | None = None) -> tuple[str, GSD, float]:
    """(label, GSD, d_f in mm) of the one GSD in a gsd.csv (pick one with method/param if it holds several).
    GranuflowError naming the file (and line or column) if it is not a gsd.csv, has no rows, holds a
    value that is not a number, or its GSD is not a distribution: sizes and cum_mass_fraction
    ascending, ending at 1 (a file cut at a line end)."""
    from granuflow.io.tables import read_csv

    def is_number(text: str) -> bool:
        try:
            float(text)
            return True
        except ValueError:
            return False

    t = read_csv(path)
    missing = [c for c in GSD_COLUMNS if c not in t]
    if missing:
        raise GranuflowError(f"{path}: not a gsd.csv: no column {', '.join(missing)} (columns: {', '.join(t)})")
    n = len(t["method"])
    if not n:
        raise GranuflowError(f"{path}: no rows; a gsd.csv holds one row per size")
    for c in GSD_COLUMNS[2:]:
        col = t[c]
        if col.dtype.kind != "f":  # read_csv keeps a column with any non-number as text
            k = next(k for k, v in enumerate(col) if not is_number(v))
            raise GranuflowError(f"{path}, line {k + 2}, column {c}: '{col[k]}' is not a number")
        # sizes >= 0, inf allowed (a censored class above the top sieve); fractions in [0, 1]
        bad = np.isnan(col) | (col < 0) | ((col > 1 + 1e-9) if c == "cum_mass_fraction" else False)
        if bad.any():
            k = int(np.argmax(bad))
            allowed = "a fraction in [0, 1]" if c == "cum_mass_fraction" else "a size >= 0 (inf: above the top sieve)"
            raise GranuflowError(f"{path}, line {k + 2}, column {c}: {col[k]:g} is not {allowed}")
    sel = np.ones(n, bool)
    if method:
        sel &= t["method"] == method
    if param:
        sel &= t["param"] == param
    groups = sorted(set(zip(t["method"][sel], t["param"][sel])))
    if len(groups) != 1:
        raise GranuflowError(f"{path}: holds {len(groups)} GSDs {groups}; choose one with --method/--param")
    label = f"{groups[0][0]} {groups[0][1]}"
    line = np.flatnonzero(sel) + 2  # line of each selected row (line 1 is the header)
    size, s_df, cum = t["size_mm"][sel], t["s_over_df"][sel], t["cum_mass_fraction"][sel]
    # a distribution, or the step functions, quantiles and distances are silently wrong
    for values, name, unit in ((size, "sizes", " mm"), (cum, "cum_mass_fraction", "")):
        down = np.flatnonzero(np.diff(values) < 0)
        if len(down):
            k = int(down[0]) + 1
            raise GranuflowError(f"{path}: {label}: {name} {'are' if name == 'sizes' else 'is'} not ascending at "
                                 f"line {line[k]} ({values[k]:g}{unit} after {values[k - 1]:g}{unit})")
    if abs(cum[-1] - 1.0) > 1e-6:
        raise GranuflowError(f"{path}: {label}: cum_mass_fraction ends at {cum[-1]:g}, not 1 (line {line[-1]}); "
                             "is the file truncated?")
    pos = (size > 0) & np.isfinite(size)
    if not pos.any():
        raise GranuflowError(f"{path}: no positive sizes")
    return label, GSD(size, cum), float(size[pos][0] / s_df[pos][0])


# ---------------------------------------------------------------- comparison
def distances(a: GSD, b: GSD, grid=None) -> dict[str, float]:
    """Kolmogorov-Smirnov sup|Fa - Fb| and Wasserstein-1 on ln(size): integral |Fa - Fb| d ln s.

    Both CDFs are steps; they are compared at the union of their sizes, or only at ``grid``
    (a sieve series: then nothing above its top aperture counts, where a sieve only knows
    that the mass is larger). Sizes <= 0 (the pan) are left out of the log axis."""
    grid = _common_grid(a, b, grid)
    diff = np.abs(a.at(grid) - b.at(grid))
    w1 = float(np.sum(diff[:-1] * np.diff(np.log(grid)))) if len(grid) > 1 else 0.0
    return {"ks": float(diff.max(initial=0.0)), "w1_log": w1}


def shift_log(a: GSD, b: GSD, grid=None) -> float:
    """Signed shift from ``a`` to ``b`` on ln(size): integral (Fa - Fb) d ln s on the grid of
    ``distances``; > 0 when b lies to the right of a (coarser). Equals W1 when the curves do not cross."""
    grid = _common_grid(a, b, grid)
    diff = a.at(grid) - b.at(grid)
    return float(np.sum(diff[:-1] * np.diff(np.log(grid)))) if len(grid) > 1 else 0.0


def _common_grid(a: GSD, b: GSD, grid=None) -> np.ndarray:
    grid = np.union1d(a.size_mm, b.size_mm) if grid is None else np.unique(np.asarray(grid, float))
    grid = grid[(grid > 0) & np.isfinite(grid)]
    # above a censoring size (a sieve's top aperture) one GSD only knows "larger": not compared there
    cap = np.nanmin([a.censored_above_mm, b.censored_above_mm, np.inf])
    return grid[grid <= cap]
