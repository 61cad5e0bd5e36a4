"""Contact-level checks of the DEM against analytic answers (Chung & Ooi 2011 style benchmarks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from titanflux.dem import kernels
from titanflux.dem.engine import EnergyGrowthError, System, pair_diameter
from titanflux.dem.params import DEMParameters, damping_ratio, restitution_from_damping
from titanflux.physics.bonds import bond_stiffness

R = 125e-6  # grain radius [m]
RHO = 910.0  # grain density [kg m-3]
E = 1.0e6  # modulus [Pa]
BOX = (0.02, 0.02)


def _pair(v_rel, *, params, gap=1e-3, g=0.0, bonds=None, fixed=None, dt=None, r=(R, R)):
    x = np.array([[0.01, 0.01, 0.005], [0.01 + (r[0] + r[1]) * (1 + gap), 0.01, 0.005]])
    v = np.zeros((2, 3))
    v[0] = 0.5 * np.asarray(v_rel)
    v[1] = -0.5 * np.asarray(v_rel)
    return System(x, list(r), RHO, BOX, E=E, g=g, params=params, v=v, bonds=bonds, fixed=fixed, dt=dt)


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_normal_restitution_equals_target(e):
    """Head-on collision of two grains: restitution = the target (linear spring-dashpot is exact)."""
    p = DEMParameters(restitution=e, friction=0.5, safety=0.01)
    s = _pair([1.0, 0.0, 0.0], params=p)
    m_eff = 0.5 * s.mass[0]
    t_c = math.pi / math.sqrt(bond_stiffness(2 * R, E) / m_eff - (damping_ratio(e) ** 2) * bond_stiffness(2 * R, E) / m_eff)
    s.run(int(3 * t_c / s.dt) + 200)
    e_meas = (s.v[1, 0] - s.v[0, 0]) / 1.0
    assert e_meas == pytest.approx(e, abs=3e-3)
    assert restitution_from_damping(damping_ratio(e)) == pytest.approx(e, rel=1e-12)


def test_floor_restitution_and_stiffness_from_bond_law():
    """A grain dropped on the floor rebounds with the target restitution; k_n is the shared bond law."""
    p = DEMParameters(restitution=0.8, safety=0.01)
    s = System(np.array([[0.01, 0.01, 1.001 * R]]), [R], RHO, BOX, E=E, g=0.0, params=p, v=[[0, 0, -0.3]])
    s.run(4000)
    assert s.v[0, 2] / 0.3 == pytest.approx(0.8, abs=3e-3)
    dc = pair_diameter(2 * R, 6 * R)
    assert dc == pytest.approx(2 * (2 * R) * (6 * R) / (8 * R))
    s2 = _pair([0.1, 0, 0], params=p, r=(R, 3 * R))
    assert s2.nb_kn[0] == pytest.approx(float(bond_stiffness(dc, E)), rel=1e-12)


def test_energy_conserved_without_damping():
    """No dashpots, no friction: kinetic + elastic + potential constant to 1e-4 over 1e4 steps."""
    rng = np.random.default_rng(3)
    p = DEMParameters(restitution=1.0, friction=0.0, safety=0.01)
    # a bonded chain of 6 grains (springs in tension and compression) next to 4 free grains that collide
    x = np.array([[0.005 + 2.0 * R * k, 0.01, 0.003] for k in range(6)]
                 + [[0.005 + 2.02 * R * k, 0.01 + 2.5 * R, 0.003] for k in range(4)])
    v = 0.05 * rng.standard_normal((10, 3))
    bonds = (np.arange(5), np.arange(1, 6), np.full(5, 1.0))
    s = System(x, np.full(10, R), RHO, BOX, E=E, g=1.352, params=p, v=v, bonds=bonds)
    e0 = s.total_energy()
    ke0 = s.acc[kernels.ACC_KINETIC]
    s.run(10_000)
    assert s.acc[kernels.ACC_DISSIPATED] == 0.0
    assert abs(s.total_energy() - e0) < 1e-4 * ke0
    assert s.bonds_broken == (0, 0)


def test_energy_balance_closes_with_damping_and_friction():
    """With dashpots and Coulomb slip the dissipated energy closes the balance; the residual is the
    integrator's error and shrinks with the time step."""
    errors = []  # the residual is first order in dt (dashpot switched on inside a step at contact onset)
    for safety in (0.05, 0.0125):
        rng = np.random.default_rng(4)
        p = DEMParameters(restitution=0.7, friction=0.3, safety=safety)
        x = np.array([[0.004 + 2.2 * R * (k % 5), 0.004 + 2.2 * R * (k // 5), 0.004] for k in range(15)])
        v = 0.2 * rng.standard_normal((15, 3))
        s = System(x, np.full(15, R), RHO, BOX, E=E, g=1.352, params=p, v=v)
        e0 = s.total_energy()
        ke0 = s.acc[kernels.ACC_KINETIC]
        s.run(int(round(1000 / safety)))
        assert s.acc[kernels.ACC_DISSIPATED] > 0.05 * ke0
        errors.append(abs(s.total_energy() - e0) / ke0)
    assert errors[0] < 1e-2
    assert errors[1] < 2e-3
    assert errors[1] < errors[0] / 3


def _bonded_pair(F_phi, rule="independent"):
    p = DEMParameters(restitution=0.9, friction=0.5, break_rule=rule, safety=0.05)
    x = np.array([[0.01, 0.01, 0.005], [0.01 + 2 * R, 0.01, 0.005]])
    return x, p


def test_bond_pulled_apart_breaks_at_F_phi_and_releases_its_energy():
    """Tension: the bond breaks when k_n x stretch reaches F_phi and releases F_phi^2/(2 k_n)."""
    F_phi = 5e-6
    x, p = _bonded_pair(F_phi)
    v_pull = 1e-4
    s = System(x, [R, R], RHO, BOX, E=E, g=0.0, params=p, v=[[0, 0, 0], [v_pull, 0, 0]],
               bonds=([0], [1], [F_phi]), fixed=[True, True])
    kn = float(bond_stiffness(2 * R, E))
    steps = int(1.2 * F_phi / kn / v_pull / s.dt)
    s.run(steps)
    assert s.bonds_broken == (1, 0)
    stretch_at_break = s.b_step[0] * s.dt * v_pull
    assert kn * stretch_at_break == pytest.approx(F_phi, abs=2 * kn * v_pull * s.dt)
    released = s.acc[kernels.ACC_BOND]
    assert released == pytest.approx(F_phi**2 / (2 * kn), rel=2 * kn * v_pull * s.dt / F_phi + 1e-3)


def test_bond_sheared_breaks_at_F_phi_in_shear():
    """Shear: the shear spring force k_s x slip reaches F_phi; the break is counted as a shear break."""
    F_phi = 5e-6
    x, p = _bonded_pair(F_phi)
    v_slide = 1e-4
    s = System(x, [R, R], RHO, BOX, E=E, g=0.0, params=p, v=[[0, 0, 0], [0, 0, v_slide]],
               bonds=([0], [1], [F_phi]), fixed=[True, True])
    ks = float(bond_stiffness(2 * R, E)) / p.kstar
    s.run(int(1.2 * F_phi / ks / v_slide / s.dt))
    assert s.bonds_broken == (0, 1)
    slip = s.b_step[0] * s.dt * v_slide
    assert ks * slip == pytest.approx(F_phi, rel=0.01)


def test_linear_sum_rule_breaks_under_combined_load_where_independent_does_not():
    """0.6 F_phi tension + 0.6 F_phi shear: linear_sum breaks (1.2 >= 1), independent holds."""
    F_phi = 5e-6
    out = {}
    for rule in ("independent", "linear_sum"):
        x, p = _bonded_pair(F_phi, rule)
        kn = float(bond_stiffness(2 * R, E))
        ks = kn / p.kstar
        dt = 1e-7
        # move grain 1 in one step-free way: displace it, then evaluate forces once
        s = System(x, [R, R], RHO, BOX, E=E, g=0.0, params=p, bonds=([0], [1], [F_phi]), dt=dt)
        s.x[1, 0] += 0.6 * F_phi / kn
        s.b_hist[0] = [0.0, 0.0, 0.6 * F_phi / ks]
        s.compute_forces(initial=True)
        out[rule] = s.bonds_broken
    assert out["independent"] == (0, 0)
    assert sum(out["linear_sum"]) == 1


def test_oblique_impact_sliding_regime():
    """Large incidence angle: gross sliding, tangential impulse = mu x normal impulse (rigid-body theory)."""
    mu, e = 0.1, 0.9
    p = DEMParameters(restitution=e, friction=mu, safety=0.01)
    vn, vt = 0.2, 1.0
    s = System(np.array([[0.01, 0.01, 1.0005 * R]]), [R], RHO, BOX, E=E, g=0.0, params=p, v=[[vt, 0, -vn]])
    s.run(6000)
    assert s.v[0, 2] == pytest.approx(e * vn, rel=5e-3)
    dvt = vt - s.v[0, 0]
    assert dvt == pytest.approx(mu * (1 + e) * vn, rel=1e-2)
    assert s.w[0, 1] * R == pytest.approx(2.5 * mu * (1 + e) * vn, rel=1e-2)


def test_oblique_impact_sticking_regime():
    """Small angle, no slip, undamped springs: contact-point tangential velocity u' = u cos(pi w_t/w_n)."""
    p = DEMParameters(restitution=1.0, friction=1e3, tangential_damping=0.0, safety=0.01)
    vn, vt = 0.5, 0.05
    s = System(np.array([[0.01, 0.01, 1.0005 * R]]), [R], RHO, BOX, E=E, g=0.0, params=p, v=[[vt, 0, -vn]])
    s.run(6000)
    u = s.v[0, 0] - R * s.w[0, 1]  # contact-point velocity: v + w x (-R z)
    expected = vt * math.cos(math.pi * math.sqrt(3.5 / p.kstar))
    assert u == pytest.approx(expected, rel=1e-2)
    assert s.v[0, 2] == pytest.approx(vn, rel=2e-3)


def test_energy_growth_stops_the_run_naming_step_and_grain():
    p = DEMParameters(restitution=1.0, safety=0.5)
    s = _pair([1.0, 0, 0], params=p, gap=1e-4)
    s.set_energy_scale(0.5 * s.mass[0] * 0.25 * 2)
    s.dt = 5.0 * s.dt_critical  # bypass the check on purpose: an unstable step
    with pytest.raises(EnergyGrowthError, match=r"at step \d+ .*grain [01]"):
        s.run(2000, check_every=10)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(x=np.array([[0.01, 0.01, 0.005], [0.01 + R, 0.01, 0.005]])), "overlap"),
        (dict(dt=1.0), "stability limit"),
        (dict(E=-1.0), "E must be"),
        (dict(bonds=([0], [1], [-1.0])), "strength"),
        (dict(x=np.array([[np.nan, 0.01, 0.005], [0.011, 0.01, 0.005]])), "NaN"),
        (dict(x=np.array([[0.03, 0.01, 0.005], [0.011, 0.01, 0.005]])), "outside the box"),
    ],
)
def test_bad_input_is_rejected_before_the_run(kwargs, match):
    args = dict(x=np.array([[0.01, 0.01, 0.005], [0.01 + 2.2 * R, 0.01, 0.005]]), E=E, dt=None, bonds=None)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        System(args["x"], [R, R], RHO, BOX, E=args["E"], g=1.0, dt=args["dt"], bonds=args["bonds"])


@pytest.mark.parametrize("twist", [0.0, 2.0])
def test_twist_about_the_bond_axis(twist):
    """A contact bond carries no moment: a grain spinning about the bond axis spins on unhindered and loads
    nothing (free twist, the model's default). With the optional twist dashpot (used for the LAMMPS
    comparison) the relative spin decays, the pair's spin about the axis is conserved and the energy balance
    closes with the dashpot's dissipation."""
    F_phi = 5e-6
    x, _ = _bonded_pair(F_phi)
    p = DEMParameters(restitution=0.9, friction=0.5, safety=0.05, twist_damping=twist)
    s = System(x, [R, R], RHO, BOX, E=E, g=0.0, params=p, w=[[2000.0, 0, 0], [0, 0, 0]],
               bonds=([0], [1], [F_phi]))
    e0 = s.total_energy()
    s.run(3000)
    assert s.bonds_broken == (0, 0)
    if twist == 0.0:
        assert s.w[0, 0] == 2000.0 and s.w[1, 0] == 0.0
        assert np.abs(s.v).max() == 0.0 and s.acc[kernels.ACC_DISSIPATED] == 0.0
    else:
        # the pair's spin about the axis is shared: half each, to the precision of the decay
        assert s.w[0, 0] + s.w[1, 0] == pytest.approx(2000.0, rel=1e-12)
        assert s.w[0, 0] - s.w[1, 0] < 1e-3 * 2000.0
        assert s.acc[kernels.ACC_DISSIPATED] == pytest.approx(0.5 * e0, rel=0.02)
        assert s.total_energy() == pytest.approx(e0, rel=0.02)


@pytest.mark.parametrize("after_break", ["keep", "reset"])
def test_a_compressed_bond_broken_in_shear_keeps_or_drops_its_shear(after_break):
    """A bond under compression sheared to F_phi breaks in shear; the new contact keeps the bond's shear
    displacement up to the Coulomb cap ("keep", PFC) or starts without history ("reset", LAMMPS)."""
    F_phi = 5e-6
    p = DEMParameters(restitution=0.9, friction=0.5, safety=0.05, after_break=after_break)
    x = np.array([[0.01, 0.01, 0.005], [0.01 + 2 * R * (1 - 1e-4), 0.01, 0.005]])  # overlapping by 1e-4 d
    s = System(x, [R, R], RHO, BOX, E=E, g=0.0, params=p, v=[[0, 0, 0], [0, 0, 1e-4]],
               bonds=([0], [1], [F_phi]), fixed=[True, True], overlap_tolerance=0.01)
    ks = float(bond_stiffness(2 * R, E)) / p.kstar
    s.run(int(1.2 * F_phi / ks / 1e-4 / s.dt))
    assert s.bonds_broken == (0, 1)
    k = int(np.nonzero(s.nb_bond[: s.nb_start[-1]] == 0)[0][0])
    hist = float(np.linalg.norm(s.nb_hist[k]))
    if after_break == "keep":
        cap = p.friction * float(s.nb_kn[k]) * 2 * R * 1e-4  # Coulomb cap of the contact at this overlap
        assert ks * hist == pytest.approx(cap, rel=0.05)
    else:
        assert hist < 0.3 * F_phi / ks  # only the slip since the break
    with pytest.raises(ValueError, match="after_break"):
        DEMParameters(after_break="sometimes")
