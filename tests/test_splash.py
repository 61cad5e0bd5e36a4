"""Tests of titanflux.splash: cohesive splash model (S1, S3, S9, S4-S8) and the S3 sampler."""

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.stats import norm

from titanflux import splash as S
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


def test_coefficients_are_provisional_placeholders():
    assert (COEF.mu, COEF.a, COEF.b) == (0.13, 0.020, 1.0)
    assert COEF.provisional is True
    assert "provisional" in COEF.source
    for kwargs, match in ((dict(a=0.0), "a"), (dict(mu=-0.1), "mu"), (dict(b=-1.0), "b")):
        with pytest.raises(ValueError, match=match):
            S.SplashCoefficients(**kwargs)


# ---------------------------------------------------------------------------------------- bonds (S1)


def test_bond_energy_equals_2NcF2_over_piEd():
    for d, beta, E, Nc in [(300e-6, 0.02, 1e6, 3), (50e-6, 0.3, 2.3e6, 7), (1e-3, 1e-4, 0.7e6, 4)]:
        F = S.bond_strength(d, beta)
        phi = S.bond_energy(F, S.bond_stiffness(d, E), Nc)
        assert phi == pytest.approx(2 * Nc * F**2 / (math.pi * E * d), rel=1e-12)
        env = replace(TITAN, beta_splash=beta, E=E, N_c=Nc)
        assert S.cohesive_bond_energy(env, d) == pytest.approx(phi, rel=1e-12)


def test_magnitude_check_titan_300um():
    # physics.md 1.2: d = 300 um, beta = 20 mN/m, E = 1 MPa, N_c = 3, delta = 0.3
    env = _mono(TITAN, 300e-6)
    assert S.bond_stiffness(300e-6, env.E) == pytest.approx(236.0, rel=0.002)
    assert S.cohesive_bond_energy(env) == pytest.approx(2.3e-13, rel=0.01)
    assert S.cohesive_speed_term(env) == pytest.approx(0.25, rel=0.01)
    assert S.strict_cohesive_sink(env) == pytest.approx(0.3 * 2.2918e-13, rel=1e-3)


def test_bond_input_errors():
    with pytest.raises(ValueError, match="d must be > 0"):
        S.bond_stiffness(0.0, 1e6)
    with pytest.raises(ValueError, match="E must be > 0"):
        S.bond_stiffness(1e-4, -1.0)
    with pytest.raises(ValueError, match="beta"):
        S.bond_strength(1e-4, -0.1)
    with pytest.raises(ValueError, match="k_n"):
        S.bond_energy(1e-6, 0.0, 3)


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
    assert S.mean_splash_speed(v, d_i, env) == pytest.approx(COEF.mu * ratio * v + _coh(env) * sgd, rel=1e-6)
    # large v_i: saturation at (mu/a) sqrt(g<d>) + cohesion
    assert S.mean_splash_speed(1e6, d_i, env) == pytest.approx((COEF.mu / COEF.a + _coh(env)) * sgd, rel=1e-9)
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
    np.testing.assert_allclose(res.N_s, np.minimum(n_e, n_m), rtol=1e-12)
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


# ------------------------------------------------------------------------------------- sampler (S3)


def test_angle_law_helpers():
    for mean in (math.radians(40), math.radians(60), 0.2, 3.0):
        num = quad(lambda x: math.cos(x) * math.exp(-x / mean), 0, math.pi / 2)[0]
        den = quad(lambda x: math.exp(-x / mean), 0, math.pi / 2)[0]
        assert S.truncated_exponential_mean_cos(mean) == pytest.approx(num / den, rel=1e-10)
    for target in (0.97, 0.8, 0.41, 0.1):
        w = S.azimuth_half_width(target)
        assert math.sin(w) / w == pytest.approx(target, rel=1e-10)
    assert S.azimuth_half_width(1.0) == 0.0


def test_sampler_closed_form_is_splash_number_with_the_samplers_parameters():
    a = np.array([0.15, A12, 0.6, 1.2])
    v = np.array([0.05, 0.4, 1.5, 4.0])
    e_r, m_r = S.rebound_means(a)
    got = S.sampler_splash_number(v, TITAN.d_mean, a, TITAN, correlated=False)
    for k in range(a.size):
        p = replace(PAR, eps_r=float(e_r[k]), mu_r=float(m_r[k]), r_e=0.0, r_m=0.0,
                    cos_alpha_s=S.truncated_exponential_mean_cos(math.radians(60)))
        ref = S.splash_number(v[k], TITAN.d_mean, a[k], TITAN, p)
        assert got.N_E[k] == pytest.approx(ref.N_E, rel=1e-12)
        assert got.N_M[k] == pytest.approx(ref.N_M, rel=1e-12)


def test_sampler_is_reproducible():
    v = np.linspace(0.05, 3, 200)
    a = S.sample_splash(v, TITAN.d_mean, A12, TITAN, np.random.default_rng(42))
    b = S.sample_splash(v, TITAN.d_mean, A12, TITAN, np.random.default_rng(42))
    c = S.sample_splash(v, TITAN.d_mean, A12, TITAN, np.random.default_rng(43))
    for name in ("rebound", "v_r", "n_ejecta", "d_s", "v_s", "alpha_s", "beta_s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.v_s[:50], c.v_s[:50])
    assert a.offsets[-1] == a.d_s.size == a.n_ejecta.sum()
    assert a.impact_index.size == a.d_s.size
    k = int(np.argmax(a.n_ejecta))
    assert a.ejecta(k)[0].size == a.n_ejecta[k]


N_IMPACTS = 20_000
#: Stated tolerance of the sampler / closed-form agreement (physics.md 10.4): 3 % (about 5 standard errors).
TOL = 0.03


@pytest.mark.parametrize(
    "env, speeds",
    [(TITAN, [0.02, 0.05, 0.1, 0.3, 0.8, 2.0, 5.0]), (EARTH, [0.3, 1.0, 3.0, 6.0])],
    ids=["titan", "earth"],
)
def test_sampler_mean_agrees_with_closed_form(env, speeds):
    """Mean ejecta number of the S3 sampler ('expected' budget, 'reserve' last-grain rule) equals the closed
    form of its own laws (sampler_splash_number) within TOL over a range of impact speeds, both where
    energy and where momentum binds."""
    rng = np.random.default_rng(2022)
    limited = set()
    for v in speeds:
        smp = S.sample_splash(np.full(N_IMPACTS, v), env.d_mean, A12, env, rng)
        cf = S.sampler_splash_number(v, env.d_mean, A12, env)
        assert smp.n_ejecta.mean() == pytest.approx(float(cf.N_s), rel=TOL), v
        limited.add(bool(cf.energy_limited))
        # Wald: the binding budget is spent in expectation
        spent = smp.energy_spent if cf.energy_limited else smp.momentum_spent
        budget = smp.energy_budget if cf.energy_limited else smp.momentum_budget
        assert spent.mean() == pytest.approx(budget.mean(), rel=0.05)
    if env is TITAN:
        assert limited == {True, False}  # both regimes are covered


def test_sampler_with_cohesive_sink_and_mixed_impacts():
    E_c = 5 * S.strict_cohesive_sink(TITAN)
    rng = np.random.default_rng(5)
    v = rng.uniform(0.05, 3.0, 40_000)
    a = rng.uniform(0.1, 1.0, v.size)
    d = rng.uniform(150e-6, 400e-6, v.size)
    smp = S.sample_splash(v, d, a, TITAN, rng, E_c=E_c)
    cf = S.sampler_splash_number(v, d, a, TITAN, E_c=E_c)
    assert smp.n_ejecta.mean() == pytest.approx(cf.N_s.mean(), rel=TOL)


def test_sampler_distributions():
    rng = np.random.default_rng(11)
    v = 1.0
    smp = S.sample_splash(np.full(N_IMPACTS, v), TITAN.d_mean, A12, TITAN, rng)
    n = N_IMPACTS
    p = float(S.rebound_probability(v))
    assert abs(smp.rebound.mean() - p) < 4 * math.sqrt(p * (1 - p) / n)
    # rebound law: caps S12a-b hold, and the mean fractions are those of rebound_means
    r = smp.rebound
    assert np.all(smp.v_r[r] * np.cos(smp.alpha_r[r]) <= v * math.cos(A12) * (1 - PAR.mu_f) * (1 + 1e-12))
    assert np.all(smp.v_r[r] ** 2 <= v * v * (1 - PAR.eps_f) * (1 + 1e-12))
    assert np.all((smp.alpha_r[r] > 0) & (smp.alpha_r[r] <= math.pi / 2))
    e_r, m_r = S.rebound_means(A12)
    assert smp.eps_r[r].mean() == pytest.approx(e_r, abs=4 * smp.eps_r[r].std() / math.sqrt(r.sum()))
    assert smp.mu_r[r].mean() == pytest.approx(m_r, abs=4 * smp.mu_r[r].std() / math.sqrt(r.sum()))
    assert np.all(smp.eps_r[~r] == 0) and np.all(smp.v_r[~r] == 0)
    # ejecta laws
    k = smp.d_s.size
    vs = float(S.mean_splash_speed(v, TITAN.d_mean, TITAN))
    assert smp.v_s.mean() == pytest.approx(vs, abs=4 * smp.v_s.std() / math.sqrt(k))
    assert np.all((smp.alpha_s > 0) & (smp.alpha_s <= math.pi / 2))
    assert np.cos(smp.alpha_s).mean() == pytest.approx(S.truncated_exponential_mean_cos(math.radians(60)), abs=0.005)
    assert np.cos(smp.beta_s).mean() == pytest.approx(PAR.cos_beta_s, abs=0.002)
    assert smp.d_s.mean() == pytest.approx(TITAN.d_mean, rel=0.01)
    assert smp.d_s.std() == pytest.approx(TITAN.d_std, rel=0.03)
    mono = S.sample_splash(np.full(100, v), 250e-6, A12, _mono(TITAN), rng)
    np.testing.assert_allclose(mono.d_s, 250e-6, rtol=1e-12)


def test_last_grain_and_budget_rules():
    # the documented magnitudes were measured with independent size and speed (correlated=False)
    rng = np.random.default_rng(8)
    v = np.full(N_IMPACTS, 0.8)
    strict = S.sample_splash(v, TITAN.d_mean, A12, TITAN, rng, last_grain="strict", budget="both", correlated=False)
    assert np.all(strict.energy_spent <= strict.energy_budget * (1 + 1e-12))
    assert np.all(strict.momentum_spent <= strict.momentum_budget * (1 + 1e-12))
    cf = float(S.sampler_splash_number(0.8, TITAN.d_mean, A12, TITAN, correlated=False).N_s)
    expected = S.sample_splash(v, TITAN.d_mean, A12, TITAN, rng, correlated=False)
    both = S.sample_splash(v, TITAN.d_mean, A12, TITAN, rng, budget="both", correlated=False)
    strict_expected = S.sample_splash(v, TITAN.d_mean, A12, TITAN, rng, last_grain="strict", correlated=False)
    # documented directions: 'both' counts fewer (E[min] < min E), 'strict' more (size-biased last grain)
    assert both.n_ejecta.mean() < 0.9 * cf < expected.n_ejecta.mean() < 1.1 * cf < strict_expected.n_ejecta.mean()


def test_sampler_value_errors():
    args = (np.ones(3), TITAN.d_mean, A12, TITAN)
    with pytest.raises(ValueError, match="rng"):
        S.sample_splash(*args, 42)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="last_grain"):
        S.sample_splash(*args, rng, last_grain="drop")
    with pytest.raises(ValueError, match="budget"):
        S.sample_splash(*args, rng, budget="energy")
    with pytest.raises(ValueError, match="max_ejecta"):
        S.sample_splash(np.full(3, 50.0), TITAN.d_mean, A12, TITAN, rng, max_ejecta=20)
    with pytest.raises(ValueError, match="alpha_s_mean"):
        S.sample_splash(*args, rng, alpha_s_mean=-1.0)
    with pytest.raises(ValueError, match="delta_eps"):
        S.sample_splash(*args, rng, delta_eps=0.7)
    with pytest.raises(ValueError, match="v_i must be >= 0"):
        S.sample_splash(-np.ones(3), TITAN.d_mean, A12, TITAN, rng)
    with pytest.raises(ValueError, match="alpha_i"):
        S.sample_splash(np.ones(3), TITAN.d_mean, 2.0, TITAN, rng)


# ------------------------------------------------------------- size-speed copula (physics.md 2.3, 10.4)

C_BED = TITAN.sigma_d_rel  # sigma_d/<d> = 0.261 (the Earth preset has the same spread)


def _tilted_moments_mc(c, rho, n, seed):
    """Independent Monte Carlo of <m v>/(<m><v>) and <m v^2>/(<m><v>^2) for the Gaussian copula (numpy/scipy)."""
    s = math.sqrt(math.log1p(c * c))
    rng = np.random.default_rng(seed)
    z1 = rng.standard_normal(n)
    z2 = rho * z1 + math.sqrt(1 - rho * rho) * rng.standard_normal(n)
    m = np.exp(3 * s * z1 - 4.5 * s * s)  # m/<m> of the lognormal bed
    v = -norm.logsf(z2)  # Exp(1) quantile of Phi(z2)
    return (m * v).mean(), (m * v * v).mean()


def test_copula_correlations_limits_and_monotonicity():
    assert S.copula_correlations(C_BED, 0.0) == (0.0, 0.0)
    assert S.copula_correlations(0.0, -0.7) == (0.0, 0.0)  # monodisperse: no mass variation
    # rho = -1 is the countermonotone coupling: the admissible bounds of the closed form
    lo_e, lo_m = S.correlation_lower_bounds(C_BED)
    r_e, r_m = S.copula_correlations(C_BED, -1.0)
    assert r_e == pytest.approx(lo_e, rel=1e-8) and r_m == pytest.approx(lo_m, rel=1e-8)
    rho = np.linspace(-1, 1, 9)
    r = np.array([S.copula_correlations(C_BED, float(x)) for x in rho])
    assert np.all(np.diff(r, axis=0) > 0)
    with pytest.raises(ValueError, match="rho"):
        S.copula_correlations(C_BED, 1.5)
    with pytest.raises(ValueError, match="c "):
        S.copula_correlations(-0.1, 0.0)


@pytest.mark.parametrize("rho", [-0.6051820618667031, 0.5])
def test_copula_correlations_against_monte_carlo(rho):
    _, G2 = S.size_factors(C_BED)
    mv, mv2 = _tilted_moments_mc(C_BED, rho, 4_000_000, 17)
    r_e, r_m = S.copula_correlations(C_BED, rho)
    # <m v> = <m><v>(1 + r_m G2), <m v^2> = 2 <m><v>^2 (1 + sqrt(5) r_e G2) (physics.md 2.3)
    assert (mv - 1) / G2 == pytest.approx(r_m, abs=0.005)
    assert (mv2 / 2 - 1) / (math.sqrt(5) * G2) == pytest.approx(r_e, abs=0.005)


def test_copula_rho_matches_table_s1_and_clips():
    rho = S.copula_rho(C_BED, PAR.r_m)
    r_e, r_m = S.copula_correlations(C_BED, rho)
    assert r_m == pytest.approx(PAR.r_m, abs=1e-10)
    # the one-parameter copula cannot also give Table S1's r_e: it implies a weaker one
    assert PAR.r_e < r_e < 0
    rho_e = S.copula_rho(C_BED, PAR.r_e, target="r_e")
    r_e2, r_m2 = S.copula_correlations(C_BED, rho_e)
    assert r_e2 == pytest.approx(PAR.r_e, abs=1e-10) and r_m2 < PAR.r_m and rho_e < rho
    assert S.copula_rho(0.0, -0.4) == 0.0 and S.copula_rho(C_BED, 0.0) == 0.0
    with pytest.warns(S.CorrelationClipWarning, match="clipped"):
        assert S.copula_rho(C_BED, -0.7) == -1.0
    with pytest.raises(ValueError, match="target"):
        S.copula_rho(C_BED, -0.4, target="r_x")


@given(c=st.floats(0.02, 0.6), u=st.floats(0.02, 0.98))
@settings(max_examples=20, deadline=None)
def test_property_copula_rho_inverts_copula_correlations(c, u):
    lo = S.copula_correlations(c, -1.0)[1]
    hi = S.copula_correlations(c, 1.0)[1]
    r = lo + u * (hi - lo)
    assert S.copula_correlations(c, S.copula_rho(c, r))[1] == pytest.approx(r, abs=1e-9)


def test_exponential_score_is_the_exponential_quantile():
    z = np.concatenate([np.linspace(-30, 60, 901), [34.999, 35.0, 35.001]])
    got = np.array([S._exp_score(float(x)) for x in z])
    np.testing.assert_allclose(got, -norm.logsf(z), rtol=1e-11)


def test_sampler_ejecta_have_the_copula_marginals_and_correlations():
    rng = np.random.default_rng(21)
    v = 3.0
    _, G2 = S.size_factors(C_BED)
    m_mean = S.mean_grain_mass(TITAN)
    vs = float(S.mean_splash_speed(v, TITAN.d_mean, TITAN))
    for correlated in (True, False):
        smp = S.sample_splash(np.full(40_000, v), TITAN.d_mean, A12, TITAN, rng, correlated=correlated)
        assert smp.d_s.size > 150_000
        # exact marginals: lognormal d (<d>, sigma_d) and exponential v (<v_s>)
        assert smp.d_s.mean() == pytest.approx(TITAN.d_mean, rel=0.005)
        assert smp.d_s.std() == pytest.approx(TITAN.d_std, rel=0.02)
        assert smp.v_s.mean() == pytest.approx(vs, rel=0.01)
        assert smp.v_s.std() == pytest.approx(vs, rel=0.02)
        m = S.grain_mass(smp.d_s, TITAN.rho_p) / m_mean
        u = smp.v_s / vs
        r_m = ((m * u).mean() - 1) / G2
        r_e = ((m * u * u).mean() / 2 - 1) / (math.sqrt(5) * G2)
        want_e, want_m = S.copula_correlations(C_BED, S.copula_rho(C_BED, PAR.r_m)) if correlated else (0, 0)
        assert r_m == pytest.approx(want_m, abs=0.02)
        assert r_e == pytest.approx(want_e, abs=0.03)


def test_truncated_exponential_scale():
    for mean in (math.radians(40), math.radians(60), 0.3, 2.0):
        th = S.truncated_exponential_scale(S.truncated_exponential_mean_cos(mean))
        assert th == pytest.approx(mean, rel=1e-9)
    assert S.truncated_exponential_scale(2 / math.pi) == math.inf  # uniform law
    # a mean cosine below 2/pi needs a density increasing towards the vertical (negative scale)
    th = S.truncated_exponential_scale(0.3)
    assert th < 0
    num = quad(lambda x: math.cos(x) * math.exp(-x / th), 0, math.pi / 2)[0]
    den = quad(lambda x: math.exp(-x / th), 0, math.pi / 2)[0]
    assert num / den == pytest.approx(0.3, rel=1e-9)
    for bad in (1.0, 0.0, "0.8"):
        with pytest.raises(ValueError, match="mean_cos"):
            S.truncated_exponential_scale(bad)


OPTIONS = [
    dict(),
    dict(correlated=False),
    dict(match_correlation="r_e"),
    dict(table_s1_means=True),
    dict(table_s1_means=True, match_correlation="r_e"),
]


@pytest.mark.parametrize("opts", OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()) or "default")
def test_sampler_closed_form_is_splash_number_with_sampler_parameters(opts):
    v = np.array([0.01, 0.05, 0.4, 1.5, 4.0])
    for env in (TITAN, EARTH, _mono(TITAN)):
        for a in (0.05, A12, 0.6, 1.2):
            p = S.sampler_parameters(a, env, **opts)
            assert (p.eps_f, p.mu_f, p.cos_beta_s) == (PAR.eps_f, PAR.mu_f, PAR.cos_beta_s)
            got = S.sampler_splash_number(v, env.d_mean, a, env, **opts)
            ref = S.splash_number(v, env.d_mean, a, env, p)
            np.testing.assert_allclose(got.N_E, ref.N_E, rtol=1e-12)
            np.testing.assert_allclose(got.N_M, ref.N_M, rtol=1e-12)
    p = S.sampler_parameters(A12, TITAN, **opts)
    e_r, m_r = S.rebound_means(A12)
    if opts.get("table_s1_means"):
        assert p.mu_r == pytest.approx(PAR.mu_r, abs=2e-4)
        assert p.cos_alpha_s == pytest.approx(PAR.cos_alpha_s, abs=1e-12)
    else:
        assert (p.eps_r, p.mu_r) == (pytest.approx(e_r, rel=1e-12), pytest.approx(m_r, rel=1e-12))
        assert p.cos_alpha_s == pytest.approx(S.truncated_exponential_mean_cos(math.radians(60)), rel=1e-12)
    assert p.eps_r == pytest.approx(PAR.eps_r, abs=1e-12)  # no cap binds at 12 deg
    target = "r_e" if opts.get("match_correlation") == "r_e" else "r_m"
    if opts.get("correlated", True):
        assert getattr(p, target) == pytest.approx(getattr(PAR, target), abs=1e-10)
    else:
        assert (p.r_e, p.r_m) == (0.0, 0.0)
    mono = S.sampler_parameters(A12, _mono(TITAN), **opts)
    assert (mono.r_e, mono.r_m) == (0.0, 0.0)  # a monodisperse bed has no mass variation to correlate


N_BIG = 50_000
#: impact speeds covering the energy-limited (Titan below ~0.025 m/s) and momentum-limited regimes
SPEEDS = [(TITAN, [0.012, 0.02, 0.05, 0.2, 0.8, 3.0]), (EARTH, [0.3, 1.0, 4.0])]


@pytest.mark.parametrize("opts", [dict(), dict(table_s1_means=True, match_correlation="r_e")], ids=["default", "table"])
def test_sampler_mean_is_splash_number_with_realised_parameters(opts):
    """physics.md 10.4: the sampler's mean ejecta number is splash_number evaluated with the parameters the
    sampler realises (sampler_parameters: its <cos alpha_s>, mean rebound eps_r and mu_r, and the copula's
    r_m and implied r_e), within TOL, on Titan and Earth, where energy and where momentum binds."""
    rng = np.random.default_rng(2024)
    limited = set()
    for env, speeds in SPEEDS:
        p = S.sampler_parameters(A12, env, **opts)
        for v in speeds:
            smp = S.sample_splash(np.full(N_BIG, v), env.d_mean, A12, env, rng, **opts)
            ref = S.splash_number(v, env.d_mean, A12, env, p)
            assert smp.n_ejecta.mean() == pytest.approx(float(ref.N_s), rel=TOL), (env, v)
            limited.add(bool(ref.energy_limited))
    assert limited == {True, False}


def test_default_sampler_versus_plain_table_s1():
    """How far the default sampler is from splash_number with plain Table S1 parameters, and why
    (documented in sample_splash): where energy binds the copula's implied r_e is weaker than -0.30;
    where momentum binds the rebound keeps less momentum (mean mu_r 0.45 at 12 deg, not 0.50) and
    <cos alpha_s> of the truncated 60 deg law is 0.757, not 0.80; eps_r (0.30) and r_m are exact."""
    rng = np.random.default_rng(99)
    _, G2 = S.size_factors(C_BED)
    r_e, r_m = S.copula_correlations(C_BED, S.copula_rho(C_BED, PAR.r_m))
    e_r, m_r = S.rebound_means(A12)
    assert e_r == pytest.approx(PAR.eps_r, abs=1e-12) and r_m == pytest.approx(PAR.r_m, abs=1e-10)
    cos_s = S.truncated_exponential_mean_cos(math.radians(60))
    energy_factor = (1 + math.sqrt(5) * PAR.r_e * G2) / (1 + math.sqrt(5) * r_e * G2)
    assert energy_factor < 0.9  # energy-limited sampler well below plain Table S1
    ratios = []
    for env, speeds in SPEEDS:
        for v in speeds:
            plain = S.splash_number(v, env.d_mean, A12, env)
            smp = S.sample_splash(np.full(N_BIG, v), env.d_mean, A12, env, rng)
            ratio = smp.n_ejecta.mean() / float(plain.N_s)
            if plain.energy_limited:
                assert ratio == pytest.approx(energy_factor, rel=TOL), v
            else:
                pr = float(plain.P_r)
                explained = (1 - pr * m_r - PAR.mu_f) / (1 - pr * PAR.mu_r - PAR.mu_f) * PAR.cos_alpha_s / cos_s
                assert ratio == pytest.approx(explained, rel=TOL), v
                ratios.append((env is TITAN, v, ratio))
    # momentum-limited: above plain Table S1, more so at high speed (P_r -> 0.96)
    titan = [r for t, _, r in ratios if t]
    assert 1.0 < titan[0] < titan[-1] and titan[-1] > 1.3


def test_table_s1_means_realise_the_table_s1_means():
    rng = np.random.default_rng(5)
    for deg in (12, 45, 70):
        a = math.radians(deg)
        smp = S.sample_splash(np.full(N_IMPACTS, 2.0), TITAN.d_mean, a, TITAN, rng, table_s1_means=True)
        r = smp.rebound
        assert smp.mu_r[r].mean() == pytest.approx(PAR.mu_r, abs=1e-3 + 4 * smp.mu_r[r].std() / math.sqrt(r.sum()))
        assert np.all((smp.alpha_r[r] > 0) & (smp.alpha_r[r] <= math.pi / 2))
        assert np.cos(smp.alpha_s).mean() == pytest.approx(PAR.cos_alpha_s, abs=0.003)
        assert np.cos(smp.beta_s).mean() == pytest.approx(PAR.cos_beta_s, abs=0.002)
    # with every Table S1 mean realised, the sampler's mean is plain splash_number: with the copula matching
    # r_m where momentum binds and matching r_e where energy binds (one copula cannot match both)
    for env, speeds in SPEEDS:
        for v in speeds:
            plain = S.splash_number(v, env.d_mean, A12, env)
            target = "r_e" if plain.energy_limited else "r_m"
            smp = S.sample_splash(np.full(N_BIG, v), env.d_mean, A12, env, rng, table_s1_means=True,
                                  match_correlation=target)
            assert smp.n_ejecta.mean() == pytest.approx(float(plain.N_s), rel=TOL), (env, v)


def test_copula_option_errors():
    args = (np.ones(3), TITAN.d_mean, A12, TITAN, np.random.default_rng(0))
    with pytest.raises(ValueError, match="correlated"):
        S.sample_splash(*args, correlated="yes")
    with pytest.raises(ValueError, match="match_correlation"):
        S.sample_splash(*args, match_correlation="r_v")
    with pytest.raises(ValueError, match="table_s1_means"):
        S.sampler_splash_number(1.0, TITAN.d_mean, A12, TITAN, table_s1_means=1)
    with pytest.raises(ValueError, match="cos_alpha_s cannot be realised"):
        S.sample_splash(*args, replace(PAR, cos_alpha_s=1.0), table_s1_means=True)
    with pytest.raises(ValueError, match="scalar"):
        S.sampler_parameters(np.array([0.1, 0.2]), TITAN)
    with pytest.raises(ValueError, match="alpha_i"):
        S.sampler_parameters(0.0, TITAN)
    with pytest.raises(ValueError, match="env"):
        S.sampler_parameters(A12, "titan")
    wide = replace(TITAN, d_std=0.6 * TITAN.d_mean)  # r_m = -0.4 not realisable: clipped, with a warning
    with pytest.warns(S.CorrelationClipWarning):
        smp = S.sample_splash(np.full(200, 1.0), wide.d_mean, A12, wide, np.random.default_rng(1))
    assert smp.n_ejecta.sum() > 0


def test_copula_sampler_with_strict_and_both_rules_and_cohesive_sink():
    rng = np.random.default_rng(31)
    v = rng.uniform(0.01, 3.0, 20_000)
    E_c = 5 * S.strict_cohesive_sink(TITAN)
    strict = S.sample_splash(v, TITAN.d_mean, A12, TITAN, rng, last_grain="strict", budget="both", E_c=E_c)
    assert np.all(strict.energy_spent <= strict.energy_budget * (1 + 1e-12))
    assert np.all(strict.momentum_spent <= strict.momentum_budget * (1 + 1e-12))
    both = S.sample_splash(v, TITAN.d_mean, A12, TITAN, rng, budget="both", E_c=E_c)
    cf = S.sampler_splash_number(v, TITAN.d_mean, A12, TITAN, E_c=E_c)
    assert 0 < both.n_ejecta.mean() < cf.N_s.mean()  # E[min] < min E
    expected = S.sample_splash(v, TITAN.d_mean, A12, TITAN, rng, E_c=E_c)
    assert expected.n_ejecta.mean() == pytest.approx(cf.N_s.mean(), rel=TOL)
