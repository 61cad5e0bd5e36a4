"""Tests of titanflux.physics.splash: analytical cohesive splash model (S1, S3, S9, S4-S8)."""

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.stats import norm

from titanflux.physics import bonds
from titanflux.physics import ejection as EJ
from titanflux.physics import splash as S
from titanflux.physics.splash_coefficients import COEFFICIENT_FILES, DEFAULT_SET, coefficient_values, read_coefficient_file
from titanflux.environment import Earth, Titan

TITAN = Titan()
EARTH = Earth()
A12 = math.radians(12.0)
PAR = S.SplashParameters()
COEF = S.SplashCoefficients()


def _mono(env, d=None):
    """The same environment with a monodisperse bed (optionally of diameter d)."""
    return replace(env, d_std=0.0, d_mean=env.d_mean if d is None else d)


# ------------------------------------------------------------------------------------------ parameters


def test_table_s1_defaults_and_ranges():
    assert (PAR.eps_r, PAR.eps_f, PAR.mu_r, PAR.mu_f) == (0.30, 0.67, 0.50, 0.40)
    assert (PAR.r_e, PAR.r_m, PAR.cos_alpha_s, PAR.cos_beta_s) == (-0.30, -0.40, 0.80, 0.97)
    for name, rng in S.SplashParameters.TABLE_S1_RANGES.items():
        if rng is not None:
            assert rng[0] <= getattr(PAR, name) <= rng[1], name


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(eps_r=1.0), "eps_r"),
        (dict(eps_r=0.4, eps_f=0.6), "eps_r \\+ eps_f"),
        (dict(mu_r=0.7), "mu_r \\+ mu_f"),
        (dict(mu_f=-0.1), "mu_f"),
        (dict(r_e=-1.5), "r_e"),
        (dict(r_m=float("nan")), "r_m"),
        (dict(cos_alpha_s=0.0), "cos_alpha_s"),
        (dict(cos_beta_s=1.2), "cos_beta_s"),
    ],
)
def test_splash_parameters_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        S.SplashParameters(**kwargs)


def test_default_coefficients_are_the_dem_fit_and_named_sets_selectable():
    # the default is the DEM fit (issue 10); the placeholders stay selectable and labelled
    assert DEFAULT_SET == "dem_titan"
    assert S.SplashCoefficients() == S.SplashCoefficients.named("dem_titan")
    prov = S.SplashCoefficients.named("provisional")
    assert (prov.mu, prov.a, prov.b) == (0.13, 0.020, 1.0)
    assert prov.provisional is True and "provisional" in prov.source
    assert COEF == S.SplashCoefficients.named("dem_titan") and COEF != prov
    assert set(S.SPLASH_COEFFICIENT_SETS) == {"provisional", *COEFFICIENT_FILES}
    for name, coeffs in S.SPLASH_COEFFICIENT_SETS.items():
        assert S.SplashCoefficients.named(name) is coeffs
        if name != "provisional":  # a shipped DEM fit carries its file and reproduce command
            assert COEFFICIENT_FILES[name] in coeffs.source and "Reproduce:" in coeffs.source
    # the shipped DEM fit is labelled provisional exactly when its campaign is smaller than issue 10 asks
    # (beds of 20 x 10 <d>, 12 <d> deep, 2 beds, 10 impacts per cell over v_i 0.1-3 m/s, two angles, three F_phi)
    dem = S.SplashCoefficients.named("dem_titan")
    assert dem != prov and ("PROVISIONAL" in dem.source) == dem.provisional
    meta = coefficient_values("dem_titan")
    camp = meta["campaign_command"].split()
    def opt(name, n=1):
        i = camp.index(name)
        return [float(x) for x in camp[i + 1: i + 1 + n]]
    full = (opt("--bed-size", 2) == [20.0, 10.0] and opt("--bed-depth") == [12.0] and opt("--n-beds")[0] >= 2
            and opt("--n-impacts")[0] >= 10 and min(opt("--v", 6)) <= 0.1 and max(opt("--v", 6)) >= 3.0
            and len(opt("--F-phi", 3)) == 3)
    assert dem.provisional is (not full), meta["campaign_command"]
    with pytest.raises(ValueError, match="provisional"):
        S.SplashCoefficients.named("nonexistent")
    with pytest.raises(ValueError, match="provisional"):
        coefficient_values("nonexistent")


def test_coefficient_file_round_trip_and_errors(tmp_path):
    good = tmp_path / "c.csv"
    good.write_text(
        "# name: dem_x\n# provisional: false\n# source: a test file\n# reproduce: titanflux dem fit x\n"
        "name,value,standard_error,unit,description\nmu,0.2,0.01,1,m\na,0.05,0.002,1,a\nb,0.7,0.1,1,b\n"
    )
    v = read_coefficient_file(good)
    assert (v["mu"], v["a"], v["b"], v["b_se"]) == (0.2, 0.05, 0.7, 0.1)
    assert v["name"] == "dem_x" and v["provisional"] is False and "Reproduce: titanflux dem fit x" in v["source"]
    c = S.SplashCoefficients(mu=v["mu"], a=v["a"], b=v["b"], provisional=v["provisional"], source=v["source"])
    assert S.mean_splash_speed(1.0, 250e-6, TITAN, c) != S.mean_splash_speed(1.0, 250e-6, TITAN)
    bad = tmp_path / "bad.csv"
    bad.write_text("name,value,standard_error,unit,description\nmu,0.2,0.01,1,m\na,0.05,0.002,1,a\n")
    with pytest.raises(ValueError, match="'b'"):
        read_coefficient_file(bad)
    with pytest.raises(ValueError, match="shipped coefficient set"):
        read_coefficient_file(shipped="nonexistent")


def test_coefficient_validation():
    for kwargs, match in ((dict(a=0.0), "a"), (dict(mu=-0.1), "mu"), (dict(b=-1.0), "b")):
        with pytest.raises(ValueError, match=match):
            S.SplashCoefficients(**kwargs)


# ---------------------------------------------------------------------------------------- bonds (S1)


def test_bond_energy_equals_2NcF2_over_piEd():
    for d, beta, E, Nc in [(300e-6, 0.02, 1e6, 3), (50e-6, 0.3, 2.3e6, 7), (1e-3, 1e-4, 0.7e6, 4)]:
        F = bonds.bond_strength(d, beta)
        phi = bonds.bond_energy(F, bonds.bond_stiffness(d, E), Nc)
        assert phi == pytest.approx(2 * Nc * F**2 / (math.pi * E * d), rel=1e-12)
        env = replace(TITAN, beta_splash=beta, E=E, N_c=Nc)
        assert S.cohesive_bond_energy(env, d) == pytest.approx(phi, rel=1e-12)


def test_magnitude_check_titan_300um():
    # physics.md 1.2: d = 300 um, beta = 20 mN/m, E = 1 MPa, N_c = 3, delta = 0.3
    env = _mono(TITAN, 300e-6)
    assert bonds.bond_stiffness(300e-6, env.E) == pytest.approx(236.0, rel=0.002)
    assert S.cohesive_bond_energy(env) == pytest.approx(2.3e-13, rel=0.01)
    # the physics.md magnitude check is for b = 1 (the provisional set)
    assert S.cohesive_speed_term(env, S.SplashCoefficients.named("provisional")) == pytest.approx(0.25, rel=0.01)
    assert S.strict_cohesive_sink(env) == pytest.approx(0.3 * 2.2918e-13, rel=1e-3)


def test_bond_input_errors():
    with pytest.raises(ValueError, match="d must be > 0"):
        bonds.bond_stiffness(0.0, 1e6)
    with pytest.raises(ValueError, match="E must be > 0"):
        bonds.bond_stiffness(1e-4, -1.0)
    with pytest.raises(ValueError, match="beta"):
        bonds.bond_strength(1e-4, -0.1)
    with pytest.raises(ValueError, match="k_n"):
        bonds.bond_energy(1e-6, 0.0, 3)


# -------------------------------------------------------------------------------------- size factors


def test_size_factors_against_a_lognormal_sample():
    c = 0.3
    G1, G2 = S.size_factors(c)
    s2 = math.log(1 + c * c)
    d = np.random.default_rng(7).lognormal(-0.5 * s2, math.sqrt(s2), 2_000_000)  # <d> = 1
    assert d.mean() == pytest.approx(1.0, rel=2e-3) and d.std() == pytest.approx(c, rel=5e-3)
    m = d**3
    assert G1 == pytest.approx(m.mean(), rel=0.01)
    assert G2 == pytest.approx(m.std() / m.mean(), rel=0.02)
    assert S.size_factors(0.0) == (1.0, 0.0)


def test_mean_grain_mass_is_the_lognormal_mean():
    c = TITAN.sigma_d_rel
    s2 = math.log(1 + c * c)
    mu_ln = math.log(TITAN.d_mean) - 0.5 * s2
    d3 = math.exp(3 * mu_ln + 4.5 * s2)  # <d^3> of a lognormal
    assert S.mean_grain_mass(TITAN) == pytest.approx(math.pi * TITAN.rho_p * d3 / 6, rel=1e-12)
    assert S.mean_grain_mass(_mono(TITAN)) == pytest.approx(TITAN.grain_mass, rel=1e-12)


# --------------------------------------------------------------------------------------- <v_s> (S3)


def _coh(env):
    """Cohesive S3 term written out: b sqrt(2 (1 - delta) phi / (<m> g <d>)) with phi at <d>."""
    d = env.d_mean
    phi = 2 * env.N_c * (env.beta_splash * d) ** 2 / (math.pi * env.E * d)
    return math.sqrt(2 * (1 - env.delta) * phi / (S.mean_grain_mass(env) * env.g * d))


@pytest.mark.parametrize("env", [TITAN, EARTH, _mono(TITAN)], ids=["titan", "earth", "titan-mono"])
def test_splash_speed_limits(env):
    sgd = math.sqrt(env.g * env.d_mean)
    d_i = 1.3 * env.d_mean
    ratio = (d_i**3 * math.pi * env.rho_p / 6) / S.mean_grain_mass(env)
    # small v_i: linear, mu (m_i/<m>) v_i + cohesion
    v = 1e-7
    assert S.mean_splash_speed(v, d_i, env) == pytest.approx(COEF.mu * ratio * v + COEF.b * _coh(env) * sgd, rel=1e-6)
    # large v_i: saturation at (mu/a) sqrt(g<d>) + cohesion
    assert S.mean_splash_speed(1e6, d_i, env) == pytest.approx((COEF.mu / COEF.a + COEF.b * _coh(env)) * sgd, rel=1e-9)
    # mu -> 0: only the cohesive term is left, at every impact speed
    no_mu = S.SplashCoefficients(mu=0.0)
    v = np.array([0.0, 0.1, 1.0, 10.0])
    np.testing.assert_allclose(S.mean_splash_speed(v, d_i, env, no_mu), COEF.b * _coh(env) * sgd, rtol=1e-12)


def test_cohesive_term_vanishes_for_loose_earth_sand():
    assert S.cohesive_speed_term(EARTH) == 0.0
    assert S.mean_splash_speed(0.0, EARTH.d_mean, EARTH) == 0.0


def test_monodisperse_reduces_to_eq3():
    env = _mono(TITAN, 300e-6)
    d = env.d_mean
    m = math.pi * env.rho_p * d**3 / 6
    sgd = math.sqrt(env.g * d)
    phi = 2 * env.N_c * (env.beta_splash * d) ** 2 / (math.pi * env.E * d)
    v = np.linspace(0.0, 5.0, 11)
    coh = COEF.b * math.sqrt(2 * (1 - env.delta) * phi / (m * env.g * d))
    eq3 = sgd * ((COEF.mu / COEF.a) * (1 - np.exp(-COEF.a * v / sgd)) + coh)
    np.testing.assert_allclose(S.mean_splash_speed(v, d, env), eq3, rtol=1e-12)
    np.testing.assert_allclose(S.mean_splash_speed_monodisperse(v, env), eq3, rtol=1e-12)
    # the polydisperse bed differs (larger <m>)
    poly = S.mean_splash_speed(v[1:], TITAN.d_mean, TITAN)
    assert not np.allclose(poly, S.mean_splash_speed_monodisperse(v[1:], TITAN))


# ----------------------------------------------------------------------------------------------- S9


def test_rebound_probability_limits():
    assert S.rebound_probability(0.0) == 0.0
    assert S.rebound_probability(1e3) == pytest.approx(0.96, rel=1e-15)
    h = 1e-8
    assert S.rebound_probability(h) / h == pytest.approx(0.96 * 2.0, rel=1e-6)  # gamma = 2 s/m
    assert S.rebound_probability(h, model="kok2009") / h == pytest.approx(0.96, rel=1e-6)
    v = np.linspace(0, 5, 21)
    np.testing.assert_allclose(S.rebound_probability(v, model="kok2009"), S.rebound_probability(v / 2), rtol=1e-14)
    assert S.rebound_probability(0.5) == pytest.approx(0.96 * (1 - math.exp(-1.0)), rel=1e-14)
    with pytest.raises(ValueError, match="rebound model"):
        S.rebound_probability(1.0, model="comsalt")
    with pytest.raises(ValueError, match="v_i"):
        S.rebound_probability(-1.0)


# ------------------------------------------------------------------------------------- N_s (S4-S8)


def test_monodisperse_numbers_equal_physics_md_1_3():
    env = _mono(TITAN)
    v = np.array([0.05, 0.3, 1.0, 3.0])
    a = np.array([0.1, A12, 0.5, 1.2])
    res = S.splash_number(v, env.d_mean, a, env)
    vs = S.mean_splash_speed_monodisperse(v, env)
    pr = 0.96 * (1 - np.exp(-2 * v))
    n_e = (1 - pr * 0.30 - 0.67) * v**2 / (2 * vs**2)
    n_m = (1 - pr * 0.50 - 0.40) * v * np.cos(a) / (vs * 0.80 * 0.97)
    np.testing.assert_allclose(res.N_E, n_e, rtol=1e-12)
    np.testing.assert_allclose(res.N_M, n_m, rtol=1e-12)
    p_rise = EJ.rise_probability(vs, math.sqrt(2 * env.g * env.d_mean), EJ.truncated_exponential_scale(0.80))
    np.testing.assert_allclose(res.N_s, p_rise * np.minimum(n_e, n_m), rtol=1e-12)
    np.testing.assert_allclose(res.P_rise, p_rise, rtol=1e-12)
    off = S.splash_number(v, env.d_mean, a, env, rise_cutoff=False)
    np.testing.assert_allclose(off.N_s, np.minimum(n_e, n_m), rtol=1e-12)
    assert np.all(off.P_rise == 1.0)
    np.testing.assert_allclose(res.P_r, pr, rtol=1e-12)
    np.testing.assert_array_equal(res.energy_limited, n_e <= n_m)


def test_polydisperse_numbers_written_out():
    env = TITAN
    c = env.sigma_d_rel
    G2 = math.sqrt((1 + c * c) ** 9 - 1)
    v, d_i = 0.7, 1.4 * env.d_mean
    res = S.splash_number(v, d_i, A12, env)
    ratio = math.pi * env.rho_p * d_i**3 / 6 / S.mean_grain_mass(env)
    vs = float(S.mean_splash_speed(v, d_i, env))
    pr = 0.96 * (1 - math.exp(-2 * v))
    n_e = (1 - pr * 0.3 - 0.67) * ratio * v**2 / (2 * vs**2 * (1 + math.sqrt(5) * -0.3 * G2))
    n_m = (1 - pr * 0.5 - 0.4) * ratio * v * math.cos(A12) / (vs * (1 + -0.4 * G2) * 0.8 * 0.97)
    assert res.N_E == pytest.approx(n_e, rel=1e-12)
    assert res.N_M == pytest.approx(n_m, rel=1e-12)


def test_negative_correlations_raise_N():
    v = np.linspace(0.05, 5, 30)
    base = S.splash_number(v, TITAN.d_mean, A12, TITAN)
    zero = S.splash_number(v, TITAN.d_mean, A12, TITAN, replace(PAR, r_e=0.0, r_m=0.0))
    assert np.all(base.N_E > zero.N_E) and np.all(base.N_M > zero.N_M) and np.all(base.N_s > zero.N_s)
    # and on a monodisperse bed they have no effect (G2 = 0)
    m = _mono(TITAN)
    np.testing.assert_array_equal(
        S.splash_number(v, m.d_mean, A12, m).N_s,
        S.splash_number(v, m.d_mean, A12, m, replace(PAR, r_e=0.0, r_m=0.0)).N_s,
    )


def test_cohesive_energy_sink_lowers_N_E():
    E_c = S.strict_cohesive_sink(TITAN)
    v = np.array([0.05, 0.5, 2.0])
    off = S.splash_number(v, TITAN.d_mean, A12, TITAN)
    on = S.splash_number(v, TITAN.d_mean, A12, TITAN, E_c=E_c)
    # N_E = f_E m_i v^2 / (<m v^2> + 2 E_c): 1/N_E grows by 2 E_c / (f_E m_i v^2)
    m_i = TITAN.grain_mass
    f_e = 1 - off.P_r * 0.3 - 0.67
    np.testing.assert_allclose(1 / on.N_E, 1 / off.N_E + 2 * E_c / (f_e * m_i * v**2), rtol=1e-10)
    np.testing.assert_array_equal(on.N_M, off.N_M)


def test_broadcasting_and_scalars():
    res = S.splash_number(np.array([0.1, 1.0, 2.0])[:, None], np.array([200e-6, 250e-6, 300e-6, 350e-6]), A12, TITAN)
    assert res.N_s.shape == (3, 4) and res.v_s.shape == (3, 4)
    scalar = S.splash_number(1.0, 250e-6, A12, TITAN)
    assert np.ndim(scalar.N_s) == 0 and float(scalar.N_s) == pytest.approx(res.N_s[1, 1])
    assert S.splash_number(0.0, 250e-6, A12, EARTH).N_s == 0.0


# ------------------------------------------------------------------ one-diameter cut-off and angle laws


def test_angle_law_helpers():
    for mean in (math.radians(40), math.radians(60), 0.2, 3.0):
        for amax in (math.pi / 2, math.pi):
            num = quad(lambda x: math.cos(x) * math.exp(-x / mean), 0, amax)[0]
            den = quad(lambda x: math.exp(-x / mean), 0, amax)[0]
            assert EJ.truncated_exponential_mean_cos(mean, alpha_max=amax) == pytest.approx(num / den, rel=1e-10)
    assert EJ.truncated_exponential_mean_cos(math.radians(60)) == pytest.approx(0.757, abs=5e-4)
    assert EJ.truncated_exponential_mean_cos(math.radians(60), alpha_max=math.pi) == pytest.approx(0.527, abs=5e-4)
    assert math.degrees(S.ejection_angle_scale(PAR)) == pytest.approx(42.1, abs=0.05)
    for mean in (math.radians(40), math.radians(60), 0.3, 2.0):
        assert EJ.truncated_exponential_scale(EJ.truncated_exponential_mean_cos(mean)) == pytest.approx(mean, rel=1e-9)
    assert EJ.truncated_exponential_scale(2 / math.pi) == math.inf
    th = EJ.truncated_exponential_scale(0.3)  # below 2/pi: density increasing towards the vertical
    assert th < 0
    num = quad(lambda x: math.cos(x) * math.exp(-x / th), 0, math.pi / 2)[0]
    den = quad(lambda x: math.exp(-x / th), 0, math.pi / 2)[0]
    assert num / den == pytest.approx(0.3, rel=1e-9)
    for bad in (1.0, 0.0, "0.8"):
        with pytest.raises(ValueError, match="mean_cos"):
            EJ.truncated_exponential_scale(bad)


@pytest.mark.parametrize("theta, amax", [(EJ.truncated_exponential_scale(0.8), math.pi / 2), (math.radians(60), math.pi),
                                         (math.inf, math.pi / 2), (-0.5, math.pi / 2)])
def test_rise_probability_against_quadrature_and_monte_carlo(theta, amax):
    v_rise = 0.05
    vs = np.array([0.0, 0.005, 0.02, 0.1, 1.0, 100.0])
    got = EJ.rise_probability(vs, v_rise, theta, alpha_max=amax)
    lam = 0.0 if math.isinf(theta) else 1 / theta
    den = quad(lambda a: math.exp(-lam * a), 0, amax)[0]
    for k, m in enumerate(vs):
        if m == 0:
            assert got[k] == 0.0
            continue
        num = quad(lambda a: math.exp(-lam * a) * math.exp(-v_rise / (m * max(math.sin(a), 1e-300))), 0, amax,
                   limit=200)[0]
        assert got[k] == pytest.approx(num / den, rel=5e-5, abs=1e-12)  # documented accuracy 1e-4
    rng = np.random.default_rng(1)
    u = rng.random(400_000)
    a = amax * u if lam == 0 else -np.log1p(-u * -math.expm1(-lam * amax)) / lam
    v = rng.exponential(0.1, u.size)
    assert np.mean(v * np.sin(a) >= v_rise) == pytest.approx(float(EJ.rise_probability(0.1, v_rise, theta, alpha_max=amax)), abs=0.003)
    assert 0.0 < got[2] < got[3] < got[4] < got[5] <= 1.0 and got[5] > 0.99


@pytest.mark.parametrize("env", [EARTH, TITAN, _mono(EARTH), replace(TITAN, beta_splash=0.0)], ids=["earth", "titan", "earth-mono", "titan-loose"])
def test_splashed_number_vanishes_with_the_impact_speed(env):
    """Hardening issue: without the one-diameter cut-off N_s tends to a positive constant as v_i -> 0 (about 9
    for the Earth preset); with it (the default) N_s -> 0 and is small below a few sqrt(g d)."""
    v = np.array([1e-4, 1e-3, 1e-2])
    off = S.splash_number(v, env.d_mean, A12, env, rise_cutoff=False)
    on = S.splash_number(v, env.d_mean, A12, env)
    assert on.N_s[0] < 1e-6 and np.all(np.diff(on.N_s) >= 0)
    assert np.all(on.N_s <= off.N_s)
    if env.beta_splash == 0:
        assert off.N_s[0] > 1.0  # the defect the cut-off removes: a positive limit
    if env is EARTH:
        # the figure the hardening issue reported, with the coefficients of that time (the placeholders)
        prov = S.SplashCoefficients.named("provisional")
        old = S.splash_number(v, env.d_mean, A12, env, coeffs=prov, rise_cutoff=False)
        assert old.N_s[1] == pytest.approx(9.1, abs=0.1)
    sgd = math.sqrt(env.g * env.d_mean)
    assert float(S.splash_number(sgd, env.d_mean, A12, env).N_s) < 0.05


# ------------------------------------------------------------------------ correlation clipping (10.4)


def test_correlation_bound_is_the_countermonotone_correlation():
    c = 0.4
    lo_e, lo_m = S.correlation_lower_bounds(c)
    sigma = 3 * math.sqrt(math.log(1 + c * c))
    u = (np.arange(400_000) + 0.5) / 400_000
    m = np.exp(sigma * norm.ppf(u))  # increasing in u
    v = -np.log(u)  # exponential quantile at 1 - u: decreasing in u
    assert lo_e == pytest.approx(np.corrcoef(m, v * v)[0, 1], abs=0.01)
    assert lo_m == pytest.approx(np.corrcoef(m, v)[0, 1], abs=0.01)
    _, G2 = S.size_factors(c)
    assert 1 + math.sqrt(5) * lo_e * G2 > 0 and 1 + lo_m * G2 > 0


def test_infeasible_correlations_are_clipped_with_a_warning():
    wide = replace(TITAN, d_std=0.5 * TITAN.d_mean)
    with pytest.warns(S.CorrelationClipWarning, match="clipped"):
        res = S.splash_number(np.array([0.1, 1.0, 5.0]), wide.d_mean, A12, wide)
    assert np.all(np.isfinite(res.N_s)) and np.all(res.N_s > 0)
    lo_e, lo_m = S.correlation_lower_bounds(0.5)
    with pytest.warns(S.CorrelationClipWarning):
        assert S.clip_correlations(-0.3, -0.4, 0.5) == (lo_e, lo_m)
    # the presets' spread admits Table S1's correlations: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        S.splash_number(1.0, TITAN.d_mean, A12, TITAN)
        S.splash_number(1.0, EARTH.d_mean, A12, EARTH)
        assert S.clip_correlations(-0.3, -0.4, TITAN.sigma_d_rel) == (-0.3, -0.4)


# ------------------------------------------------------------------------------------- properties

envs = st.sampled_from([TITAN, EARTH, _mono(TITAN), replace(TITAN, beta_splash=0.3)])


@given(
    env=envs,
    v=st.floats(0.0, 30.0),
    dv=st.floats(0.0, 10.0),
    d_i=st.floats(30e-6, 2e-3),
    a=st.floats(1e-3, math.pi / 2),
)
def test_property_N_finite_nonnegative_and_vs_monotone(env, v, dv, d_i, a):
    res = S.splash_number(v, d_i, a, env)
    for x in (res.N_s, res.N_E, res.N_M):
        assert np.isfinite(x) and x >= 0
    assert res.N_s <= res.N_E and res.N_s <= res.N_M
    assert 0.0 <= res.P_rise <= 1.0
    vs1 = S.mean_splash_speed(v, d_i, env)
    vs2 = S.mean_splash_speed(v + dv, d_i, env)
    assert vs2 >= vs1
    if v > 0:
        assert vs1 > 0


# ------------------------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    "args, match",
    [
        ((-0.1, 250e-6, A12), "v_i must be >= 0"),
        ((np.nan, 250e-6, A12), "v_i contains NaN"),
        ((np.inf, 250e-6, A12), "v_i contains infinite"),
        ((1.0, 0.0, A12), "d_i must be > 0"),
        ((1.0, [250e-6, np.nan], A12), "d_i contains NaN"),
        ((1.0, 250e-6, 0.0), "alpha_i must lie in"),
        ((1.0, 250e-6, 1.6), "alpha_i must lie in"),
        ((np.ones(3), np.ones(2) * 2e-4, A12), "do not broadcast"),
        ((1.0, 250e-6, "steep"), "alpha_i must be numeric"),
    ],
)
def test_splash_number_value_errors(args, match):
    with pytest.raises(ValueError, match=match):
        S.splash_number(*args, TITAN)


def test_other_value_errors():
    with pytest.raises(ValueError, match="env"):
        S.splash_number(1.0, 250e-6, A12, "titan")
    with pytest.raises(ValueError, match="rebound model"):
        S.splash_number(1.0, 250e-6, A12, TITAN, rebound_model="x")
    with pytest.raises(ValueError, match="E_c"):
        S.splash_number(1.0, 250e-6, A12, TITAN, E_c=-1.0)
    with pytest.raises(ValueError, match="v_i"):
        S.mean_splash_speed(-1.0, 250e-6, TITAN)
    with pytest.raises(ValueError, match="c "):
        S.size_factors(-0.1)
