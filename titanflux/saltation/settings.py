"""Settings of the saltation simulator (one frozen dataclass) and the registries of its named options.

Every default below is documented with its source or reason (physics.md "Saltation simulator"). The
registries resolve the ``splash``, ``profile`` and ``bed`` names of :func:`titanflux.saltation.steady_state`
and the CLI; the budget and angle rules of the S3 splash are :class:`titanflux.saltation.splash_laws.SamplerOptions`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from titanflux.core.registry import Registry
from titanflux.physics.splash import SplashCoefficients, SplashParameters
from titanflux.saltation.splash_laws import SamplerOptions

__all__ = ["SPLASH_MODES", "PROFILE_MODES", "BED_LAWS", "SaltationSettings"]

#: Splash modes: the cohesive splash of the supplement (S3, S9 with gamma = 2 s/m, one-diameter cut-off)
#: or COMSALT's original (Kok & Renno 2009), for comparison and regression.
SPLASH_MODES: Registry[int] = Registry(
    "splash mode",
    {"comola2022": 0, "kok2009": 1},
    descriptions={
        "comola2022": "cohesive S3 splash (Comola et al. 2022), stochastic sampler with Table S1 laws",
        "kok2009": "COMSALT's original splash and launch-angle laws (Kok & Renno 2009)",
    },
    case_sensitive=True,
)
#: Wind-profile modes: S4 smooth-to-rough in air-stress form, or the rough profile z0 = d/30.
PROFILE_MODES: Registry[str] = Registry(
    "profile mode",
    {"s4": "s4", "rough": "rough"},
    descriptions={
        "s4": "smooth-to-rough profile of supplement S4 (Pahtz et al. 2012 z0, viscous-sublayer blend)",
        "rough": "rough-wall log law with z0 = d/30 ('without viscous sublayer', Figure S4)",
    },
    case_sensitive=True,
)
#: Bed grain-size laws: one size (the tables, as COMSALT's threshold runs) or the preset's lognormal spread.
BED_LAWS: Registry[str] = Registry(
    "bed law",
    {"monodisperse": "monodisperse", "lognormal": "lognormal"},
    descriptions={
        "monodisperse": "all grains of diameter d (default; COMSALT's threshold runs)",
        "lognormal": "lognormal diameters with the preset's relative spread sigma_d/<d>",
    },
    case_sensitive=True,
)


@dataclass(frozen=True)
class SaltationSettings:
    """Numerical and model settings of :func:`~titanflux.saltation.steady_state` and
    :func:`~titanflux.saltation.impact_threshold`.

    Attributes
    ----------
    n_slots : int
        Grain slots advanced together (1024), a multiple of ``block_size``.
    block_size : int
        Slots per block; each block has its own seeded generator (``SeedSequence(seed).spawn``), so results do
        not depend on the number of threads. 64.
    threads : int
        Threads that run blocks (results are identical for any value). Default 2 (the CI machine).
    dt : float or None
        Base time step [s]; None: the smallest of 7.5 ms (COMSALT's findImpThr step), 0.15 tau_r at a typical
        saltation slip of 10 u* and 0.5 tau_r at the largest relative speed (the wind at the grid top), tau_r
        the grain response time. A value above tau_r at the largest relative speed is refused.
    t_iteration : float or None
        Simulated time per iteration [s]; None: 25 u*/g (about ten hops per slot).
    n_burn : int
        Iterations before statistics are kept (spin-up of the closure). 6.
    batch_iterations : int
        Iterations per batch of the batch means (2).
    min_batches : int
        Batches before convergence may be declared (6).
    max_iterations : int
        Iterations after which a run stops unconverged (80).
    rel_tol : float
        Target relative standard error of Q, L and <Dv> (0.03); relative, so Titan and Earth fluxes are
        treated alike.
    lnr_tol : float
        Allowed |<ln(created/lost)>| beyond 3 standard errors in a splash-sustained steady state (0.05).
    closure_gain : float
        Fraction of the Newton step of the closure update of the surface friction velocity (0.5).
    slope0 : float
        Initial d ln(created/lost)/d ln u*_s of the closure, refined by regression over the iterations (3;
        about 2 on Titan and 5 on Earth in the runs made here).
    profile_relaxation : float
        Weight of the newest grain-borne stress profile in its running mean (0.5).
    turbulence : bool
        Lagrangian stochastic velocity fluctuations (True).
    bed : {"monodisperse", "lognormal"}
        Bed grain-size law (:data:`BED_LAWS`).
    sampler : SamplerOptions
        Options of the S3 splash (angle laws, cut-off, budget and last-grain rules); default budget
        ``"expected"`` (sensitivity case ``"both"``).
    params : SplashParameters
        Table S1 parameters.
    coeffs : SplashCoefficients
        mu, a, b of S3 (default: the DEM fit ``dem_titan``, physics.md 10.3).
    E_c : float
        Cohesive energy sink per ejected grain [J] (0, physics.md 2.1).
    magnus_sign_x : float
        +1: Magnus force perpendicular to the relative velocity; -1: COMSALT's sign of its horizontal part.
    spin_mean, spin_sd : float
        Launch-spin law N(mean, sd) [rad/s], clipped at 3.3 sd: 2 pi 400 and 2 pi 500 (COMSALT, White &
        Schulz 1977 Earth measurements; kept for Titan, physics.md 9 open question 10).
    t_susp_factor : float
        A grain airborne longer than ``t_susp_factor u*/g`` (about 2.5 times the longest ballistic flight,
        whose launch speeds stay below ~20 u*) or above the grid top is lost to suspension (100).
    pool_size : int
        Ring buffer of recent ejecta per block (4096).
    diag_every : int
        Every k-th grid node carries the level-crossing momentum diagnostic of the budget test (8; 0 off).
    fluid_threshold : float or None
        Prescribed u*ft [m/s] for aerodynamic entrainment; None: :func:`titanflux.physics.thresholds.fluid_threshold`.
    threshold_slots : int
        Slots of one impact-threshold evaluation (1024).
    threshold_time : float or None
        Measured time of one threshold evaluation [s] after a spin-up of a third of it; None: 100 u/g.
    threshold_seeds : (int, int)
        Minimum and maximum number of independent seeds of the threshold's standard error (3, 8).
    """

    n_slots: int = 1024
    block_size: int = 64
    threads: int = 2
    dt: float | None = None
    t_iteration: float | None = None
    n_burn: int = 6
    batch_iterations: int = 2
    min_batches: int = 6
    max_iterations: int = 80
    rel_tol: float = 0.03
    lnr_tol: float = 0.05
    closure_gain: float = 0.5
    slope0: float = 3.0
    profile_relaxation: float = 0.5
    turbulence: bool = True
    bed: str = "monodisperse"
    sampler: SamplerOptions = field(default_factory=SamplerOptions)
    params: SplashParameters = field(default_factory=SplashParameters)
    coeffs: SplashCoefficients = field(default_factory=SplashCoefficients)
    E_c: float = 0.0
    magnus_sign_x: float = 1.0
    spin_mean: float = 2.0 * math.pi * 400.0
    spin_sd: float = 2.0 * math.pi * 500.0
    t_susp_factor: float = 100.0
    pool_size: int = 4096
    diag_every: int = 8
    fluid_threshold: float | None = None
    threshold_slots: int = 1024
    threshold_time: float | None = None
    threshold_seeds: tuple[int, int] = (3, 8)

    def __post_init__(self) -> None:
        ints = ("n_slots", "block_size", "threads", "n_burn", "batch_iterations", "min_batches", "max_iterations",
                "pool_size", "threshold_slots")
        for name in ints:
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
                raise ValueError(f"SaltationSettings.{name} must be an integer >= 1, got {value!r}")
        if self.n_slots % self.block_size or self.threshold_slots % self.block_size:
            raise ValueError(
                f"SaltationSettings.n_slots ({self.n_slots}) and threshold_slots ({self.threshold_slots}) must be "
                f"multiples of block_size ({self.block_size})"
            )
        if not (isinstance(self.diag_every, int) and self.diag_every >= 0):
            raise ValueError(f"SaltationSettings.diag_every must be an integer >= 0, got {self.diag_every!r}")
        positive = ("rel_tol", "lnr_tol", "closure_gain", "slope0", "profile_relaxation", "spin_sd", "t_susp_factor")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"SaltationSettings.{name} must be a finite number > 0, got {value!r}")
        for name in ("dt", "t_iteration", "fluid_threshold", "threshold_time"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"SaltationSettings.{name} must be None or a finite number > 0, got {value!r}")
        if not (math.isfinite(self.spin_mean)):
            raise ValueError(f"SaltationSettings.spin_mean must be finite, got {self.spin_mean!r}")
        if self.closure_gain > 1 or self.profile_relaxation > 1:
            raise ValueError("SaltationSettings.closure_gain and profile_relaxation must be <= 1")
        if self.magnus_sign_x not in (1.0, -1.0):
            raise ValueError(f"SaltationSettings.magnus_sign_x must be +1 or -1, got {self.magnus_sign_x!r}")
        if not isinstance(self.turbulence, bool):
            raise ValueError(f"SaltationSettings.turbulence must be True or False, got {self.turbulence!r}")
        BED_LAWS.resolve(self.bed)
        for name, kind in (("sampler", SamplerOptions), ("params", SplashParameters), ("coeffs", SplashCoefficients)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"SaltationSettings.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if not (isinstance(self.E_c, (int, float)) and math.isfinite(self.E_c) and self.E_c >= 0):
            raise ValueError(f"SaltationSettings.E_c must be a finite number >= 0 J, got {self.E_c!r}")
        lo, hi = self.threshold_seeds
        if not (isinstance(lo, int) and isinstance(hi, int) and 2 <= lo <= hi):
            raise ValueError(f"SaltationSettings.threshold_seeds must be (min, max) with 2 <= min <= max, got {self.threshold_seeds!r}")

    def as_dict(self) -> dict:
        """All settings as plain values (for provenance)."""
        return asdict(self)
