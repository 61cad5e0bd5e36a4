"""Bonded-particle DEM of granular splash (supplement S2) and the fit of the splash coefficients mu, a, b.

Spheres with translation and rotation under gravity, linear spring-dashpot contacts with an incremental
tangential spring and a Coulomb cap (Cundall & Strack 1979), and contact bonds that also act in tension and
break at F_phi in tension or in shear (Potyondy & Cundall 2004), integrated with velocity Verlet; neighbour
search by cell lists and the energy accounting in compiled code (numba). docs/physics.md, "DEM of granular
splash (S2)", describes the model; this subpackage imports only core, environment and physics.

Public API: :func:`make_bed` / :class:`Bed`, :func:`splash_event` / :class:`SplashEvent`,
:func:`splash_campaign`, :func:`fit_splash_coefficients` / :class:`SplashFit`, :class:`DEMParameters`.
"""

from titanflux.dem.bed import Bed, make_bed
from titanflux.dem.campaign import campaign_statistics, splash_campaign
from titanflux.dem.engine import DEMRunError, EnergyBudget, EnergyGrowthError, NonFiniteStateError, System
from titanflux.dem.fit import SplashFit, fit_splash_coefficients, write_splash_coefficients
from titanflux.dem.params import AFTER_BREAK, BREAK_RULES, DEMParameters
from titanflux.dem.splash import SplashEvent, SplashFrames, splash_event

__all__ = [
    "Bed",
    "make_bed",
    "SplashEvent",
    "SplashFrames",
    "splash_event",
    "splash_campaign",
    "campaign_statistics",
    "SplashFit",
    "fit_splash_coefficients",
    "write_splash_coefficients",
    "DEMParameters",
    "BREAK_RULES",
    "AFTER_BREAK",
    "System",
    "EnergyBudget",
    "DEMRunError",
    "EnergyGrowthError",
    "NonFiniteStateError",
]
