"""titanflux: wind-blown sand transport on Titan (and Earth) from climate-model output.

Implements the system of Comola et al. (2022, GRL) and its supplement: a cohesive splash model (S1),
the smooth/transitional/rough wind profile (S4), the intermittency factor (S5) and the mass flux (eq. 6),
applied point-wise to GCM fields and accumulated over a Titan year.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("titanflux")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
