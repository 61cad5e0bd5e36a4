"""Cohesive splash model, analytical path (supplement S1): splash speed, rebound, number of splashed grains.

The module is long because it holds all of S1 in one place (speeds, rebound, ejecta numbers and the
lognormal-bed moments they share, with the input checks the sampler and the DEM fit reuse).

The ensemble means of supplement S1 (physics.md sections 1.2, 1.3, 2, 10.3-10.5)::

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

Ejecta that cannot rise one mean diameter are not splashed grains (physics.md "Saltation simulator",
section "Splash"; the DEM's definition of a splashed grain, supplement S2): :func:`splash_number` counts only
the ejecta with ``v_s sin(alpha_s) >= sqrt(2 g <d>)`` (:func:`rise_speed`;
:func:`titanflux.physics.ejection.rise_probability`), so that ``N_s = P_rise min(N_E, N_M)`` -> 0 as v_i -> 0
(without the cut-off N_s tends to a positive constant on a loose bed, because <v_s> is proportional to v_i
there, and no impact threshold exists). ``N_E`` and ``N_M``
stay the numbers of grains the budgets set in motion; the ones that fall back are part of the energy and
momentum given to the bed. The ejection elevation law is a truncated exponential on (0, pi/2] whose mean
cosine is Table S1's <cos alpha_s> (:func:`titanflux.physics.ejection.truncated_exponential_scale`: scale
42.1 deg for 0.80); the angle laws and the rise probability are :mod:`titanflux.physics.ejection`.

The stochastic sampler of supplement S3 (``sample_splash``) is the saltation simulator's splash step and
lives in :mod:`titanflux.saltation.splash_step`; it builds on the public names of this module.

Coefficients mu, a, b of S3 are named sets (:data:`SPLASH_COEFFICIENT_SETS`,
:meth:`SplashCoefficients.named`; the registry of shipped files is
:mod:`titanflux.physics.splash_coefficients`). The default set is ``"dem_titan"``, the fit to the
project's bonded-particle DEM on the supplement's full-size beds (docs/physics.md section 12,
``titanflux/data/splash_coefficients_titan.csv``); the shipped threshold tables were made with it. The earlier
placeholders of physics.md 10.3 stay selectable as the set ``"provisional"``, labelled provisional.

This module is long because the closed-form S1 chain (input checks, speeds, rebound, the two budgets, the
correlation clipping and the one-diameter cut-off) shares its checks and size factors; splitting it would
scatter one equation chain over several files.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from scipy.integrate import quad
from scipy.special import log_ndtr

from titanflux.environment import Environment
from titanflux.core.validation import checked_array
from titanflux.physics.bonds import bond_energy, bond_stiffness, bond_strength
from titanflux.physics.ejection import rise_probability, truncated_exponential_scale
from titanflux.physics.splash_coefficients import COEFFICIENT_FILES, DEFAULT_SET, coefficient_values

__all__ = [
    "check_impacts",
    "check_environment",
    "check_splash_models",
    "rebound_gamma",
    "ejection_angle_scale",
    "rise_speed",
    "SplashParameters",
    "SplashCoefficients",
    "SPLASH_COEFFICIENT_SETS",
    "SplashNumber",
    "CorrelationClipWarning",
    "REBOUND_MODELS",
    "P_R_MAX",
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
]

#: Asymptotic rebound probability 0.96 of S9 (Anderson & Haff 1991; COMSALT) [V-seed, V-code].
P_R_MAX: float = 0.96
#: gamma of S9 [s m-1] by rebound model: "comola2022" = 2 as printed in S9 [V-seed];
#: "kok2009" = 1, COMSALT's original (Kok & Renno 2009) [V-code] (physics.md 10.5).
REBOUND_MODELS = MappingProxyType({"comola2022": 2.0, "kok2009": 1.0})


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


#: values of the default coefficient set (physics.splash_coefficients.DEFAULT_SET, read once)
_DEFAULT_VALUES = coefficient_values(DEFAULT_SET)


@dataclass(frozen=True)
class SplashCoefficients:
    """Coefficients mu, a, b of the mean splash speed, eq. (S3).

    The field defaults are the set :data:`titanflux.physics.splash_coefficients.DEFAULT_SET`, ``"dem_titan"``:
    the fit to the project's DEM on the supplement's full-size beds (docs/physics.md 12.4-12.5,
    ``titanflux/data/splash_coefficients_titan.csv``). Registered sets are selected
    by name with :meth:`named` (:data:`SPLASH_COEFFICIENT_SETS`); ``"provisional"`` holds the earlier
    placeholders mu = 0.13 (COMSALT's alpha_ej = (1 - alpha_R)/2.5 at mean alpha_R = sqrt(0.45) [V-code
    derived]), a = 0.020 (COMSALT's ``a_splash``, Kok & Renno 2009 [V-code]) and b = 1 (the isolated-grain
    energy argument of S1 [RECON]).

    Attributes
    ----------
    mu : float
        Fraction of the impactor momentum given to the ejecta [-], >= 0 (default: the DEM fit, 0.298).
    a : float
        Ejecta-number coefficient [-], > 0 (default: the DEM fit, 0.074).
    b : float
        Weight of the cohesive term [-], >= 0 (default: the DEM fit, 1.38).
    provisional : bool
        True for the placeholders and for a fit whose file says provisional (physics.md 10.3).
    source : str
        Provenance of the values.
    """

    mu: float = _DEFAULT_VALUES["mu"]
    a: float = _DEFAULT_VALUES["a"]
    b: float = _DEFAULT_VALUES["b"]
    provisional: bool = _DEFAULT_VALUES["provisional"]
    source: str = field(default=_DEFAULT_VALUES["source"])

    @classmethod
    def named(cls, name: str) -> "SplashCoefficients":
        """The registered coefficient set ``name`` (a key of :data:`SPLASH_COEFFICIENT_SETS`).

        Raises
        ------
        ValueError
            If ``name`` is not registered; the message lists the choices.
        """
        if name not in SPLASH_COEFFICIENT_SETS:
            raise ValueError(f"splash coefficient set must be one of {sorted(SPLASH_COEFFICIENT_SETS)}, got {name!r}")
        return SPLASH_COEFFICIENT_SETS[name]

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


def _coefficient_set(name: str) -> SplashCoefficients:
    v = coefficient_values(name)
    return SplashCoefficients(mu=v["mu"], a=v["a"], b=v["b"], provisional=v["provisional"], source=v["source"])


#: Registered coefficient sets (name -> SplashCoefficients): "provisional" and every shipped DEM fit
#: (titanflux.physics.splash_coefficients.COEFFICIENT_FILES).
SPLASH_COEFFICIENT_SETS = MappingProxyType(
    {name: _coefficient_set(name) for name in ("provisional", *COEFFICIENT_FILES)}
)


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


def check_impacts(v_i, d_i, alpha_i=None) -> tuple[np.ndarray, ...]:
    """Checked float64 impact arrays (v_i >= 0 m/s, d_i > 0 m, alpha_i in (0, pi/2] rad), broadcast together.

    The input check of every splash function (this module and the S3 sampler of
    :mod:`titanflux.saltation.splash_step`).

    Raises
    ------
    ValueError
        Naming the argument: not numeric, NaN, infinite, out of range, or shapes that do not broadcast.
    """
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


def check_environment(env) -> Environment:
    """``env`` if it is an :class:`~titanflux.environment.Environment`, else a ``ValueError`` naming ``env``."""
    if not isinstance(env, Environment):
        raise ValueError(f"env must be a titanflux.environment.Environment (Titan(), Earth()), got {env!r}")
    return env


def check_splash_models(params, coeffs) -> None:
    """``ValueError`` unless ``params`` is a :class:`SplashParameters` and ``coeffs`` a :class:`SplashCoefficients`."""
    if not isinstance(params, SplashParameters):
        raise ValueError(f"params must be a SplashParameters, got {params!r}")
    if not isinstance(coeffs, SplashCoefficients):
        raise ValueError(f"coeffs must be a SplashCoefficients, got {coeffs!r}")


def _out(arr: np.ndarray):
    return arr[()] if arr.ndim == 0 else arr


# ----------------------------------------------------------------------------------------------------
# Bonds (S1)
# ----------------------------------------------------------------------------------------------------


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
    env = check_environment(env)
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
    env = check_environment(env)
    G1, _ = size_factors(env.sigma_d_rel)
    return (math.pi / 6.0) * env.rho_p * env.d_mean**3 * G1


def cohesive_speed_term(env: Environment, coeffs: SplashCoefficients = SplashCoefficients()) -> float:
    """Cohesive term of S3 in units of sqrt(g<d>): b sqrt(2 (1 - delta) phi/(<m> g <d>)) [-].

    ``phi`` is the bond energy at the mean diameter (:func:`cohesive_bond_energy`), ``<m>`` the mean grain
    mass (:func:`mean_grain_mass`). Zero for loose beds (``beta_splash = 0``).
    """
    env = check_environment(env)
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
        mu, a, b (default: the set ``DEFAULT_SET``, "dem_titan").

    Returns
    -------
    numpy.ndarray or float
        <v_s> [m s-1], broadcast shape of ``v_i`` and ``d_i``.
    """
    env = check_environment(env)
    v, d = check_impacts(v_i, d_i)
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
    env = check_environment(env)
    (v, d) = check_impacts(v_i, env.d_mean)
    return _out(np.asarray(_mean_splash_speed(v, d, env, coeffs, env.grain_mass, env.d_mean)))


# ----------------------------------------------------------------------------------------------------
# Rebound probability (S9)
# ----------------------------------------------------------------------------------------------------


def rebound_gamma(model: str, gamma: float | None = None) -> float:
    """gamma of S9 [s m-1]: ``gamma`` if given (checked > 0), else :data:`REBOUND_MODELS` [``model``].

    Raises
    ------
    ValueError
        For an unknown ``model`` (listing the choices) or a bad ``gamma``.
    """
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
    gm = rebound_gamma(model, gamma)
    v = _float_array("v_i", v_i)
    if (v < 0).any():
        raise ValueError(f"v_i must be >= 0 m/s, got a minimum of {v.min()!r}")
    return _out(np.asarray(-P_R_MAX * np.expm1(-gm * v)))


# ----------------------------------------------------------------------------------------------------
# One-diameter rise of a splashed grain (angle laws and P_rise: titanflux.physics.ejection)
# ----------------------------------------------------------------------------------------------------


def ejection_angle_scale(params: "SplashParameters") -> float:
    """Scale theta_s [rad] of the ejection elevation law on (0, pi/2] with <cos alpha_s> = ``params.cos_alpha_s``.

    The law the closed form's cut-off (:func:`rise_probability`) and the default S3 sampler both use
    (42.1 deg for Table S1's 0.80; :func:`truncated_exponential_scale`).
    """
    if not isinstance(params, SplashParameters):
        raise ValueError(f"params must be a SplashParameters, got {params!r}")
    return truncated_exponential_scale(float(params.cos_alpha_s))


def rise_speed(env: Environment, d=None) -> float:
    """Launch speed that lifts a grain by one mean diameter, ``sqrt(2 g <d>)`` [m s-1].

    A splashed grain is one that rises one mean diameter above the bed (the DEM definition, supplement S2);
    an ejectum needs ``v_s sin(alpha_s) >= sqrt(2 g <d>)`` (ballistic, drag and buoyancy neglected: the
    buoyancy change of g is 0.6 % on Titan, 0.05 % on Earth) [RECON, physics.md "Saltation simulator"].

    Parameters
    ----------
    env : Environment
        Supplies g and the mean diameter.
    d : float, optional
        Mean bed diameter [m]; default ``env.d_mean``.
    """
    env = check_environment(env)
    dd = env.d_mean if d is None else float(checked_array("d", d))
    return math.sqrt(2.0 * env.g * dd)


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
        Mean number of splashed grains, ``P_rise min(N_E, N_M)`` (``min(N_E, N_M)`` without the cut-off) [-].
    N_E : numpy.ndarray
        Number of grains set in motion allowed by the energy balance [-].
    N_M : numpy.ndarray
        Number of grains set in motion allowed by the streamwise momentum balance [-].
    v_s : numpy.ndarray
        Mean splash speed <v_s> (S3) [m s-1].
    P_r : numpy.ndarray
        Rebound probability (S9) [-].
    P_rise : numpy.ndarray or float
        Fraction of the grains set in motion that rise one mean diameter (:func:`rise_probability`); 1 without
        the cut-off [-].
    """

    N_s: np.ndarray
    N_E: np.ndarray
    N_M: np.ndarray
    v_s: np.ndarray
    P_r: np.ndarray
    P_rise: np.ndarray | float = 1.0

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
        # written with the ratio v_i/<v_s> so that tiny speeds (v^2 underflowing) keep their finite limit
        ratio = v / vs
        n_e = energy_fraction * mass_ratio * ratio * ratio / (
            2.0 * (1.0 + math.sqrt(5.0) * r_e * G2) + np.where(E_c_per_mass == 0.0, 0.0, 2.0 * E_c_per_mass / (vs * vs))
        )
        n_m = momentum_fraction * mass_ratio * ratio * cos_alpha_i / ((1.0 + r_m * G2) * cos_alpha_s * cos_beta_s)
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
    rise_cutoff: bool = True,
) -> SplashNumber:
    """Mean number of splashed grains N_s = P_rise min(N_E, N_M), eqs. (S4)-(S9) [RECON], with <v_s> (S3).

    Energy and momentum budgets of one impact (physics.md 2.1-2.3; the rebound takes eps_r, mu_r with
    probability P_r)::

        N_E = (1 - P_r eps_r - eps_f) (m_i/<m>) v_i^2 / (2 <v_s>^2 (1 + sqrt(5) r_e G2) + 2 E_c/<m>)
        N_M = (1 - P_r mu_r - mu_f) (m_i/<m>) v_i cos(alpha_i) / (<v_s> (1 + r_m G2) <cos a_s><cos b_s>)

    For a monodisperse bed (c = 0) these are main-text eqs. (4)-(5). If r_e or r_m is not realisable for
    the bed's spread c they are clipped at their admissible bounds with a :class:`CorrelationClipWarning`
    (:func:`clip_correlations`), which keeps both denominators positive (physics.md 10.4).

    *One-diameter cut-off* (``rise_cutoff``, default True): only the grains set in motion that rise one mean
    diameter, ``v_s sin(alpha_s) >= sqrt(2 g <d>)``, are splashed grains (the DEM definition, S2), so
    ``N_s = P_rise min(N_E, N_M)`` with :func:`rise_probability` for ``v_s ~ Exp(<v_s>)`` and the elevation
    law of :func:`ejection_angle_scale` (mean cosine ``params.cos_alpha_s``); the others fall back and their
    energy and momentum stay in the bed. Hence N_s -> 0 as v_i -> 0. Without the cut-off N_s tends to a
    positive constant on a loose bed as v_i -> 0+ (about 9 for the Earth preset, 4-6 on Titan), because
    <v_s> is proportional to v_i there, and every impact more than replaces itself.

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
        mu, a, b of S3 (default: the set ``DEFAULT_SET``, "dem_titan").
    rebound_model : {"comola2022", "kok2009"}
        gamma of S9: 2 s/m or 1 s/m (physics.md 10.5).
    E_c : float
        Optional cohesive energy sink per splashed grain [J], >= 0; default 0 (physics.md 2.1). A strict
        S1 accounting uses :func:`strict_cohesive_sink`.
    rise_cutoff : bool
        Count only the grains that rise one mean diameter (default); False gives ``min(N_E, N_M)``.

    Returns
    -------
    SplashNumber
        N_s, N_E, N_M, <v_s>, P_r, P_rise with the broadcast shape of ``v_i, d_i, alpha_i``.

    Raises
    ------
    ValueError
        Negative, NaN or infinite ``v_i``; ``d_i <= 0``; ``alpha_i`` outside (0, pi/2]; shapes that do not
        broadcast; unknown ``rebound_model``; ``E_c`` negative or not finite.
    """
    env = check_environment(env)
    check_splash_models(params, coeffs)
    if not (isinstance(E_c, (int, float)) and math.isfinite(E_c) and E_c >= 0):
        raise ValueError(f"E_c must be a finite number >= 0 J, got {E_c!r}")
    gm = rebound_gamma(rebound_model, None)
    v, d, a = check_impacts(v_i, d_i, alpha_i)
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
    if not isinstance(rise_cutoff, (bool, np.bool_)):
        raise ValueError(f"rise_cutoff must be True or False, got {rise_cutoff!r}")
    p_rise = np.ones(np.shape(vs))
    if rise_cutoff:
        p_rise = np.asarray(rise_probability(vs, rise_speed(env), ejection_angle_scale(params)))
    return SplashNumber(
        N_s=_out(p_rise * np.minimum(n_e, n_m)), N_E=_out(n_e), N_M=_out(n_m), v_s=_out(np.asarray(vs)),
        P_r=_out(p_r), P_rise=_out(p_rise),
    )
