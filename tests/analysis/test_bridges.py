"""Bridge network: forces against a real LIGGGHTS run, and the two pair sources agree."""

import math

import numpy as np
import pytest

from granuflow.analysis.bridges import network_from_state, pair_forces, pairs_from_dump, pairs_from_state
from granuflow.engine.launch import find_engine, run_blocking
from granuflow.errors import ConfigError, EngineError
from granuflow.io.dump import open_dump, read_state
from granuflow.physics import BridgeModel
from granuflow.state import Box, ParticleState

try:
    find_engine()
    HAVE_ENGINE = True
except EngineError:
    HAVE_ENGINE = False

BOX_SIDE = 0.006  # m; a round number, so the %g box bounds in the dump header are exact
PAIR_COLUMNS = 33
DECK = """\
atom_style granular
atom_modify map array
boundary p p p
newton off
communicate single vel yes
units si
read_data data.in
neighbor 0.0001 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 5.7e6 5.7e6
fix m2 all property/global poissonsRatio peratomtype 0.3 0.3
fix m3 all property/global coefficientRestitution peratomtypepair 2 0.2 0.2 0.2 0.2
fix m4 all property/global coefficientFriction peratomtypepair 2 0.5 0.5 0.5 0.5
fix m5 all property/global coefficientRollingFriction peratomtypepair 2 0.02 0.02 0.02 0.02
fix m6 all property/global surfaceLiquidContentInitial scalar 0.0
fix m7 all property/global surfaceTension scalar 0.073
fix m8 all property/global fluidViscosity scalar 0.001
fix m9 all property/global minSeparationDistanceRatio scalar 0.02
fix m10 all property/global maxSeparationDistanceRatio scalar 1.1
fix m11 all property/global contactAngle peratomtype ${theta} ${theta}
pair_style gran model hertz tangential history cohesion washino/capillary/viscous rolling_friction cdt
pair_coeff * *
timestep 1e-12
fix integr all nve/sphere
compute pairs all pair/gran/local pos vel id force force_normal force_tangential torque history contactArea delta
run 0
# liquid can be set only after run 0; one step passes it on to ghost atoms (see notes/liggghts.md)
variable q atomfile liquid.txt
set group all property/atom surfaceLiquidContent v_q
run 1
dump d1 all custom 1 atoms.dump id type radius mass x y z vx vy vz omegax omegay omegaz f_surfaceLiquidContent[0]
dump_modify d1 format "%d %d{float14}"
dump d2 all local 1 pairs.dump{pair_columns}
dump_modify d2 format "{float12} %.0f %.0f %.0f{float18}"
run 0
"""


def write_scene(directory, rng, n=40):
    """A loose cluster of 3 seeds (r = 1 mm) and fines (r = 0.25 mm), grown so most
    neighbours sit within bridge range; random velocities, spins and liquid (20 % dry)."""
    radii, pos = [], []
    while len(pos) < n:
        r = 1e-3 if len(pos) < 3 else 2.5e-4
        if pos:
            k = rng.integers(len(pos))
            u = rng.normal(size=3)
            p = (pos[k] + u / np.linalg.norm(u) * (r + radii[k]) * (1 + rng.uniform(-0.003, 0.09))) % BOX_SIDE
        else:
            p = rng.random(3) * BOX_SIDE
        d = p - np.array(pos).reshape(-1, 3)
        d -= BOX_SIDE * np.round(d / BOX_SIDE)
        if np.all(np.linalg.norm(d, axis=1) >= 0.995 * (r + np.array(radii))):
            pos.append(p)
            radii.append(r)
    pos, radii = np.array(pos), np.array(radii)
    v, w = rng.normal(size=(n, 3)) * 0.05, rng.normal(size=(n, 3)) * 50
    liquid = np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0, 0.3, n))
    lines = [f"scene\n\n{n} atoms\n2 atom types\n\n"] + [f"0 {BOX_SIDE} {a}lo {a}hi\n" for a in "xyz"]
    lines += ["\nAtoms\n\n"] + [f"{i + 1} {1 if radii[i] > 5e-4 else 2} {2 * radii[i]:.17g} 2900 "
                                 + " ".join(f"{c:.17g}" for c in pos[i]) + "\n" for i in range(n)]
    lines += ["\nVelocities\n\n"] + [f"{i + 1} " + " ".join(f"{c:.17g}" for c in (*v[i], *w[i])) + "\n"
                                      for i in range(n)]
    (directory / "data.in").write_text("".join(lines))
    (directory / "liquid.txt").write_text(f"# liquid\n{n}\n" + "".join(f"{i + 1} {liquid[i]:.17g}\n" for i in range(n)))
    deck = DECK.replace("{float14}", " %.17g" * 12).replace("{float12}", " ".join(["%.17g"] * 12))
    deck = deck.replace("{float18}", " %.17g" * 18)
    deck = deck.replace("{pair_columns}", "".join(f" c_pairs[{k}]" for k in range(1, PAIR_COLUMNS + 1)))
    (directory / "in.bridges").write_text(deck)


@pytest.fixture(scope="module", params=[0.0, 20.0], ids=["theta0", "theta20"])
def liggghts_run(request, tmp_path_factory):
    if not HAVE_ENGINE:
        pytest.skip("LIGGGHTS not installed")
    directory = tmp_path_factory.mktemp(f"bridges_theta{request.param:g}")
    write_scene(directory, np.random.default_rng(7))
    run_blocking("in.bridges", directory, variables={"theta": request.param})
    state = read_state(directory / "atoms.dump")
    pairs = open_dump(directory / "pairs.dump")[0]
    return request.param, state, pairs


@pytest.mark.engine
def test_bridge_force_matches_liggghts_on_bridge_only_pairs(liggghts_run):
    theta, state, pairs = liggghts_run
    model = BridgeModel.study(contact_angle=theta)
    rows_i = state.rows_of(pairs.column("id_i").astype(int))
    rows_j = state.rows_of(pairs.column("id_j").astype(int))
    forces = pair_forces(state, rows_i, rows_j, model)
    bridge_only = pairs.column("delta") < 0  # no contact: LIGGGHTS's total force is the bridge force
    periodic = pairs.column("periodic") > 0
    assert bridge_only.sum() >= 20 and np.all(forces["active"][bridge_only])
    liggghts = pairs.columns3(("fx", "fy", "fz"))
    rel = (np.linalg.norm(forces["force"] - liggghts, axis=1) / np.linalg.norm(liggghts, axis=1))
    assert np.max(rel[bridge_only & ~periodic]) < 1e-6
    assert np.max(rel[bridge_only & periodic], initial=0.0) < 1e-6  # one step (run 1) gave ghosts the liquid
    np.testing.assert_allclose(forces["gap"][bridge_only], -pairs.column("delta")[bridge_only], rtol=1e-9)


@pytest.mark.engine
def test_pair_dump_and_kdtree_give_the_same_edges(liggghts_run):
    theta, state, pairs = liggghts_run
    model = BridgeModel.study(contact_angle=theta)
    from_dump = network_from_state(state, model, pairs)
    from_tree = network_from_state(state, model)
    assert len(from_dump) >= 30
    np.testing.assert_array_equal(from_dump.i, from_tree.i)
    np.testing.assert_array_equal(from_dump.j, from_tree.j)
    np.testing.assert_allclose(from_dump.f_bridge, from_tree.f_bridge, rtol=1e-9)  # dump gap vs positions
    # the KD-tree finds more candidates (dry non-touching) than LIGGGHTS lists, yet the same bridges
    assert len(pairs_from_state(state, model)[0]) > len(pairs_from_dump(pairs, state)[0])


def two_particle_state(gap, liquid, box=None, radius=(2.5e-4, 2.5e-4)):
    r = np.array(radius)
    x = np.array([[0.0, 0.0, 0.0], [r.sum() + gap, 0.0, 0.0]]) + 1e-3
    return ParticleState(id=np.array([1, 2]), type=np.array([1, 1]), radius=r, mass=np.ones(2) * 1e-7,
                         x=x, v=np.zeros((2, 3)), omega=np.zeros((2, 3)), liquid=np.array(liquid, float),
                         box=box or Box([0, 0, 0], [0.01, 0.01, 0.01], (False, False, True)))


@pytest.mark.parametrize("gap, liquid, bridged", [
    (-1e-6, (0.0, 0.0), False),       # dry contact: no bridge
    (-1e-6, (0.1, 0.0), True),        # one wet partner is enough
    (4.9e-5, (0.3, 0.3), True),       # inside (maxSep - 1)(ri + rj) = 50 um
    (5.1e-5, (0.3, 0.3), False),      # beyond the neighbour cutoff
])
def test_bridge_criterion(gap, liquid, bridged):
    state = two_particle_state(gap, liquid)
    net = network_from_state(state, BridgeModel.study())
    assert len(net) == int(bridged)
    if bridged:
        assert net.f_bridge[0] == pytest.approx(net.f_cap[0])  # at rest the bridge force is capillary only


def test_kdtree_finds_pairs_across_periodic_face_only():
    box = Box([0, 0, 0], [0.01, 0.01, 0.005], (False, False, True))
    state = two_particle_state(1e-5, (0.2, 0.2), box)
    state.x[:] = [[0.002, 0.002, 0.0001], [0.002, 0.002, 0.005 - 0.0004]]  # 0.5 mm apart through z = 0
    net = network_from_state(state, BridgeModel.study())
    assert len(net) == 1 and net.gap[0] == pytest.approx(0.0, abs=1e-12)
    state.x[:] = [[0.0001, 0.002, 0.002], [0.01 - 0.0004, 0.002, 0.002]]  # x is not periodic
    assert len(network_from_state(state, BridgeModel.study())) == 0


def test_model_rejects_out_of_range():
    with pytest.raises(ConfigError, match=r"liquid.max_separation_ratio = 0.9: not allowed"):
        BridgeModel.study(max_separation_ratio=0.9)
    assert BridgeModel.study(contact_angle=20).theta == pytest.approx(0.5 * math.radians(20) ** 2)


def test_known_gap_overrides_rounded_positions():
    """A pair 0.1 nm apart whose printed positions say 10 nm of overlap: with LIGGGHTS's gap
    (-delta) the separated capillary branch is used, 1.5x the touching one here."""
    exact = two_particle_state(1e-10, (0.12, 0.0), radius=(1e-3, 5e-4))
    rounded = two_particle_state(-1e-8, (0.12, 0.0), radius=(1e-3, 5e-4))
    i, j = np.array([0]), np.array([1])
    want = pair_forces(exact, i, j, BridgeModel.study())["f_bridge"]
    got = pair_forces(rounded, i, j, BridgeModel.study(), gap=np.array([1e-10]))["f_bridge"]
    np.testing.assert_allclose(got, want, rtol=1e-9)
    touching = pair_forces(rounded, i, j, BridgeModel.study())["f_bridge"]
    assert want / touching > 1.4


def _relative_tangential_velocity(delta, vi, vj, ri, rj, omega_i, omega_j):
    """The tangential relative surface velocity of a pair as LIGGGHTS's bridge model forms it, written
    plainly: vt - (ri omega_i + rj omega_j)/|d| x d."""
    r = np.linalg.norm(delta, axis=-1, keepdims=True)
    n = delta / r
    vr = vi - vj
    vt = vr - np.sum(vr * n, axis=-1, keepdims=True) * n
    return vt - np.cross((ri[:, None] * omega_i + rj[:, None] * omega_j) / r, delta)


def _plain_bridge_forces(delta, ri, rj, li, lj, vi, vj, wi, wj, theta, **kw):
    """bridge_forces in the plain form, from the public formula functions (masked, per active pair)."""
    from granuflow import physics

    dist = np.linalg.norm(delta, axis=1)
    gap = dist - ri - rj
    vb = physics.bridge_volume(ri, rj, li, lj, kw["volume_fraction"])
    on = physics.bridge_active(gap, ri, rj, vb, theta, kw["max_sep_ratio"])
    r_eff = physics.effective_radius(ri, rj)[on]
    n = delta[on] / dist[on, None]
    cap = physics.capillary_force(gap[on], r_eff, vb[on], kw["surface_tension"], theta)
    vn = np.sum((vi - vj)[on] * n, axis=1)
    c_n, c_t = physics.nase_coefficients(gap[on], r_eff, kw["viscosity"], kw["min_sep_ratio"])
    visc_n = c_n * vn
    vt = _relative_tangential_velocity(delta[on], vi[on], vj[on], ri[on], rj[on], wi[on], wj[on])
    ft = c_t[:, None] * vt
    fv = (cap + visc_n)[:, None] * n + ft
    return on, gap, cap, visc_n, np.linalg.norm(ft, axis=1), np.linalg.norm(fv, axis=1), fv


@pytest.mark.parametrize("contact_angle", [0.0, 20.0])
def test_chunked_column_kernel_equals_plain_form(monkeypatch, contact_angle):
    """bridge_network / pair_forces (packed gathers, component kernel, unmasked capillary branch,
    small chunks) give the plain per-pair formulas, touching and separated pairs mixed."""
    import granuflow.analysis.bridges as bridges
    from granuflow import physics

    rng = np.random.default_rng(3)
    n = 400
    box = Box([0, 0, 0], [6e-3, 6e-3, 6e-3], (True, True, False))
    radius = rng.choice([2.5e-4, 1e-3], n)
    x = rng.uniform(0, 6e-3, (n, 3))
    state = ParticleState(id=np.arange(n) + 1, type=np.ones(n, int), radius=radius, mass=np.ones(n),
                          x=x, v=rng.normal(0, 0.05, (n, 3)), omega=rng.normal(0, 20, (n, 3)),
                          liquid=np.where(rng.random(n) < 0.2, 0.0, rng.uniform(0.001, 0.12, n)), box=box)
    model = BridgeModel.study(contact_angle=contact_angle)
    i, j = pairs_from_state(state, model)
    monkeypatch.setattr(bridges, "CHUNK", 97)
    delta = box.minimum_image(x[i] - x[j])
    kw = dict(surface_tension=model.surface_tension, viscosity=model.viscosity,
              min_sep_ratio=model.min_separation_ratio, max_sep_ratio=model.max_separation_ratio,
              volume_fraction=model.bridge_volume_fraction)
    on, gap, cap, vn, vt, fb, fv = _plain_bridge_forces(delta, radius[i], radius[j], state.liquid[i],
                                                        state.liquid[j], state.v[i], state.v[j],
                                                        state.omega[i], state.omega[j], model.theta, **kw)
    assert on.sum() > 20 and (gap[on] <= 0).sum() > 5 and (gap[on] > 0).sum() > 5
    net = bridges.bridge_network(state, i, j, model)
    np.testing.assert_array_equal(net.i, i[on])
    np.testing.assert_array_equal(net.j, j[on])
    # the gap is a difference of ~1e-3 m lengths: equal to their rounding (summation order of |delta|)
    np.testing.assert_allclose(net.gap, gap[on], rtol=0, atol=1e-15)
    for got, want in ((net.f_cap, np.abs(cap)), (net.f_visc_n, np.abs(vn)), (net.f_visc_t, vt), (net.f_bridge, fb)):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
    full = pair_forces(state, i, j, model)
    np.testing.assert_array_equal(full["active"], on)
    # components relative to the pair's force magnitude (a component may nearly cancel)
    assert np.all(np.abs(full["force"][on] - fv) <= 1e-12 * fb[:, None])
    assert not full["force"][~on].any() and not full["f_bridge"][~on].any()
    plain = physics.bridge_forces(delta, radius[i], radius[j], state.liquid[i], state.liquid[j], state.v[i],
                                  state.v[j], state.omega[i], state.omega[j], theta=model.theta, **kw)
    np.testing.assert_allclose(plain["f_bridge"][on], fb, rtol=1e-12, atol=0)
    assert not plain["f_bridge"][~on].any()
