"""The liquid-bridge network of one frame: which pairs hold a bridge, and its forces.

Two sources of candidate pairs give the same edge set:
- ``pairs_from_dump``: the pairs LIGGGHTS lists in a ``compute pair/gran/local`` dump
  (every touching pair, and every non-touching pair that holds a bridge);
- ``pairs_from_state``: a KD-tree search on the atom state alone, one tree per size
  class (2-3x faster than one tree over all sizes, see the analysis notes), over the
  atoms plus the periodic images of those near a periodic face (open trees, ~1.6x faster
  than periodic ``boxsize`` trees, which remain for boxes shorter than 4x the reach).
Either way the bridge test and the forces are then recomputed from the state by
``granuflow.physics.bridge_forces`` (LIGGGHTS's own definitions), because the dump's
force is the total (contact + bridge) only.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from granuflow import physics
from granuflow.errors import ConfigError, DumpError
from granuflow.io.dump import Frame
from granuflow.physics.bridge import BridgeModel
from granuflow.state import ParticleState

log = logging.getLogger(__name__)

#: Pairs handled per call of the force kernel, to bound temporary memory (~0.4 GB at this size).
CHUNK = 400_000

#: The pair-dump columns the network needs: ids and LIGGGHTS's gap (pairs_from_dump), positions
#: (io.dump.check_pair_positions); edge weight ``pair`` adds the force (pair_dump_columns).
PAIR_DUMP_COLUMNS = ("id_i", "id_j", "x_i", "y_i", "z_i", "x_j", "y_j", "z_j", "delta")


def pair_dump_columns(weight: str = "bridge") -> tuple[str, ...]:
    """The pair-dump columns to read for a network weighted by ``weight`` (EDGE_WEIGHTS)."""
    return PAIR_DUMP_COLUMNS + (("fx", "fy", "fz") if weight == "pair" else ())


@dataclass
class BridgeNetwork:
    """One edge per active bridge; i < j are row indices into the state, forces are magnitudes [N]."""

    n_particles: int
    i: np.ndarray
    j: np.ndarray
    id_i: np.ndarray
    id_j: np.ndarray
    gap: np.ndarray
    f_cap: np.ndarray
    f_visc_n: np.ndarray
    f_visc_t: np.ndarray
    f_bridge: np.ndarray

    #: edges.csv columns, in order (the design's contract).
    COLUMNS = ("id_i", "id_j", "gap", "f_cap", "f_visc_n", "f_visc_t", "f_bridge")

    def __len__(self) -> int:
        return len(self.i)

    @property
    def weight(self) -> np.ndarray:
        """The study's edge weight |F_cap + F_visc|."""
        return self.f_bridge

    def table(self) -> dict[str, np.ndarray]:
        return {c: getattr(self, c) for c in self.COLUMNS}


# ---------------------------------------------------------------- candidate pairs
def canonical_pairs(i: np.ndarray, j: np.ndarray, *extra: np.ndarray):
    """Pairs as (min, max) rows, duplicates and self-pairs removed, sorted; ``extra`` per-pair
    arrays follow (first occurrence kept)."""
    a, b = np.minimum(i, j).astype(np.int64), np.maximum(i, j).astype(np.int64)
    n = int(b.max(initial=0)) + 1
    keep = a != b
    key = _pair_key(a, b, n)
    del a, b
    if not keep.all():
        key = key[keep]
    else:
        keep = None
    # sort + neighbour test: numpy 2's hash-based np.unique is ~8x slower here
    if not extra:
        key = np.sort(key)
        first = np.r_[True, key[1:] != key[:-1]] if len(key) else np.zeros(0, bool)
        return _split_key(key[first] if not first.all() else key, n)
    if len(key) < 2 or np.all(key[1:] > key[:-1]):  # already sorted, no duplicates (one pass)
        order = None
    else:
        order = np.argsort(key)  # quicksort, ~2x faster than stable: the same order without duplicates
        key = key[order]
        first = np.r_[True, key[1:] != key[:-1]]
        if not first.all():  # duplicates: the first occurrence is kept, which needs the stable order
            order = np.argsort(key := _pair_key_of(i, j, n, keep), kind="stable")
            key = key[order]
            first = np.r_[True, key[1:] != key[:-1]]
            return _split_key(key[first], n) + tuple(_rows(e, keep)[order][first] for e in extra)
    extra = tuple(_rows(e, keep) for e in extra)
    return _split_key(key, n) + (extra if order is None else tuple(e[order] for e in extra))


def _rows(values, keep) -> np.ndarray:
    values = np.asarray(values)
    return values if keep is None else values[keep]


def _pair_key_of(i, j, n, keep) -> np.ndarray:
    a, b = np.minimum(i, j).astype(np.int64), np.maximum(i, j).astype(np.int64)
    return _rows(_pair_key(a, b, n), keep)


def _pair_key(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """One int64 per pair (a, b) of rows < n that sorts as (a, b) does: a * 2^32 + b (shifts, not
    a product and a division) while n <= 2^31, else a * n + b."""
    if n <= 2**31:
        key = np.left_shift(a, 32, dtype=np.int64)
        key |= b
        return key
    return a * n + b


def _split_key(key: np.ndarray, n: int):
    if n <= 2**31:
        return key >> 32, key & 0xFFFFFFFF
    return key // n, key % n


def pairs_from_dump(frame: Frame, state: ParticleState):
    """Row pairs of the state listed in a pair/gran/local frame (columns id_i, id_j), and
    LIGGGHTS's own gap (-delta) where the frame has ``delta``, else None. That the frame is of the
    atoms' run (its positions theirs) is checked where both files are read, by
    pipeline.load_frame (io.dump.check_pair_positions), so that the error can name both."""
    if frame.timestep != state.timestep:
        raise DumpError(f"{frame.path}: pair frame is at step {frame.timestep}, atoms at step {state.timestep}")
    id_i, id_j = (frame.column(c).round().astype(np.int64) for c in ("id_i", "id_j"))
    try:
        rows_i, rows_j = state.rows_of(id_i), state.rows_of(id_j)
    except DumpError as exc:  # ids of another run: say which file
        raise DumpError(f"{frame.where()}: {exc}") from None
    if not frame.has("delta"):
        return (*canonical_pairs(rows_i, rows_j), None)
    return canonical_pairs(rows_i, rows_j, -frame.column("delta"))


def size_classes(radius: np.ndarray, max_classes: int = 8) -> np.ndarray:
    """Class index per particle: one per distinct radius, or log-spaced bins if polydisperse."""
    values = _few_distinct(radius, max_classes)
    if values is not None:  # the same classes as np.unique's inverse, without sorting every radius
        return np.searchsorted(values, radius) if len(values) > 1 else np.zeros(len(radius), np.intp)
    values, inverse = np.unique(radius, return_inverse=True)
    if len(values) <= max_classes:
        return inverse
    edges = np.geomspace(values[0], values[-1] * (1 + 1e-12), max_classes + 1)
    return np.clip(np.searchsorted(edges, radius, side="right") - 1, 0, max_classes - 1)


def _few_distinct(values: np.ndarray, limit: int) -> np.ndarray | None:
    """The sorted distinct values if there are at most ``limit`` (and no NaN), else None."""
    values = np.asarray(values)
    if values.dtype.kind != "f" or not len(values):
        return None
    found = []
    rest = values
    while len(rest) and len(found) < limit:
        v = rest.min()
        if v != v:  # NaN
            return None
        found.append(v)
        rest = rest[rest > v]
    if len(rest):
        return None
    return np.array(found)


def _tree_coordinates(state: ParticleState, reach: float):
    """Coordinates >= 0 and a boxsize: periodic axes wrap; others get room so nothing wraps."""
    box = state.box
    x = np.array(state.x, float, copy=True)
    lo_hi = [(x[:, a].min(), x[:, a].max()) if len(x) else (0.0, 0.0) for a in range(3)]
    for axis in np.flatnonzero(box.periodic_mask):  # Box.wrap, skipped where it changes nothing
        if not (box.lo[axis] == 0.0 and lo_hi[axis][0] >= 0.0 and lo_hi[axis][1] < box.length[axis]):
            x[:, axis] = box.lo[axis] + np.mod(x[:, axis] - box.lo[axis], box.length[axis])
    offset = np.where(box.periodic_mask, box.lo, x.min(axis=0, initial=0.0) if len(x) else 0.0)
    if np.any(offset != 0.0):
        x -= offset
    size = np.where(box.periodic_mask, box.length, 2.0 * (x.max(axis=0, initial=0.0) + 2.0 * reach) + 1.0)
    np.putmask(x, x >= size, 0.0)  # mod can round up to exactly the period
    periodic = box.periodic_mask
    if np.any(reach >= box.length[periodic]):
        raise ConfigError(f"a periodic box side ({box.length[periodic].min():g} m) is shorter than the largest "
                          f"bridge reach ({reach:g} m); use the pair dump (--pairs)")
    if np.any(reach >= 0.5 * box.length[periodic]):
        # a pair may then bridge two images of each other; the edge is the nearest image
        log.warning("periodic box side %g m < 2 x bridge reach %g m: only the nearest image of a pair is used",
                    box.length[periodic].min(), reach)
    return x, size


def _periodic_images(x: np.ndarray, rows: np.ndarray, size: np.ndarray, periodic: np.ndarray, reach: float):
    """Positions and state rows of the periodic images (shift +-L per periodic axis, all
    combinations) of the atoms within ``reach`` of a periodic face."""
    shifts = np.zeros((len(x), 3), np.int8)  # -1, 0, +1 box lengths per axis
    near = np.zeros(len(x), bool)
    for axis in np.flatnonzero(periodic):
        low, high = x[:, axis] < reach, x[:, axis] >= size[axis] - reach
        shifts[low, axis], shifts[high, axis] = 1, -1
        near |= low | high
    cand = np.flatnonzero(near)
    out_x, out_rows = [], []
    sel = shifts[cand]
    for combo in np.ndindex(2, 2, 2):  # which of the axes with a shift are applied
        if combo == (0, 0, 0):
            continue
        use = np.array(combo, bool)
        ok = np.all(sel[:, use] != 0, axis=1)
        k = cand[ok]
        if len(k):
            out_x.append(x[k] + np.where(use, shifts[k], 0) * size)
            out_rows.append(rows[k])
    if not out_x:
        return np.empty((0, 3)), np.empty(0, np.int64)
    return np.vstack(out_x), np.concatenate(out_rows)


def _tree_pairs(ta: cKDTree, tb: cKDTree, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs closer than r: within one tree (each pair once), or between two (i in ta, j in tb)."""
    if ta is tb:
        p = ta.query_pairs(r, output_type="ndarray")
        return p[:, 0], p[:, 1]
    p = ta.sparse_distance_matrix(tb, r, output_type="ndarray")
    return p["i"], p["j"]


def pairs_from_state(state: ParticleState, model: BridgeModel) -> tuple[np.ndarray, np.ndarray]:
    """Row pairs whose centres are closer than max_sep_ratio (ri + rj): every pair LIGGGHTS could bridge."""
    cls = size_classes(state.radius)
    n_cls = int(cls.max(initial=-1)) + 1
    rmax = np.array([state.radius[cls == c].max() for c in range(n_cls)])
    reach = model.max_separation_ratio * 2.0 * rmax.max(initial=0.0)
    x, size = _tree_coordinates(state, reach)
    members = [np.flatnonzero(cls == c) for c in range(n_cls)]
    periodic = state.box.periodic_mask
    n = len(x)
    keys = []  # pair keys (see _pair_key) of each class pair's (row, row) pairs

    def add(pi, pj):
        a, b = np.minimum(pi, pj), np.maximum(pi, pj)
        keys.append(_pair_key(a.astype(np.int64, copy=False), b.astype(np.int64, copy=False), n)[a != b])

    if len(x) and np.all(4.0 * reach < state.box.length[periodic]):
        # open trees over the atoms plus periodic images of those within reach of a face:
        # ~1.5x faster than periodic trees (boxsize), and the same pairs (any image closer
        # than r to an atom in the box is among the images of atoms within r of a face).
        # Class b's images reach r(b, b) >= r(a, b) for a <= b (classes ascend in radius): pairs
        # of classes a < b are searched between the atoms and images of b and the atoms of a
        extended, rows = [], []
        for c, m in enumerate(members):
            xi, ri = _periodic_images(x[m], m, size, periodic, model.max_separation_ratio * 2.0 * rmax[c])
            pts = np.empty((len(m) + len(xi), 3))
            np.take(x, m, axis=0, out=pts[:len(m)])
            pts[len(m):] = xi
            extended.append(cKDTree(pts, balanced_tree=False, compact_nodes=False))
            rows.append(np.r_[m, ri])
        for a in range(n_cls):
            for b in range(a, n_cls):
                # atoms and images of class b against the atoms of class a (a == b: the class itself)
                pi, pj = _tree_pairs(extended[b], extended[a], model.max_separation_ratio * (rmax[a] + rmax[b]))
                # pairs among images only repeat atom-image ones
                atom = (pi if a == b else pj) < len(members[a])
                if not atom.all():
                    pi, pj = pi[atom], pj[atom]
                add(rows[b].take(pi), rows[a].take(pj))
    else:
        trees = [cKDTree(x[m], boxsize=size, balanced_tree=False, compact_nodes=False) for m in members]
        for a in range(n_cls):
            for b in range(a, n_cls):
                pi, pj = _tree_pairs(trees[a], trees[b], model.max_separation_ratio * (rmax[a] + rmax[b]))
                add(members[a][pi], members[b][pj])
    if not keys:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    # the canonical_pairs of every pair found: sorted (min, max) rows, duplicates dropped
    key = np.sort(np.concatenate(keys) if len(keys) > 1 else keys[0])
    key = key[np.r_[True, key[1:] != key[:-1]]] if len(key) else key
    return _split_key(key, n)


# ---------------------------------------------------------------- forces
def pair_forces(state: ParticleState, i: np.ndarray, j: np.ndarray, model: BridgeModel,
                gap: np.ndarray | None = None) -> dict:
    """physics.bridge_forces for row pairs (i, j), minimum-image, chunked; force is on i.

    ``gap`` (e.g. LIGGGHTS's -delta from the pair dump) replaces the gap from positions:
    atom dumps print positions with 6 digits (1e-8 m), and the capillary force jumps at
    contact (the separated Rabinovich branch tends to (1 + sin^2 alpha) times the touching
    one), so near-contact pairs need LIGGGHTS's own gap."""
    parts = list(_force_chunks(state, i, j, model, gap))
    if not parts:
        empty = {k: np.empty(0) for k in ("gap", "f_cap", "f_visc_n", "f_visc_t", "f_bridge")}
        return {**empty, "active": np.empty(0, bool), "force": np.empty((0, 3))}
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    off = ~out["active"]
    for k in ("f_cap", "f_visc_n", "f_visc_t", "f_bridge", "force"):
        out[k][off] = 0.0  # as physics.bridge_forces: no force where no bridge
    return out


def _force_chunks(state, i, j, model, gap, active_only=False):
    """physics.bridge_forces per CHUNK of pairs (see pair_forces): the per-particle fields are
    packed once into rows (x, v, radius * omega, radius, volume * liquid), so that each chunk
    takes two gathers, and the kernel runs on components."""
    n = len(state)
    packed = np.empty((11, n))
    packed[0:3] = state.x.T
    packed[3:6] = state.v.T
    packed[6:9] = (state.radius[:, None] * state.omega).T
    packed[9] = state.radius
    packed[10] = physics.particle_volume(state.radius) * state.liquid
    lengths = [(axis, state.box.length[axis]) for axis in np.flatnonzero(state.box.periodic_mask)]
    for s in range(0, len(i), CHUNK):
        pa = np.take(packed, i[s:s + CHUNK], axis=1)
        pb = np.take(packed, j[s:s + CHUNK], axis=1)
        delta = pa[0:3] - pb[0:3]
        for axis, length in lengths:  # minimum image, as Box.minimum_image
            d = delta[axis]
            d -= length * np.round(d / length)
        ra, rb = pa[9], pb[9]
        if gap is not None:
            dist = np.linalg.norm(delta.T, axis=1)
            delta *= (ra + rb + gap[s:s + CHUNK]) / dist
        vb = model.bridge_volume_fraction * (pa[10] + pb[10])
        yield physics.bridge_forces_columns(delta, ra, rb, vb, pa[3:6] - pb[3:6], pa[6:9] + pb[6:9],
                                            **model.force_parameters(), vectors=not active_only,
                                            active_only=active_only)


def bridge_network(state: ParticleState, i: np.ndarray, j: np.ndarray, model: BridgeModel,
                   gap: np.ndarray | None = None) -> BridgeNetwork:
    """The active bridges among candidate row pairs (i, j) (optional known gaps, see pair_forces)."""
    keys = ("gap", "f_cap", "f_visc_n", "f_visc_t", "f_bridge")
    kept = {k: [] for k in ("on",) + keys}
    for f in _force_chunks(state, i, j, model, gap, active_only=True):  # active rows of each chunk only
        kept["on"].append(f["active"])
        for k in keys:
            kept[k].append(f[k])
    on = np.concatenate(kept["on"]) if kept["on"] else np.zeros(0, bool)
    col = {k: np.concatenate(v) if v else np.empty(0) for k, v in kept.items() if k != "on"}
    if not on.all():
        i, j = i[on], j[on]
    return BridgeNetwork(
        n_particles=len(state), i=i, j=j, id_i=state.id[i], id_j=state.id[j], gap=col["gap"],
        f_cap=np.abs(col["f_cap"]), f_visc_n=np.abs(col["f_visc_n"]), f_visc_t=col["f_visc_t"],
        f_bridge=col["f_bridge"])


def network_from_state(state: ParticleState, model: BridgeModel, pairs: Frame | None = None) -> BridgeNetwork:
    """Bridge network with candidates from a pair frame if given, else from the KD-tree."""
    if pairs is None:
        return bridge_network(state, *pairs_from_state(state, model), model)
    i, j, gap = pairs_from_dump(pairs, state)
    return bridge_network(state, i, j, model, gap)


# ---------------------------------------------------------------- edge weights
#: Edge weights a granule method can use (``edge_weight``):
#: bridge   |F_cap + F_visc| recomputed from the state (BridgeNetwork.f_bridge; the study's);
#: pair     |F| of the pair from the pair dump (fx fy fz: Hertz contact + tangential + bridge);
#: capillary  |F_cap| only;
#: unit     1 per bridge (a control: what the graph alone says).
EDGE_WEIGHTS = ("bridge", "pair", "capillary", "unit")


def edge_weight(net: BridgeNetwork, kind: str = "bridge", pairs=None, state: ParticleState | None = None
                ) -> np.ndarray:
    """One weight [N] per bridge of ``net`` (``kind`` of EDGE_WEIGHTS). ``pair`` needs the pair frame
    (``pairs``, io.dump Frame with id_i id_j fx fy fz) and the state whose rows ``net`` indexes."""
    if kind == "bridge":
        return np.asarray(net.f_bridge, float)
    if kind == "capillary":
        return np.abs(np.asarray(net.f_cap, float))
    if kind == "unit":
        return np.ones(len(net))
    if kind != "pair":
        raise ConfigError(f"edge weight '{kind}' unknown; use one of {', '.join(EDGE_WEIGHTS)}")
    if pairs is None or state is None:
        raise ConfigError("edge weight 'pair' is the pair dump's total force: it needs the pair dump (--pairs)")
    id_i, id_j = (pairs.column(c).round().astype(np.int64) for c in ("id_i", "id_j"))
    force = np.linalg.norm(pairs.columns3(("fx", "fy", "fz")), axis=1)
    a, b, f = canonical_pairs(state.rows_of(id_i), state.rows_of(id_j), force)
    n = max(net.n_particles, 1)
    listed = a * n + b
    wanted = np.minimum(net.i, net.j).astype(np.int64) * n + np.maximum(net.i, net.j)
    pos = np.clip(np.searchsorted(listed, wanted), 0, max(len(listed) - 1, 0))
    found = listed[pos] == wanted if len(listed) else np.zeros(len(wanted), bool)
    if not found.all():
        k = int(np.flatnonzero(~found)[0])
        raise DumpError(f"{(~found).sum()} of {len(net)} bridges are not in the pair dump (first: ids "
                        f"{net.id_i[k]}-{net.id_j[k]}): the pair dump is of another frame or run")
    return f[pos]


@dataclass
class WeightedNetwork(BridgeNetwork):
    """A bridge network whose ``weight`` (what components and Leiden use) is another edge weight."""

    edge_weights: np.ndarray | None = None
    weight_kind: str = "bridge"

    @property
    def weight(self) -> np.ndarray:
        return self.f_bridge if self.edge_weights is None else self.edge_weights


def with_weight(net: BridgeNetwork, kind: str = "bridge", pairs=None, state=None) -> WeightedNetwork:
    """``net`` with ``weight`` = edge_weight(net, kind, pairs, state); the bridge columns are kept."""
    fields = {f.name: getattr(net, f.name) for f in dataclasses.fields(BridgeNetwork)}
    return WeightedNetwork(**fields, edge_weights=edge_weight(net, kind, pairs, state), weight_kind=kind)
