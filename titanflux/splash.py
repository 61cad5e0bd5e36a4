"""Cohesive splash model (supplement S1, S3): splash speed, rebound, number of splashed grains, sampler.

Analytical path (the ensemble means of supplement S1; physics.md sections 1.2, 1.3, 2, 10.3-10.5)::

    k_n   = pi E d / 4                      bond stiffness (S1)
    F_phi = beta d                          bond strength (main-text eq. 2) [RECON, physics.md 1.1/10.2]
    phi   = N_c F_phi^2 / (2 k_n)           energy to break the N_c bonds of a grain (S1)
    <v_s>/sqrt(g<d>) = (mu/a) [1 - exp(-a (m_i/<m>) v_i/sqrt(g<d>))]
                       + b sqrt(2 (1 - delta) phi / (<m> g <d>))                         (S3)
    P_r   = 0.96 [1 - exp(-gamma v_i)],  gamma = 2 s/m (S9); 1 s/m for "kok2009"  (physics.md 10.5)
    N_E   = (1 - P_r eps_r - eps_f) (m_i/<m>) v_i^2 / (2 <v_s>^2 (1 + sqrt(5) r_e G2) + 2 E_c/<m>)
    N_M   = (1 - P_r mu_r - mu_f) (m_i/<m>) v_i cos(alpha_i) / (<v_s> (1 + r_m G2) <cos a_s> <cos b_s>)
    N_s   = min(N_E, N_M)                                 (S4-S8 [RECON], physics.md 2.2-2.3, 10.4)
    G1 = (1 + c^2)^3 = <d^3>/<d>^3,  G2 = sqrt((1 + c^2)^9 - 1) = sigma_m/<m>,  c = sigma_d/<d>

``<m> = (pi rho_p/6) <d^3> = (pi rho_p/6) <d>^3 G1`` is the mean grain mass of the lognormal bed and
``m_i = pi rho_p d_i^3/6`` the impactor mass. The monodisperse main-text eq. (3)-(5) is the case c = 0.

Stochastic path (supplement S3), :func:`sample_splash`: one rebound draw and a sequence of ejecta per
impact, compiled with numba and driven by a caller's ``numpy.random.Generator``. Its mean equals the
closed form of its own laws, :func:`sampler_splash_number` (physics.md 10.4); the docstring of
:func:`sample_splash` explains the budget and last-grain rules that make this exact and how the
sampler's laws differ from Table S1.

Coefficients mu, a, b of S3 are **provisional** placeholders (physics.md 10.3) until the project's DEM
fit replaces them; see :class:`SplashCoefficients`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal, NamedTuple

import numba
import numpy as np
from scipy.integrate import quad
from scipy.special import log_ndtr

from titanflux.environment import Environment

__all__ = [
    "SplashParameters",
    "SplashCoefficients",
    "SplashNumber",
    "SplashSample",
    "CorrelationClipWarning",
    "REBOUND_MODELS",
    "P_R_MAX",
    "bond_stiffness",
    "bond_strength",
    "bond_energy",
    "cohesive_bond_energy",
    "strict_cohesive_sink",
    "size_factors",
    "grain_mass",
    "mean_grain_mass",
    "cohesive_speed_term",
    "mean_splash_speed",
    "mean_splash_speed_monodisperse",
    "rebound_probability",
    "correlation_lower_bounds",
    "clip_correlations",
    "ejecta_numbers",
    "splash_number",
    "truncated_exponential_mean_cos",
    "azimuth_half_width",
    "rebound_means",
    "sampler_splash_number",
    "sample_splash",
]

#: Asymptotic rebound probability 0.96 of S9 (Anderson & Haff 1991; COMSALT) [V-seed, V-code].
P_R_MAX: float = 0.96
#: gamma of S9 [s m-1] by rebound model: "comola2022" = 2 as printed in S9 [V-seed];
#: "kok2009" = 1, COMSALT's original (Kok & Renno 2009) [V-code] (physics.md 10.5).
REBOUND_MODELS = MappingProxyType({"comola2022": 2.0, "kok2009": 1.0})

_DEG = math.pi / 180.0


class CorrelationClipWarning(UserWarning):
    """A requested mass-speed correlation is infeasible for the bed's size spread and was clipped."""


# ----------------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SplashParameters:
    """Parameters of the splash balances S4-S8: Table S1 of the supplement (defaults = "value used").

    Attributes
    ----------
    eps_r : float
        Fraction of the impactor's kinetic energy kept by the rebounding grain [-]. 0.30; literature range
        0.25-0.36 (Rice et al. 1995; Nalpanis et al. 1993) [V-seed, Table S1].
    eps_f : float
        Fraction of the impactor's kinetic energy lost to the bed [-]. 0.67; range 0.61-0.72
        (Ammi et al. 2009) [V-seed, Table S1].
    mu_r : float
        Fraction of the impactor's horizontal momentum kept by the rebounding grain [-]. 0.50; range
        0.44-0.54 (Rice et al. 1995) [V-seed, Table S1].
    mu_f : float
        Fraction of the impactor's horizontal momentum lost to the bed [-]. 0.40; range 0.37-0.44
        (Rice et al. 1995) [V-seed, Table S1].
    r_e : float
        Correlation between splashed-grain mass and squared speed [-]. -0.30 (Rice et al. 1995)
        [V-seed, Table S1; its pairing with v^2 is physics.md 2.3, RECON].
    r_m : float
        Correlation between splashed-grain mass and speed [-]. -0.40 (Rice et al. 1995) [V-seed, Table S1].
    cos_alpha_s : float
        Mean cosine of the vertical ejection angle <cos alpha_s> [-]. 0.80; range 0.76-0.83
        (Willetts & Rice 1986, 1989; Rice et al. 1995, 1996; Nalpanis et al. 1993) [V-seed, Table S1].
    cos_beta_s : float
        Mean cosine of the horizontal (azimuthal) ejection angle <cos beta_s> [-]. 0.97; range 0.41-0.97
        (Ammi et al. 2009; Xing & He 2013) [V-seed, Table S1].

    Notes
    -----
    Validation enforces physical admissibility, not the literature ranges (which are in
    :attr:`TABLE_S1_RANGES`): fractions in [0, 1) with ``eps_r + eps_f < 1`` and ``mu_r + mu_f < 1`` (the
    splash budget must stay positive after a rebound), correlations in [-1, 1], mean cosines in (0, 1].
    """

    eps_r: float = 0.30
    eps_f: float = 0.67
    mu_r: float = 0.50
    mu_f: float = 0.40
    r_e: float = -0.30
    r_m: float = -0.40
    cos_alpha_s: float = 0.80
    cos_beta_s: float = 0.97

    #: Literature ranges of Table S1 (None where the table gives none).
    TABLE_S1_RANGES = MappingProxyType({
        "eps_r": (0.25, 0.36),
        "eps_f": (0.61, 0.72),
        "mu_r": (0.44, 0.54),
        "mu_f": (0.37, 0.44),
        "r_e": None,
        "r_m": None,
        "cos_alpha_s": (0.76, 0.83),
        "cos_beta_s": (0.41, 0.97),
    })

    def __post_init__(self) -> None:
        for name in ("eps_r", "eps_f", "mu_r", "mu_f", "r_e", "r_m", "cos_alpha_s", "cos_beta_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"SplashParameters.{name} must be a finite number, got {value!r}")
        for name in ("eps_r", "eps_f", "mu_r", "mu_f"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"SplashParameters.{name} must lie in [0, 1), got {getattr(self, name)!r}")
        if not self.eps_r + self.eps_f < 1.0:
            raise ValueError(f"SplashParameters: eps_r + eps_f must be < 1, got {self.eps_r + self.eps_f!r}")
        if not self.mu_r + self.mu_f < 1.0:
            raise ValueError(f"SplashParameters: mu_r + mu_f must be < 1, got {self.mu_r + self.mu_f!r}")
        for name in ("r_e", "r_m"):
            if not -1.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"SplashParameters.{name} must lie in [-1, 1], got {getattr(self, name)!r}")
        for name in ("cos_alpha_s", "cos_beta_s"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"SplashParameters.{name} must lie in (0, 1], got {getattr(self, name)!r}")


@dataclass(frozen=True)
class SplashCoefficients:
    """Coefficients mu, a, b of the mean splash speed, eq. (S3).

    Attributes
    ----------
    mu : float
        Fraction of the impactor momentum given to the ejecta [-], >= 0. Default 0.13: COMSALT's
        alpha_ej = (1 - alpha_R)/2.5 with mean alpha_R = sqrt(0.45) [V-code derived] -- **provisional**.
    a : float
        Ejecta-number coefficient [-], > 0. Default 0.020: COMSALT's ``a_splash`` (Kok & Renno 2009)
        [V-code] -- **provisional**.
    b : float
        Weight of the cohesive term [-], >= 0. Default 1: the isolated-grain energy argument of S1 gives
        v_s = sqrt(2 (1 - delta) phi/m) exactly [RECON] -- **provisional**.
    provisional : bool
        True while the values are placeholders (physics.md 10.3).
    source : str
        Provenance of the values.
    """

    mu: float = 0.13
    a: float = 0.020
    b: float = 1.0
    provisional: bool = True
    source: str = field(
        default=(
            "provisional placeholders (physics.md 1.2 and 10.3): mu = 0.13 from COMSALT's (1 - alpha_R)/2.5, "
            "a = 0.020 COMSALT a_splash, b = 1 from the S1 energy argument; to be replaced by the fit to "
            "the project's DEM splash runs"
        )
    )

    def __post_init__(self) -> None:
        for name in ("mu", "a", "b"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"SplashCoefficients.{name} must be a finite number, got {value!r}")
        if self.mu < 0:
            raise ValueError(f"SplashCoefficients.mu must be >= 0, got {self.mu!r}")
        if not self.a > 0:
            raise ValueError(f"SplashCoefficients.a must be > 0, got {self.a!r}")
        if self.b < 0:
            raise ValueError(f"SplashCoefficients.b must be >= 0, got {self.b!r}")


# ----------------------------------------------------------------------------------------------------
# Input checking
# ----------------------------------------------------------------------------------------------------


def _float_array(name: str, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if np.isnan(arr).any():
        raise ValueError(f"{name} contains NaN")
    if np.isinf(arr).any():
        raise ValueError(f"{name} contains infinite values")
    return arr


def _check_inputs(v_i, d_i, alpha_i=None) -> tuple[np.ndarray, ...]:
    v = _float_array("v_i", v_i)
    if (v < 0).any():
        raise ValueError(f"v_i must be >= 0 m/s, got a minimum of {v.min()!r}")
    d = _float_array("d_i", d_i)
    if (d <= 0).any():
        raise ValueError(f"d_i must be > 0 m, got a minimum of {d.min()!r}")
    arrays = [v, d]
    names = "v_i, d_i"
    if alpha_i is not None:
        a = _float_array("alpha_i", alpha_i)
        if ((a <= 0) | (a > 0.5 * math.pi)).any():
            raise ValueError(
                "alpha_i must lie in (0, pi/2] rad (impact angle from the horizontal), "
                f"got values in [{a.min()!r}, {a.max()!r}]"
            )
        arrays.append(a)
        names = "v_i, d_i, alpha_i"
    try:
        return tuple(np.broadcast_arrays(*arrays))
    except ValueError as exc:
        shapes = ", ".join(str(x.shape) for x in arrays)
        raise ValueError(f"{names} have shapes {shapes} that do not broadcast together") from exc


def _check_env(env) -> Environment:
    if not isinstance(env, Environment):
        raise ValueError(f"env must be a titanflux.environment.Environment (Titan(), Earth()), got {env!r}")
    return env


def _check_models(params, coeffs) -> None:
    if not isinstance(params, SplashParameters):
        raise ValueError(f"params must be a SplashParameters, got {params!r}")
    if not isinstance(coeffs, SplashCoefficients):
        raise ValueError(f"coeffs must be a SplashCoefficients, got {coeffs!r}")


def _out(arr: np.ndarray):
    return arr[()] if arr.ndim == 0 else arr


# ----------------------------------------------------------------------------------------------------
# Bonds (S1)
# ----------------------------------------------------------------------------------------------------


def bond_stiffness(d, E):
    """Normal bond stiffness k_n = pi E d/4 (supplement S1; cylindrical bond of diameter and length d).

    Parameters
    ----------
    d : array_like
        Grain diameter [m], > 0.
    E : array_like
        Effective elastic modulus [Pa], > 0 (1 MPa from Table S2, supplement S1).

    Returns
    -------
    numpy.ndarray or float
        k_n [N m-1].
    """
    dd = _float_array("d", d)
    EE = _float_array("E", E)
    if (dd <= 0).any():
        raise ValueError("d must be > 0")
    if (EE <= 0).any():
        raise ValueError("E must be > 0")
    return _out(np.asarray(0.25 * math.pi * EE * dd))


def bond_strength(d, beta):
    """Bond tensile strength F_phi = beta d (main-text eq. 2, reconstructed [RECON], physics.md 1.1, 10.2).

    Parameters
    ----------
    d : array_like
        Grain diameter [m], > 0.
    beta : array_like
        Splash cohesion coefficient [N m-1], >= 0 (Titan: 20 mN/m, Fig. S4 caption).

    Returns
    -------
    numpy.ndarray or float
        F_phi [N].
    """
    dd = _float_array("d", d)
    bb = _float_array("beta", beta)
    if (dd <= 0).any():
        raise ValueError("d must be > 0")
    if (bb < 0).any():
        raise ValueError("beta must be >= 0")
    return _out(np.asarray(bb * dd))


def bond_energy(F_phi, k_n, N_c):
    """Energy to break the bonds of one grain, phi = N_c F_phi^2/(2 k_n) (supplement S1).

    Parameters
    ----------
    F_phi : array_like
        Bond tensile strength [N], >= 0.
    k_n : array_like
        Bond stiffness [N m-1], > 0.
    N_c : array_like
        Number of bonds (coordination number) [-], > 0 (3 in S1, after German 2014).

    Returns
    -------
    numpy.ndarray or float
        phi [J].
    """
    F = _float_array("F_phi", F_phi)
    k = _float_array("k_n", k_n)
    n = _float_array("N_c", N_c)
    if (F < 0).any():
        raise ValueError("F_phi must be >= 0")
    if (k <= 0).any():
        raise ValueError("k_n must be > 0")
    if (n <= 0).any():
        raise ValueError("N_c must be > 0")
    return _out(np.asarray(n * F * F / (2.0 * k)))


def cohesive_bond_energy(env: Environment, d=None):
    """Bond energy phi of a grain of diameter ``d`` in ``env`` = 2 N_c (beta d)^2/(pi E d) (S1, eq. 2).

    Parameters
    ----------
    env : Environment
        Supplies ``beta_splash``, ``E``, ``N_c``.
    d : array_like, optional
        Grain diameter [m]; default the bed's mean diameter <d> (the value S3 uses).

    Returns
    -------
    numpy.ndarray or float
        phi [J].
    """
    env = _check_env(env)
    dd = env.d_mean if d is None else d
    return bond_energy(bond_strength(dd, env.beta_splash), bond_stiffness(dd, env.E), env.N_c)


def strict_cohesive_sink(env: Environment) -> float:
    """Energy sink per splashed grain of a strict S1 accounting, E_c = delta phi(<d>) [J] [RECON].

    physics.md 2.1: the impact supplies the bond energy phi; (1 - delta) phi comes back as kinetic energy
    (already in <v_s>), so delta phi per grain is lost. Pass it as ``E_c`` to :func:`splash_number` to
    use it; the default there is 0 (S4 as listed carries no cohesion term).
    """
    return float(env.delta * cohesive_bond_energy(env))


# ----------------------------------------------------------------------------------------------------
# Size distribution and splash speed (S3)
# ----------------------------------------------------------------------------------------------------


def size_factors(c: float) -> tuple[float, float]:
    """Geometric factors of a lognormal bed: G1 = (1 + c^2)^3, G2 = sqrt((1 + c^2)^9 - 1) [RECON].

    physics.md 2.3: G1 = <d^3>/<d>^3 and G2 = sigma_m/<m>, the coefficient of variation of grain mass,
    from <d^k> = <d>^k (1 + c^2)^(k(k-1)/2) [STD].

    Parameters
    ----------
    c : float
        Relative spread sigma_d/<d> [-], >= 0.

    Returns
    -------
    (float, float)
        G1, G2 [-].
    """
    if not (math.isfinite(c) and c >= 0):
        raise ValueError(f"c (sigma_d/<d>) must be a finite number >= 0, got {c!r}")
    L = math.log1p(c * c)
    return math.exp(3.0 * L), math.sqrt(math.expm1(9.0 * L))


def grain_mass(d, rho_p):
    """Mass of a spherical grain, m = pi rho_p d^3/6 [kg] [STD].

    Parameters
    ----------
    d : array_like
        Diameter [m].
    rho_p : float
        Grain density [kg m-3].
    """
    return (math.pi / 6.0) * rho_p * np.asarray(d, dtype=np.float64) ** 3


def mean_grain_mass(env: Environment) -> float:
    """Mean grain mass of the lognormal bed, <m> = (pi rho_p/6) <d^3> = (pi rho_p/6) <d>^3 G1 [kg] (S3)."""
    env = _check_env(env)
    G1, _ = size_factors(env.sigma_d_rel)
    return (math.pi / 6.0) * env.rho_p * env.d_mean**3 * G1


def cohesive_speed_term(env: Environment, coeffs: SplashCoefficients = SplashCoefficients()) -> float:
    """Cohesive term of S3 in units of sqrt(g<d>): b sqrt(2 (1 - delta) phi/(<m> g <d>)) [-].

    ``phi`` is the bond energy at the mean diameter (:func:`cohesive_bond_energy`), ``<m>`` the mean grain
    mass (:func:`mean_grain_mass`). Zero for loose beds (``beta_splash = 0``).
    """
    env = _check_env(env)
    phi = float(cohesive_bond_energy(env))
    m = mean_grain_mass(env)
    return coeffs.b * math.sqrt(2.0 * (1.0 - env.delta) * phi / (m * env.g * env.d_mean))


def _mean_splash_speed(v, d, env, coeffs, m_mean, d_mean):
    """S3 core on checked float arrays (d_mean, m_mean of the bed chosen by the caller)."""
    sgd = math.sqrt(env.g * d_mean)
    phi = float(cohesive_bond_energy(env, d_mean))
    coh = coeffs.b * math.sqrt(2.0 * (1.0 - env.delta) * phi / (m_mean * env.g * d_mean))
    ratio = grain_mass(d, env.rho_p) / m_mean
    # (mu/a)(1 - exp(-a x)) written with expm1 so that small a x keeps full precision
    loose = -(coeffs.mu / coeffs.a) * np.expm1(-coeffs.a * ratio * v / sgd)
    return sgd * (loose + coh)


def mean_splash_speed(v_i, d_i, env: Environment, coeffs: SplashCoefficients = SplashCoefficients()):
    """Mean speed of the splashed grains <v_s>, eq. (S3), polydisperse form.

    ``<v_s>/sqrt(g<d>) = (mu/a)[1 - exp(-a (m_i/<m>) v_i/sqrt(g<d>))] + b sqrt(2(1 - delta) phi/(<m> g <d>))``
    with ``m_i = pi rho_p d_i^3/6``, ``<m>`` the mean grain mass of the lognormal bed
    (:func:`mean_grain_mass`), ``<d>`` = ``env.d_mean`` and phi the bond energy at <d>.

    Limits: ``mu (m_i/<m>) v_i + cohesion`` for small v_i; ``(mu/a) sqrt(g<d>) + cohesion`` for large v_i.

    Parameters
    ----------
    v_i : array_like
        Impact speed [m s-1], >= 0.
    d_i : array_like
        Impactor diameter [m], > 0.
    env : Environment
        Planet and bed (g, rho_p, d_mean, d_std, beta_splash, E, N_c, delta).
    coeffs : SplashCoefficients
        mu, a, b (provisional defaults).

    Returns
    -------
    numpy.ndarray or float
        <v_s> [m s-1], broadcast shape of ``v_i`` and ``d_i``.
    """
    env = _check_env(env)
    v, d = _check_inputs(v_i, d_i)
    return _out(np.asarray(_mean_splash_speed(v, d, env, coeffs, mean_grain_mass(env), env.d_mean)))


def mean_splash_speed_monodisperse(v_i, env: Environment, coeffs: SplashCoefficients = SplashCoefficients()):
    """Mean splash speed of a monodisperse bed, main-text eq. (3) (S3 with m_i = <m> = m, <d> = d).

    ``<v_s>/sqrt(g d) = (mu/a)[1 - exp(-a v_i/sqrt(g d))] + b sqrt(2(1 - delta) phi/(m g d))`` with
    ``d = env.d_mean`` for both impactor and bed and ``m = pi rho_p d^3/6`` (``env.d_std`` is ignored).

    Parameters
    ----------
    v_i : array_like
        Impact speed [m s-1], >= 0.
    env : Environment
        Planet and bed.
    coeffs : SplashCoefficients
        mu, a, b.

    Returns
    -------
    numpy.ndarray or float
        <v_s> [m s-1].
    """
    env = _check_env(env)
    (v, d) = _check_inputs(v_i, env.d_mean)
    return _out(np.asarray(_mean_splash_speed(v, d, env, coeffs, env.grain_mass, env.d_mean)))


# ----------------------------------------------------------------------------------------------------
# Rebound probability (S9)
# ----------------------------------------------------------------------------------------------------


def _gamma_of(model: str, gamma: float | None) -> float:
    if gamma is not None:
        if not (math.isfinite(gamma) and gamma > 0):
            raise ValueError(f"gamma must be a finite number > 0 s/m, got {gamma!r}")
        return float(gamma)
    if model not in REBOUND_MODELS:
        raise ValueError(f"rebound model must be one of {sorted(REBOUND_MODELS)}, got {model!r}")
    return REBOUND_MODELS[model]


def rebound_probability(v_i, *, model: str = "comola2022", gamma: float | None = None):
    """Rebound probability P_r = 0.96 [1 - exp(-gamma v_i)], eq. (S9).

    Parameters
    ----------
    v_i : array_like
        Impact speed [m s-1], >= 0.
    model : {"comola2022", "kok2009"}
        ``"comola2022"``: gamma = 2 s/m as printed in S9; ``"kok2009"``: gamma = 1 s/m, COMSALT's
        original (physics.md 10.5). See :data:`REBOUND_MODELS`.
    gamma : float, optional
        Explicit gamma [s m-1], overriding ``model``.

    Returns
    -------
    numpy.ndarray or float
        P_r in [0, 0.96) [-].
    """
    gm = _gamma_of(model, gamma)
    v = _float_array("v_i", v_i)
    if (v < 0).any():
        raise ValueError(f"v_i must be >= 0 m/s, got a minimum of {v.min()!r}")
    return _out(np.asarray(-P_R_MAX * np.expm1(-gm * v)))


# ----------------------------------------------------------------------------------------------------
# Correlations: admissible bounds and clipping (physics.md 2.3, 10.4)
# ----------------------------------------------------------------------------------------------------


def correlation_lower_bounds(c: float) -> tuple[float, float]:
    """Smallest admissible correlations r_e (mass vs v^2) and r_m (mass vs v) for the bed's marginals.

    For lognormal diameters (relative spread c, so ln m has standard deviation 3 sqrt(ln(1 + c^2))) and
    exponential speeds, the most negative correlation any joint distribution can have is that of the
    countermonotone coupling m = Q_m(U), v = Q_v(1 - U) (Frechet-Hoeffding lower bound) [STD]. With
    sigma = 3 sqrt(ln(1 + c^2)) and Z ~ N(0, 1), using E[e^{sigma Z - sigma^2/2} h(Z)] = E[h(Z + sigma)]::

        1 + sqrt(5) r_e,min G2 = E[ln^2 Phi(Z + sigma)] / 2
        1 +         r_m,min G2 = E[-ln Phi(Z + sigma)]

    Both right-hand sides are positive, so clipping the correlations at these bounds keeps the
    denominators of N_E and N_M positive (physics.md 10.4) while staying physically realisable.

    Parameters
    ----------
    c : float
        sigma_d/<d> [-], >= 0.

    Returns
    -------
    (float, float)
        (r_e_min, r_m_min) [-]; (-1, -1) for a monodisperse bed (c = 0), where correlations have no effect.
    """
    _, G2 = size_factors(c)
    if G2 == 0.0:
        return -1.0, -1.0
    sigma = 3.0 * math.sqrt(math.log1p(c * c))
    lo, hi = -14.0, 14.0

    def pdf(t: float) -> float:
        return math.exp(-0.5 * t * t) / math.sqrt(2.0 * math.pi)

    # centred integrands: E[(e^{sigma Z - sigma^2/2} - 1) (h(Z) - E h)] keeps precision as c -> 0
    e_v2 = quad(
        lambda z: pdf(z) * math.expm1(sigma * z - 0.5 * sigma * sigma) * (log_ndtr(z) ** 2 - 2.0),
        lo,
        hi + sigma,
        points=[0.0, sigma],
        limit=200,
        epsabs=1e-13,
    )[0]
    e_v = quad(
        lambda z: pdf(z) * math.expm1(sigma * z - 0.5 * sigma * sigma) * (-log_ndtr(z) - 1.0),
        lo,
        hi + sigma,
        points=[0.0, sigma],
        limit=200,
        epsabs=1e-13,
    )[0]
    # cov(m/<m>, v^2/<v>^2) = e_v2; sd(m/<m>) = G2; sd(v^2/<v>^2) = 2 sqrt(5); sd(v/<v>) = 1
    r_e_min = e_v2 / (G2 * 2.0 * math.sqrt(5.0))
    r_m_min = e_v / G2
    return max(r_e_min, -1.0), max(r_m_min, -1.0)


def clip_correlations(r_e: float, r_m: float, c: float, *, warn: bool = True) -> tuple[float, float]:
    """Clip r_e, r_m at their admissible lower bounds (:func:`correlation_lower_bounds`), warning if so.

    physics.md 10.4: "correlations are clipped so that the denominators stay positive, with a warning".
    With Table S1's r_e = -0.3 this happens for c = sigma_d/<d> above about 0.31 (r_m = -0.4: above
    about 0.41); the presets (c = 0.26) are not clipped.

    Returns
    -------
    (float, float)
        The correlations actually used.
    """
    if r_e >= 0.0 and r_m >= 0.0 or c == 0.0:
        return r_e, r_m
    lo_e, lo_m = correlation_lower_bounds(c)
    new_e, new_m = max(r_e, lo_e), max(r_m, lo_m)
    if warn and (new_e != r_e or new_m != r_m):
        warnings.warn(
            f"splash correlations r_e = {r_e:g}, r_m = {r_m:g} are not realisable for sigma_d/<d> = {c:.3g}; "
            f"clipped to the admissible bounds r_e = {new_e:.4g}, r_m = {new_m:.4g} (physics.md 10.4)",
            CorrelationClipWarning,
            stacklevel=3,
        )
    return new_e, new_m


# ----------------------------------------------------------------------------------------------------
# Number of splashed grains (S4-S8)
# ----------------------------------------------------------------------------------------------------


class SplashNumber(NamedTuple):
    """Closed-form splash result (arrays with the broadcast shape of the inputs).

    Attributes
    ----------
    N_s : numpy.ndarray
        Mean number of splashed grains min(N_E, N_M) [-].
    N_E : numpy.ndarray
        Number allowed by the energy balance [-].
    N_M : numpy.ndarray
        Number allowed by the streamwise momentum balance [-].
    v_s : numpy.ndarray
        Mean splash speed <v_s> (S3) [m s-1].
    P_r : numpy.ndarray
        Rebound probability (S9) [-].
    """

    N_s: np.ndarray
    N_E: np.ndarray
    N_M: np.ndarray
    v_s: np.ndarray
    P_r: np.ndarray

    @property
    def energy_limited(self) -> np.ndarray:
        """True where the energy budget binds (N_E <= N_M)."""
        return np.asarray(self.N_E) <= np.asarray(self.N_M)


def ejecta_numbers(
    v_i,
    mass_ratio,
    cos_alpha_i,
    v_s,
    energy_fraction,
    momentum_fraction,
    *,
    G2: float,
    r_e: float,
    r_m: float,
    cos_alpha_s: float,
    cos_beta_s: float,
    E_c_per_mass: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """N_E and N_M from the expected energy and momentum budgets (S6-S7 core, physics.md 2.2-2.3) [RECON].

    ``N_E = f_E (m_i/<m>) v_i^2 / (2 <v_s>^2 (1 + sqrt(5) r_e G2) + 2 E_c/<m>)`` and
    ``N_M = f_M (m_i/<m>) v_i cos(alpha_i) / (<v_s> (1 + r_m G2) <cos a_s><cos b_s>)``, where
    ``f_E = 1 - P_r eps_r - eps_f`` and ``f_M = 1 - P_r mu_r - mu_f`` are the fractions of the impactor's
    energy and streamwise momentum left for the ejecta. No input checking or clipping (see
    :func:`splash_number`); zero impact speed gives zero ejecta.

    Parameters
    ----------
    v_i : array_like
        Impact speed [m s-1].
    mass_ratio : array_like
        m_i/<m> [-].
    cos_alpha_i : array_like
        Cosine of the impact angle [-].
    v_s : array_like
        Mean splash speed [m s-1].
    energy_fraction, momentum_fraction : array_like
        f_E, f_M [-].
    G2 : float
        Coefficient of variation of grain mass [-].
    r_e, r_m : float
        Mass-speed correlations [-].
    cos_alpha_s, cos_beta_s : float
        Mean ejection-angle cosines [-].
    E_c_per_mass : float
        Cohesive energy sink per splashed grain divided by <m> [J kg-1].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        N_E, N_M [-].
    """
    v = np.asarray(v_i, dtype=np.float64)
    vs = np.asarray(v_s, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        n_e = energy_fraction * mass_ratio * v * v / (
            2.0 * vs * vs * (1.0 + math.sqrt(5.0) * r_e * G2) + 2.0 * E_c_per_mass
        )
        n_m = momentum_fraction * mass_ratio * v * cos_alpha_i / (vs * (1.0 + r_m * G2) * cos_alpha_s * cos_beta_s)
    n_e = np.where(v == 0.0, 0.0, n_e)
    n_m = np.where(v == 0.0, 0.0, n_m)
    return n_e, n_m


def splash_number(
    v_i,
    d_i,
    alpha_i,
    env: Environment,
    params: SplashParameters = SplashParameters(),
    coeffs: SplashCoefficients = SplashCoefficients(),
    *,
    rebound_model: str = "comola2022",
    E_c: float = 0.0,
) -> SplashNumber:
    """Mean number of splashed grains N_s = min(N_E, N_M), eqs. (S4)-(S9) [RECON], with <v_s> (S3).

    Energy and momentum budgets of one impact (physics.md 2.1-2.3; the rebound takes eps_r, mu_r with
    probability P_r)::

        N_E = (1 - P_r eps_r - eps_f) (m_i/<m>) v_i^2 / (2 <v_s>^2 (1 + sqrt(5) r_e G2) + 2 E_c/<m>)
        N_M = (1 - P_r mu_r - mu_f) (m_i/<m>) v_i cos(alpha_i) / (<v_s> (1 + r_m G2) <cos a_s><cos b_s>)

    For a monodisperse bed (c = 0) these are main-text eqs. (4)-(5). If r_e or r_m is not realisable for
    the bed's spread c they are clipped at their admissible bounds with a :class:`CorrelationClipWarning`
    (:func:`clip_correlations`), which keeps both denominators positive (physics.md 10.4). v_i = 0 gives
    no ejecta (on a loose bed N tends to a positive constant as v_i -> 0+, because <v_s> is proportional
    to v_i there; callers that need it should drop ejecta that cannot rise one diameter).

    Parameters
    ----------
    v_i : array_like
        Impact speed [m s-1], >= 0.
    d_i : array_like
        Impactor diameter [m], > 0.
    alpha_i : array_like
        Impact angle from the horizontal [rad], in (0, pi/2].
    env : Environment
        Planet and bed (``Titan()``, ``Earth()``).
    params : SplashParameters
        Table S1 parameters.
    coeffs : SplashCoefficients
        mu, a, b of S3 (provisional defaults).
    rebound_model : {"comola2022", "kok2009"}
        gamma of S9: 2 s/m or 1 s/m (physics.md 10.5).
    E_c : float
        Optional cohesive energy sink per splashed grain [J], >= 0; default 0 (physics.md 2.1). A strict
        S1 accounting uses :func:`strict_cohesive_sink`.

    Returns
    -------
    SplashNumber
        N_s, N_E, N_M, <v_s>, P_r with the broadcast shape of ``v_i, d_i, alpha_i``.

    Raises
    ------
    ValueError
        Negative, NaN or infinite ``v_i``; ``d_i <= 0``; ``alpha_i`` outside (0, pi/2]; shapes that do not
        broadcast; unknown ``rebound_model``; ``E_c`` negative or not finite.
    """
    env = _check_env(env)
    _check_models(params, coeffs)
    if not (isinstance(E_c, (int, float)) and math.isfinite(E_c) and E_c >= 0):
        raise ValueError(f"E_c must be a finite number >= 0 J, got {E_c!r}")
    gm = _gamma_of(rebound_model, None)
    v, d, a = _check_inputs(v_i, d_i, alpha_i)
    c = env.sigma_d_rel
    _, G2 = size_factors(c)
    r_e, r_m = clip_correlations(params.r_e, params.r_m, c)
    m_mean = mean_grain_mass(env)
    vs = _mean_splash_speed(v, d, env, coeffs, m_mean, env.d_mean)
    p_r = -P_R_MAX * np.expm1(-gm * v)
    n_e, n_m = ejecta_numbers(
        v,
        grain_mass(d, env.rho_p) / m_mean,
        np.cos(a),
        vs,
        1.0 - p_r * params.eps_r - params.eps_f,
        1.0 - p_r * params.mu_r - params.mu_f,
        G2=G2,
        r_e=r_e,
        r_m=r_m,
        cos_alpha_s=params.cos_alpha_s,
        cos_beta_s=params.cos_beta_s,
        E_c_per_mass=E_c / m_mean,
    )
    return SplashNumber(
        N_s=_out(np.minimum(n_e, n_m)), N_E=_out(n_e), N_M=_out(n_m), v_s=_out(np.asarray(vs)), P_r=_out(p_r)
    )


# ----------------------------------------------------------------------------------------------------
# Stochastic sampler (S3)
# ----------------------------------------------------------------------------------------------------


def truncated_exponential_mean_cos(mean_angle: float) -> float:
    """<cos alpha> for alpha ~ Exp(mean ``mean_angle``) truncated to (0, pi/2] [STD].

    ``int_0^{pi/2} cos(a) e^{-l a} da / int_0^{pi/2} e^{-l a} da = l (l + e^{-l pi/2}) / ((1 + l^2)(1 - e^{-l pi/2}))``
    with ``l = 1/mean_angle``. For the S3 ejection angle (parent mean 60 deg) this is 0.757; for the
    rebound angle (40 deg) 0.806.

    Parameters
    ----------
    mean_angle : float
        Mean of the parent (untruncated) exponential distribution [rad], > 0.
    """
    if not (isinstance(mean_angle, (int, float)) and math.isfinite(mean_angle) and mean_angle > 0):
        raise ValueError(f"mean_angle must be a finite number > 0 rad, got {mean_angle!r}")
    lam = 1.0 / mean_angle
    e = math.exp(-lam * 0.5 * math.pi)
    return (lam + e) * lam / ((1.0 + lam * lam) * (1.0 - e))


def azimuth_half_width(cos_beta_s: float) -> float:
    """Half-width w of the uniform azimuth law beta_s ~ U(-w, w) that has <cos beta_s> = sin(w)/w.

    Parameters
    ----------
    cos_beta_s : float
        Target <cos beta_s> in (0, 1] (Table S1: 0.97, range 0.41-0.97).

    Returns
    -------
    float
        w [rad] in [0, pi); 0 for cos_beta_s = 1 (all ejecta streamwise).
    """
    if not (isinstance(cos_beta_s, (int, float)) and 0.0 < cos_beta_s <= 1.0):
        raise ValueError(f"cos_beta_s must lie in (0, 1], got {cos_beta_s!r}")
    if cos_beta_s == 1.0:
        return 0.0
    lo, hi = 0.0, math.pi  # sin(w)/w decreases from 1 to 0 on (0, pi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.sin(mid) / mid > cos_beta_s:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


#: Gauss-Legendre nodes and weights on (0, 1) (96 points) for the rebound-angle expectation.
_GL_U, _GL_W = (lambda x, w: (0.5 * (x + 1.0), 0.5 * w))(*np.polynomial.legendre.leggauss(96))
_GL_U.setflags(write=False)
_GL_W.setflags(write=False)


@numba.njit(cache=True)
def _rebound_means_kernel(cos_ai, eps_r, eps_f, mu_f, h, theta_r, u_nodes, u_weights, out_e, out_m):
    """E[eps_r,actual], E[mu_r,actual] given a rebound, for each cos(alpha_i) (see rebound_means)."""
    q = -math.expm1(-0.5 * math.pi / theta_r)
    k2max = 1.0 - eps_f
    nn = u_nodes.shape[0]
    cos_r = np.empty(nn)
    for j in range(nn):
        cos_r[j] = math.cos(-theta_r * math.log1p(-u_nodes[j] * q))  # inverse CDF of the truncated law
    lo = eps_r - h
    hi = eps_r + h
    a0 = max(lo, 0.0)
    a15 = a0 * math.sqrt(a0)
    for i in range(cos_ai.shape[0]):
        ca = cos_ai[i]
        se = 0.0
        sm = 0.0
        for j in range(nn):
            c = cos_r[j]
            k2 = min((ca * (1.0 - mu_f) / c) ** 2, k2max)  # (v_r/v_i)^2 cap from S12a and S12b
            kk = math.sqrt(k2)
            if h == 0.0:
                e = min(max(eps_r, 0.0), k2)
                s = math.sqrt(e)
            else:
                # delta' ~ U(-h, h): average min(eps_r + delta', K^2) and min(sqrt(eps_r + delta'), K) exactly
                t = min(max(k2, lo), hi)
                t0 = max(t, 0.0)
                e = (0.5 * (t0 * t0 - a0 * a0) + k2 * (hi - t)) / (2.0 * h)
                s = ((2.0 / 3.0) * (t0 * math.sqrt(t0) - a15) + kk * (hi - t)) / (2.0 * h)
            se += u_weights[j] * e
            sm += u_weights[j] * s * c
        out_e[i] = se
        out_m[i] = sm / ca


def rebound_means(
    alpha_i,
    params: SplashParameters = SplashParameters(),
    *,
    alpha_r_mean: float = 40.0 * _DEG,
    delta_eps: float = 0.03,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean energy and momentum fractions of the S3 rebound law, given that a rebound happens.

    The rebound of :func:`sample_splash`: alpha_r ~ Exp(mean ``alpha_r_mean``) truncated to (0, pi/2],
    v_r = sqrt(eps_r + delta') v_i with delta' ~ U(-delta_eps, delta_eps), capped by S12a-b. Returns
    E[v_r^2/v_i^2] and E[v_r cos(alpha_r)/(v_i cos(alpha_i))]; the delta' average is done exactly and the
    alpha_r average by 96-point Gauss-Legendre quadrature in the cumulative probability.

    Parameters
    ----------
    alpha_i : array_like
        Impact angle from the horizontal [rad], in (0, pi/2].
    params : SplashParameters
        eps_r, eps_f, mu_f.
    alpha_r_mean : float
        Mean of the parent exponential rebound-angle law [rad] (40 deg, Kok et al. 2012).
    delta_eps : float
        Half-width of delta' [-].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Mean actual eps_r and mu_r [-], shape of ``alpha_i``.
    """
    a = _float_array("alpha_i", alpha_i)
    if ((a <= 0) | (a > 0.5 * math.pi)).any():
        raise ValueError("alpha_i must lie in (0, pi/2] rad (impact angle from the horizontal)")
    _check_sampler_options(alpha_r_mean, 60.0 * _DEG, delta_eps)
    ca = np.ascontiguousarray(np.cos(a), dtype=np.float64).reshape(-1)
    out_e = np.empty_like(ca)
    out_m = np.empty_like(ca)
    _rebound_means_kernel(
        ca, float(params.eps_r), float(params.eps_f), float(params.mu_f), float(delta_eps),
        float(alpha_r_mean), _GL_U, _GL_W, out_e, out_m,
    )
    return _out(out_e.reshape(a.shape)), _out(out_m.reshape(a.shape))


def _check_sampler_options(alpha_r_mean, alpha_s_mean, delta_eps) -> None:
    for name, value in (("alpha_r_mean", alpha_r_mean), ("alpha_s_mean", alpha_s_mean)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite angle > 0 rad, got {value!r}")
    if not (isinstance(delta_eps, (int, float)) and 0.0 <= delta_eps < 0.5):
        raise ValueError(f"delta_eps must lie in [0, 0.5), got {delta_eps!r}")


def _sampler_closed_form(v, d, a, env, params, coeffs, gm, E_c, alpha_r_mean, alpha_s_mean, delta_eps):
    """Closed-form N_E, N_M of the sampler's own laws on checked flat arrays; also <v_s>, P_r, m_i."""
    m_mean = mean_grain_mass(env)
    vs = _mean_splash_speed(v, d, env, coeffs, m_mean, env.d_mean)
    p_r = -P_R_MAX * np.expm1(-gm * v)
    m_i = grain_mass(d, env.rho_p)
    cos_ai = np.cos(a)
    e_r, m_r = rebound_means(a, params, alpha_r_mean=alpha_r_mean, delta_eps=delta_eps)
    n_e, n_m = ejecta_numbers(
        v, m_i / m_mean, cos_ai, vs, 1.0 - p_r * e_r - params.eps_f, 1.0 - p_r * m_r - params.mu_f,
        G2=0.0, r_e=0.0, r_m=0.0,
        cos_alpha_s=truncated_exponential_mean_cos(alpha_s_mean),
        cos_beta_s=params.cos_beta_s,
        E_c_per_mass=E_c / m_mean,
    )
    return n_e, n_m, vs, p_r, m_i, cos_ai


def sampler_splash_number(
    v_i,
    d_i,
    alpha_i,
    env: Environment,
    params: SplashParameters = SplashParameters(),
    coeffs: SplashCoefficients = SplashCoefficients(),
    *,
    rebound_model: str = "comola2022",
    E_c: float = 0.0,
    alpha_r_mean: float = 40.0 * _DEG,
    alpha_s_mean: float = 60.0 * _DEG,
    delta_eps: float = 0.03,
) -> SplashNumber:
    """Closed-form mean splash of the *sampler's* laws: what :func:`sample_splash` gives in expectation.

    Same balances as :func:`splash_number` (S4-S8), with the quantities the S3 sampler actually draws:
    the mean actual rebound fractions of :func:`rebound_means` in place of Table S1's eps_r, mu_r;
    <cos alpha_s> of the truncated Exp(``alpha_s_mean``) law (:func:`truncated_exponential_mean_cos`,
    0.757 for 60 deg) in place of 0.80; <cos beta_s> of ``params`` (matched exactly by the azimuth law);
    and r_e = r_m = 0 (diameters and speeds are drawn independently).

    Parameters and returns are those of :func:`splash_number` plus the sampler's angle and rebound
    options (see :func:`sample_splash`).
    """
    env = _check_env(env)
    _check_models(params, coeffs)
    _check_sampler_options(alpha_r_mean, alpha_s_mean, delta_eps)
    if not (isinstance(E_c, (int, float)) and math.isfinite(E_c) and E_c >= 0):
        raise ValueError(f"E_c must be a finite number >= 0 J, got {E_c!r}")
    gm = _gamma_of(rebound_model, None)
    v, d, a = _check_inputs(v_i, d_i, alpha_i)
    n_e, n_m, vs, p_r, _, _ = _sampler_closed_form(
        v, d, a, env, params, coeffs, gm, E_c, alpha_r_mean, alpha_s_mean, delta_eps
    )
    return SplashNumber(
        N_s=_out(np.minimum(n_e, n_m)), N_E=_out(n_e), N_M=_out(n_m), v_s=_out(np.asarray(vs)), P_r=_out(p_r)
    )


@dataclass(frozen=True)
class SplashSample:
    """Result of :func:`sample_splash` for n impacts (per-impact arrays of length n, ejecta flattened).

    Ejecta of impact k are the slice ``offsets[k]:offsets[k + 1]`` of the ejecta arrays (:meth:`ejecta`).

    Attributes
    ----------
    rebound : numpy.ndarray of bool
        Whether the impactor rebounded.
    v_r : numpy.ndarray
        Rebound speed [m s-1] (0 without rebound).
    alpha_r : numpy.ndarray
        Rebound angle from the horizontal [rad], in (0, pi/2] (0 without rebound).
    eps_r, mu_r : numpy.ndarray
        This rebound's energy and streamwise-momentum fractions v_r^2/v_i^2 and
        v_r cos(alpha_r)/(v_i cos(alpha_i)) [-] (0 without rebound).
    v_s_mean : numpy.ndarray
        <v_s> of eq. (S3) used for the impact [m s-1].
    energy_budget, momentum_budget : numpy.ndarray
        Energy [J] and streamwise momentum [kg m s-1] left for the ejecta by this impact and rebound.
    energy_spent, momentum_spent : numpy.ndarray
        Energy (kinetic plus ``E_c`` per grain) [J] and streamwise momentum [kg m s-1] of the ejecta.
    energy_limited : numpy.ndarray of bool
        Which budget the impact drew down (``budget="expected"``: the one that binds in expectation;
        ``"both"``: True where the energy budget stopped the sequence).
    n_ejecta : numpy.ndarray of int64
        Number of ejecta.
    offsets : numpy.ndarray of int64
        Length n + 1, cumulative ``n_ejecta``.
    d_s : numpy.ndarray
        Ejecta diameters [m].
    v_s : numpy.ndarray
        Ejecta speeds [m s-1].
    alpha_s : numpy.ndarray
        Ejecta elevation angles from the horizontal [rad], in (0, pi/2].
    beta_s : numpy.ndarray
        Ejecta azimuths from the impact direction [rad].
    shape : tuple of int
        Broadcast shape of the inputs (per-impact arrays are flattened in C order).
    """

    rebound: np.ndarray
    v_r: np.ndarray
    alpha_r: np.ndarray
    eps_r: np.ndarray
    mu_r: np.ndarray
    v_s_mean: np.ndarray
    energy_budget: np.ndarray
    momentum_budget: np.ndarray
    energy_spent: np.ndarray
    momentum_spent: np.ndarray
    energy_limited: np.ndarray
    n_ejecta: np.ndarray
    offsets: np.ndarray
    d_s: np.ndarray
    v_s: np.ndarray
    alpha_s: np.ndarray
    beta_s: np.ndarray
    shape: tuple[int, ...]

    @property
    def impact_index(self) -> np.ndarray:
        """Index of the impact that produced each ejected grain (length = total ejecta)."""
        return np.repeat(np.arange(self.n_ejecta.size), self.n_ejecta)

    def ejecta(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(d_s, v_s, alpha_s, beta_s) of impact ``k``."""
        s = slice(int(self.offsets[k]), int(self.offsets[k + 1]))
        return self.d_s[s], self.v_s[s], self.alpha_s[s], self.beta_s[s]


@numba.njit(cache=True)
def _trunc_exp(rng, theta, q):
    """Exp(mean theta) truncated to [0, pi/2) by inversion; q = 1 - exp(-pi/(2 theta))."""
    return -theta * math.log1p(-rng.random() * q)


@numba.njit(cache=True)
def _std_exp(rng):
    """Standard exponential variate by inversion, -log(1 - U) [STD]."""
    return -math.log1p(-rng.random())


@numba.njit(cache=True)
def _std_normal(rng):
    """Standard normal variate by the Box-Muller transform (one of the pair) [STD]."""
    u1 = 1.0 - rng.random()  # in (0, 1]
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * rng.random())


@numba.njit(cache=True)
def _grow(arr, need):
    n = arr.shape[0]
    if need <= n:
        return arr
    new = np.empty(max(2 * n, need), dtype=np.float64)
    for i in range(n):
        new[i] = arr[i]
    return new


@numba.njit(cache=True)
def _sample_kernel(
    rng, v_i, cos_ai, m_i, vs_mean, p_r, use_energy, check_both,
    eps_r, eps_f, mu_f, delta_eps, theta_r, theta_s, w_beta,
    ln_d_mu, ln_d_s, rho_p, E_c, strict, max_ejecta, capacity,
    reb, v_r, a_r, er_out, mr_out, b_e, b_m, s_e_out, s_m_out, lim_e, n_ej, offsets,
):
    """S3 sampler loop over impacts; see sample_splash. Budgets checked: energy if use_energy[k] or
    check_both, momentum if not use_energy[k] or check_both. Per-impact outputs are filled in place
    (zero-initialised by the caller); the ejecta arrays are returned."""
    n = v_i.shape[0]
    d_s = np.empty(capacity)
    v_s = np.empty(capacity)
    al_s = np.empty(capacity)
    be_s = np.empty(capacity)
    q_r = -math.expm1(-0.5 * math.pi / theta_r)
    q_s = -math.expm1(-0.5 * math.pi / theta_s)
    c6 = math.pi * rho_p / 6.0
    mono = ln_d_s == 0.0
    shift = 3.0 * ln_d_s * ln_d_s  # weighting by mass (d^3) shifts ln d by 3 s^2
    total = 0
    overflow = -1
    inf = np.inf
    for k in range(n):
        v = v_i[k]
        ca = cos_ai[k]
        er = 0.0
        mr = 0.0
        # --- rebound (S9; S3: alpha_r ~ Exp(40 deg), v_r = sqrt(eps_r + delta') v_i; caps S12a-b)
        if rng.random() < p_r[k]:
            reb[k] = True
            ar = _trunc_exp(rng, theta_r, q_r)
            dp = delta_eps * (2.0 * rng.random() - 1.0)
            vr = math.sqrt(max(eps_r + dp, 0.0)) * v
            vr = min(vr, v * ca * (1.0 - mu_f) / math.cos(ar))  # S12a
            vr = min(vr, v * math.sqrt(1.0 - eps_f))  # S12b
            v_r[k] = vr
            a_r[k] = ar
            if v > 0.0:
                er = (vr / v) ** 2
                mr = vr * math.cos(ar) / (v * ca)
        er_out[k] = er
        mr_out[k] = mr
        be = (1.0 - er - eps_f) * 0.5 * m_i[k] * v * v
        bm = (1.0 - mr - mu_f) * m_i[k] * v * ca
        b_e[k] = be
        b_m[k] = bm
        chk_e = check_both or use_energy[k]
        chk_m = check_both or not use_energy[k]
        lim_e[k] = use_energy[k] and not check_both
        vsm = vs_mean[k]
        s_e = 0.0
        s_m = 0.0
        cnt = 0
        if v > 0.0 and vsm > 0.0:
            res_e = 0.0
            res_m = 0.0
            if not strict:
                # reserves R = U X~, X~ cost-weighted (size-biased) grain cost; one U for both budgets
                u0 = rng.random()
                z = 0.0 if mono else _std_normal(rng)
                d_b = math.exp(ln_d_mu + shift + ln_d_s * z)
                m_b = c6 * d_b * d_b * d_b
                g2 = vsm * (_std_exp(rng) + _std_exp(rng))  # v-weighted Exp: Gamma(2)
                g3 = g2 + vsm * _std_exp(rng)  # v^2-weighted Exp: Gamma(3)
                kin_mean = c6 * math.exp(3.0 * ln_d_mu + 4.5 * ln_d_s * ln_d_s) * vsm * vsm  # <m v^2/2>
                if E_c > 0.0 and rng.random() * (kin_mean + E_c) >= kin_mean:
                    d_u = math.exp(ln_d_mu + ln_d_s * z)  # E_c part of the mixture: an unweighted grain
                    x_e = 0.5 * c6 * d_u * d_u * d_u * (vsm * _std_exp(rng)) ** 2 + E_c
                else:
                    x_e = 0.5 * m_b * g3 * g3 + E_c
                while True:  # elevation weighted by cos(alpha)
                    a = _trunc_exp(rng, theta_s, q_s)
                    if rng.random() < math.cos(a):
                        break
                while True:  # azimuth weighted by max(cos(beta), 0)
                    b = w_beta * (2.0 * rng.random() - 1.0)
                    if rng.random() < math.cos(b):
                        break
                res_e = u0 * x_e if chk_e else -inf
                res_m = u0 * m_b * g2 * math.cos(a) * math.cos(b) if chk_m else -inf
            while True:
                if not strict:
                    if be - s_e < res_e:
                        lim_e[k] = True
                        break
                    if bm - s_m < res_m:
                        break
                z = 0.0 if mono else _std_normal(rng)
                d = math.exp(ln_d_mu + ln_d_s * z)
                m = c6 * d * d * d
                vv = vsm * _std_exp(rng)
                a = _trunc_exp(rng, theta_s, q_s)
                b = w_beta * (2.0 * rng.random() - 1.0)
                x_e = 0.5 * m * vv * vv + E_c
                x_m = m * vv * math.cos(a) * math.cos(b)
                if strict:
                    if chk_e and s_e + x_e > be:
                        lim_e[k] = True
                        break
                    if chk_m and s_m + x_m > bm:
                        break
                s_e += x_e
                s_m += x_m
                if total + 1 > d_s.shape[0]:
                    d_s = _grow(d_s, total + 1)
                    v_s = _grow(v_s, total + 1)
                    al_s = _grow(al_s, total + 1)
                    be_s = _grow(be_s, total + 1)
                d_s[total] = d
                v_s[total] = vv
                al_s[total] = a
                be_s[total] = b
                total += 1
                cnt += 1
                if cnt >= max_ejecta:
                    overflow = k
                    break
        s_e_out[k] = s_e
        s_m_out[k] = s_m
        n_ej[k] = cnt
        offsets[k + 1] = total
        if overflow >= 0:
            break
    return d_s[:total], v_s[:total], al_s[:total], be_s[:total], overflow


def sample_splash(
    v_i,
    d_i,
    alpha_i,
    env: Environment,
    rng: np.random.Generator,
    params: SplashParameters = SplashParameters(),
    coeffs: SplashCoefficients = SplashCoefficients(),
    *,
    rebound_model: str = "comola2022",
    E_c: float = 0.0,
    alpha_r_mean: float = 40.0 * _DEG,
    alpha_s_mean: float = 60.0 * _DEG,
    delta_eps: float = 0.03,
    budget: Literal["expected", "both"] = "expected",
    last_grain: Literal["reserve", "strict"] = "reserve",
    max_ejecta: int = 100_000,
) -> SplashSample:
    """Stochastic splash of supplement S3 for one impact or a vector of impacts (compiled, seeded).

    For each impact (speed v_i, impactor diameter d_i, angle alpha_i):

    1. Rebound with probability P_r (S9). A rebound takes alpha_r ~ Exp(mean 40 deg) (Kok et al. 2012)
       and v_r = sqrt(eps_r + delta') v_i, delta' ~ U(-0.03, 0.03) (S3; physics.md 10.5), then the caps
       v_r cos(alpha_r) <= v_i cos(alpha_i)(1 - mu_f) (S12a) and v_r^2 <= v_i^2 (1 - eps_f) (S12b). The
       rebound's actual eps_r = v_r^2/v_i^2 and mu_r = v_r cos(alpha_r)/(v_i cos(alpha_i)) set the budgets
       E = (1 - eps_r - eps_f) m_i v_i^2/2 and M = (1 - mu_r - mu_f) m_i v_i cos(alpha_i) (no rebound:
       eps_r = mu_r = 0).
    2. Ejecta are drawn one at a time -- d_s lognormal (<d>, sigma_d), v_s ~ Exp(<v_s>) with <v_s> of S3,
       elevation alpha_s ~ Exp(mean 60 deg), azimuth beta_s ~ U(-w, w) with sin(w)/w = <cos beta_s> of
       ``params`` (:func:`azimuth_half_width`) -- each costing m v^2/2 + E_c of energy and
       m v cos(alpha_s) cos(beta_s) of streamwise momentum, until the budget is spent.

    Angle laws are truncated to (0, pi/2] (elevations; the azimuth carries the direction): the ejection
    law then has <cos alpha_s> = 0.757 (Table S1: 0.80) and the rebound law gives a mean actual mu_r of
    0.45 at alpha_i = 12 deg (Table S1: 0.50). Diameter and speed are drawn independently (r_e = r_m = 0).
    :func:`sampler_splash_number` is the closed form of exactly these laws; for Titan at alpha_i = 12 deg
    it lies 6-35 % below :func:`splash_number` with Table S1 defaults, mostly for want of the negative
    mass-speed correlations.

    Agreement with the closed form in expectation (physics.md 10.4) needs two choices:

    *Which budget* (``budget``). ``"expected"`` (default): the impact draws down the budget that binds in
    expectation, the smaller of :func:`sampler_splash_number`'s N_E and N_M for this (v_i, d_i, alpha_i).
    ``"both"``: the sequence stops when either budget is spent (the literal reading of S3). With
    ``"both"`` the mean is E[min(N_E, N_M)] over the random per-impact counts, below the closed form's
    min(E[N_E], E[N_M]); the gap is large because the closed form averages the rebound into the budgets
    (eps_r enters as P_r eps_r) while a rebounding impact leaves only 1 - eps_r - eps_f ~ 0.03 of its
    energy (0 to 0.06 with delta'), so the energy budget stops many impacts that the averaged balance
    calls momentum-limited, and the count of heavy-tailed energy costs (cost ~ v^2) is very variable:
    about 15-30 % fewer ejecta for Titan at v_i = 0.05-4 m/s.

    *The grain that crosses the budget* (``last_grain``). ``"strict"``: a grain that would overdraw a
    checked budget is not ejected and the sequence stops; budgets are never exceeded but the count is
    biased high, because the crossing grain is size-biased (inspection paradox): for large budgets the
    excess tends to E[X^2]/(2 E[X]^2) - 1 grains (X the cost of one grain; monodisperse bed: +2 for the
    energy cost, where E[X^2]/E[X]^2 = 6, and 0 for a purely streamwise momentum cost), measured as
    +13 to +20 % for momentum-limited Titan impacts and +74 % at v_i = 0.05 m/s where energy binds.
    ``"reserve"`` (default): before each grain, it is ejected if the remaining budget is at least a reserve
    R = U X~ drawn once per impact, U ~ U(0, 1) and X~ from the cost-weighted (size-biased) law of one
    grain's cost, and it then takes whatever it costs (the last one may overdraw). R has the
    stationary-excess law of the cost, which turns the count into a stationary renewal count:
    E[N | budget] = budget/<cost> exactly (Wald). With ``budget="expected"`` the sampler's mean is then
    exactly :func:`sampler_splash_number`'s N_s, the budget being linear in the rebound outcome.
    Exception: with <cos beta_s> < 2/pi some ejecta move upwind (negative momentum cost) and the
    momentum count is unbiased only approximately.

    Parameters
    ----------
    v_i : array_like
        Impact speed [m s-1], >= 0.
    d_i : array_like
        Impactor diameter [m], > 0.
    alpha_i : array_like
        Impact angle from the horizontal [rad], in (0, pi/2].
    env : Environment
        Planet and bed.
    rng : numpy.random.Generator
        Source of randomness; the same seed gives the same sample.
    params : SplashParameters
        eps_r, eps_f, mu_f and cos_beta_s are used; mu_r, r_e, r_m and cos_alpha_s are closed-form
        quantities the sampler replaces by its own laws.
    coeffs : SplashCoefficients
        mu, a, b of S3.
    rebound_model : {"comola2022", "kok2009"}
        gamma of S9.
    E_c : float
        Cohesive energy sink per ejected grain [J], >= 0 (default 0).
    alpha_r_mean, alpha_s_mean : float
        Means of the parent exponential rebound and ejection angle laws [rad] (40 and 60 deg, Kok et al.
        2012 via S3).
    delta_eps : float
        Half-width of delta' of S3 [-], in [0, 0.5).
    budget : {"expected", "both"}
        Which budget ends the sequence (see above).
    last_grain : {"reserve", "strict"}
        Rule for the grain that crosses the budget (see above).
    max_ejecta : int
        Upper limit of ejecta per impact; an impact expected to exceed half of it raises ``ValueError``.

    Returns
    -------
    SplashSample

    Raises
    ------
    ValueError
        Bad impact inputs (as :func:`splash_number`), ``rng`` not a ``numpy.random.Generator``, bad
        option values, or an impact that would eject more than ``max_ejecta`` grains.
    """
    env = _check_env(env)
    _check_models(params, coeffs)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), got {rng!r}")
    if last_grain not in ("reserve", "strict"):
        raise ValueError(f"last_grain must be 'reserve' or 'strict', got {last_grain!r}")
    if budget not in ("expected", "both"):
        raise ValueError(f"budget must be 'expected' or 'both', got {budget!r}")
    _check_sampler_options(alpha_r_mean, alpha_s_mean, delta_eps)
    if not (isinstance(E_c, (int, float)) and math.isfinite(E_c) and E_c >= 0):
        raise ValueError(f"E_c must be a finite number >= 0 J, got {E_c!r}")
    if not (isinstance(max_ejecta, (int, np.integer)) and max_ejecta >= 1):
        raise ValueError(f"max_ejecta must be an integer >= 1, got {max_ejecta!r}")
    gm = _gamma_of(rebound_model, None)
    v, d, a = _check_inputs(v_i, d_i, alpha_i)
    shape = v.shape
    v = np.ascontiguousarray(v, dtype=np.float64).reshape(-1)
    d = np.ascontiguousarray(d, dtype=np.float64).reshape(-1)
    a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1)

    n_e, n_m, vs, p_r, m_i, cos_ai = _sampler_closed_form(
        v, d, a, env, params, coeffs, gm, E_c, alpha_r_mean, alpha_s_mean, delta_eps
    )
    expect = np.minimum(n_e, n_m)
    if expect.size and np.max(expect) > 0.5 * max_ejecta:
        k = int(np.argmax(expect))
        raise ValueError(
            f"impact {k} (v_i = {v[k]:g} m/s) would eject about {expect[k]:.3g} grains, more than "
            f"max_ejecta/2 = {max_ejecta / 2:g}; raise max_ejecta"
        )
    capacity = int(min(1.3 * float(np.sum(expect)) + 4.0 * v.size + 64.0, 2**31))
    s2 = math.log1p(env.sigma_d_rel**2)
    n = v.size
    reb, lim_e = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
    v_r, a_r, er, mr, b_e, b_m, s_e, s_m = (np.zeros(n) for _ in range(8))
    n_ej, offsets = np.zeros(n, dtype=np.int64), np.zeros(n + 1, dtype=np.int64)
    d_s, v_s, al_s, be_s, overflow = _sample_kernel(
        rng, v, np.ascontiguousarray(cos_ai), np.ascontiguousarray(m_i), np.ascontiguousarray(vs),
        np.ascontiguousarray(p_r), np.ascontiguousarray(n_e <= n_m), budget == "both",
        float(params.eps_r), float(params.eps_f), float(params.mu_f), float(delta_eps),
        float(alpha_r_mean), float(alpha_s_mean), azimuth_half_width(params.cos_beta_s),
        math.log(env.d_mean) - 0.5 * s2, math.sqrt(s2), float(env.rho_p), float(E_c),
        last_grain == "strict", int(max_ejecta), capacity,
        reb, v_r, a_r, er, mr, b_e, b_m, s_e, s_m, lim_e, n_ej, offsets,
    )
    if overflow >= 0:
        raise ValueError(f"impact {overflow} ejected max_ejecta = {max_ejecta} grains; raise max_ejecta")
    return SplashSample(
        rebound=reb, v_r=v_r, alpha_r=a_r, eps_r=er, mu_r=mr, v_s_mean=vs,
        energy_budget=b_e, momentum_budget=b_m, energy_spent=s_e, momentum_spent=s_m,
        energy_limited=lim_e, n_ejecta=n_ej, offsets=offsets, d_s=d_s, v_s=v_s, alpha_s=al_s,
        beta_s=be_s, shape=shape,
    )
