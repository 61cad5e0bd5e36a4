"""Drift-potential statistics and direction sectors on plain arrays (Fryberger & Dean 1979).

Pure numpy functions, the reference for the out-of-core accumulation of :mod:`titanflux.climatology`:

* :func:`sector_index`, :func:`sector_centres`, :func:`sector_bounds` -- the sector convention shared by the
  climatology, its netCDF output and the drift roses of :mod:`titanflux.plotting.roses`;
* :func:`sector_totals` -- weighted transported mass by direction, the table a rose is drawn from;
* :func:`drift_potential` -- DP, RDP, RDD and RDP/DP with the titanflux mass flux as the weight;
* :func:`fryberger_weight`, :func:`fryberger_drift_potential` -- the classic Fryberger & Dean (1979) drift
  potential from wind speed in knots with a 12-knot threshold, for comparisons with terrestrial dune fields.

Sector convention
-----------------
``n`` sectors of width ``w = 360/n`` degrees; sector ``k`` is centred on the azimuth ``k w`` (degrees clockwise
from north) and covers the half-open interval ``[k w - w/2, k w + w/2)`` (modulo 360), so sector 0 is centred on
north. With ``convention="to"`` (the default, :mod:`titanflux.core.direction`) a vector falls in the sector of the
direction it points to -- where the sand goes; ``convention="from"`` uses the direction it comes from (the
meteorological wind-rose convention). Zero vectors carry no weight and so belong to no sector in practice.

Drift potentials (Fryberger & Dean 1979, "Dune forms and wind regime", USGS Prof. Paper 1052)
---------------------------------------------------------------------------------------------
With a weight ``q_i >= 0`` and direction ``theta_i`` for every sample (or a vector ``Q_i`` whose length is the
weight)::

    DP  = sum_i |Q_i| dt_i                         drift potential (total transported mass per unit width)
    RDP = | sum_i Q_i dt_i |                       resultant drift potential
    RDD = azimuth of sum_i Q_i dt_i ("to")         resultant drift direction
    RDP/DP in [0, 1]                               directional variability (1: unidirectional)

Classic Fryberger: ``q = V^2 (V - V_t) t`` with ``V`` the wind speed in knots at 10 m, ``V_t = 12`` knots and
``t`` the time the wind blew as a percentage of the record, in "vector units" (VU).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from titanflux.core.direction import Convention, check_convention

__all__ = [
    "KNOT_M_S",
    "FRYBERGER_THRESHOLD_KNOTS",
    "DriftStatistics",
    "check_n_sectors",
    "sector_width",
    "sector_centres",
    "sector_bounds",
    "sector_index",
    "azimuth_deg",
    "pseudo_azimuth",
    "sector_pseudo_boundaries",
    "sector_of_components",
    "sector_lookup_table",
    "pseudo_azimuth_nb",
    "sector_from_table_nb",
    "sector_totals",
    "drift_potential",
    "fryberger_weight",
    "fryberger_drift_potential",
]

#: One international knot in m s-1: 1852 m per hour, exact by definition (BIPM SI brochure, table 8) [STD].
KNOT_M_S: float = 1852.0 / 3600.0
#: Fryberger & Dean (1979) sand-moving threshold wind speed at 10 m [knots] [STD].
FRYBERGER_THRESHOLD_KNOTS: float = 12.0

_RAD2DEG = 180.0 / np.pi  # the one degree conversion used here and in the compiled accumulator


class DriftStatistics(NamedTuple):
    """Drift potential, resultant drift potential and direction (Fryberger & Dean 1979).

    Attributes
    ----------
    dp : numpy.ndarray
        Drift potential DP, sum of weights times durations (units of the weight times those of the durations).
    rdp : numpy.ndarray
        Resultant drift potential RDP, length of the vector sum (same units as ``dp``).
    rdd : numpy.ndarray
        Resultant drift direction RDD [degrees clockwise from north, "to"]; NaN where RDP = 0.
    ratio : numpy.ndarray
        RDP/DP [-]; NaN where DP = 0.
    """

    dp: np.ndarray
    rdp: np.ndarray
    rdd: np.ndarray
    ratio: np.ndarray


def check_n_sectors(n_sectors) -> int:
    """Validate a number of direction sectors.

    Parameters
    ----------
    n_sectors : int
        Number of sectors, >= 1.

    Returns
    -------
    int
        The same number.

    Raises
    ------
    ValueError
        If ``n_sectors`` is not an integer >= 1.
    """
    if isinstance(n_sectors, bool) or not isinstance(n_sectors, (int, np.integer)) or n_sectors < 1:
        raise ValueError(f"n_sectors must be an integer >= 1, got {n_sectors!r}")
    return int(n_sectors)


def sector_width(n_sectors: int) -> float:
    """Angular width of one sector, 360/n [degrees]."""
    return 360.0 / check_n_sectors(n_sectors)


def sector_centres(n_sectors: int) -> np.ndarray:
    """Centre azimuths of the sectors, ``k * 360/n`` for k = 0..n-1 [degrees clockwise from north]."""
    return np.arange(check_n_sectors(n_sectors), dtype=np.float64) * sector_width(n_sectors)


def sector_bounds(n_sectors: int) -> np.ndarray:
    """Bounds of the sectors, shape (n, 2): ``[centre - w/2, centre + w/2]`` [degrees].

    The first sector's lower bound is negative (``-w/2``) so that every pair increases; read it modulo 360.
    """
    c = sector_centres(n_sectors)
    half = 0.5 * sector_width(n_sectors)
    return np.stack([c - half, c + half], axis=-1)


def azimuth_deg(east, north) -> np.ndarray:
    """Azimuth ``atan2(east, north)`` in degrees, in (-180, 180] (no wrapping; see :func:`sector_index`)."""
    return np.arctan2(np.asarray(east, dtype=np.float64), np.asarray(north, dtype=np.float64)) * _RAD2DEG


def sector_index(azimuth, n_sectors: int) -> np.ndarray:
    """Sector of each azimuth: ``floor(mod(azimuth, 360)/w + 1/2) mod n``, with ``w = 360/n``.

    Parameters
    ----------
    azimuth : array_like
        Degrees clockwise from north (any real value; read modulo 360).
    n_sectors : int
        Number of sectors.

    Returns
    -------
    numpy.ndarray of int64
        Sector index in ``0 .. n-1``; an azimuth on a boundary goes to the sector that starts there.
    """
    n = check_n_sectors(n_sectors)
    az = np.mod(np.asarray(azimuth, dtype=np.float64), 360.0)
    return np.mod(np.floor(az / (360.0 / n) + 0.5).astype(np.int64), n)


@numba.njit(nogil=True, cache=True, inline="always")
def pseudo_azimuth_nb(x: float, y: float) -> float:
    """Pseudo-azimuth of one vector (x east, y north), for compiled code; see :func:`pseudo_azimuth`."""
    ax = abs(x)
    ay = abs(y)
    s = ax + ay
    r = ax / s if s > 0.0 else 0.0
    east_half = r if y > 0.0 else 2.0 - r  # selects, no branches: the directions of a field are random
    west_half = 2.0 + r if y < 0.0 else 4.0 - r
    return east_half if x >= 0.0 else west_half


@numba.vectorize(["float64(float64, float64)"], cache=True)
def _pseudo_azimuth_ufunc(x, y):  # pragma: no cover - compiled
    return pseudo_azimuth_nb(x, y)


def pseudo_azimuth(east, north) -> np.ndarray:
    """Pseudo-azimuth in [0, 4): a division-only stand-in for the azimuth, strictly increasing with it.

    With ``r = |east| / (|east| + |north|)``: ``r`` from north to east (0 -> 1), ``2 - r`` from east to south,
    ``2 + r`` from south to west, ``4 - r`` from west to north; north is 0, east 1, south 2, west 3. The sector of
    a vector is found by comparing it with the pseudo-azimuths of the sector boundaries
    (:func:`sector_of_components`), which avoids a trigonometric call per sample in the compiled accumulation
    and gives the same sectors as the azimuth up to rounding on a boundary [STD: "diamond angle"]. One
    implementation (:func:`pseudo_azimuth_nb`) serves this function and the compiled climatology.

    Parameters
    ----------
    east, north : array_like
        Vector components (sign of the motion).

    Returns
    -------
    numpy.ndarray
        Pseudo-azimuth in [0, 4); the zero vector gives 2.
    """
    x = np.asarray(east, dtype=np.float64)
    y = np.asarray(north, dtype=np.float64)
    return np.asarray(_pseudo_azimuth_ufunc(x, y))


@numba.njit(nogil=True, cache=True, inline="always")
def sector_from_table_nb(pa: float, count, inner, cells: float, n_sectors: int) -> int:
    """Sector of a pseudo-azimuth with the table of :func:`sector_lookup_table`, for compiled code."""
    ncell = count.shape[0]
    c = min(int(pa * cells), ncell - 1)
    k = count[c] + (1 if pa >= inner[c] else 0)
    return k - n_sectors if k >= n_sectors else k


def sector_pseudo_boundaries(n_sectors: int) -> np.ndarray:
    """Pseudo-azimuths (:func:`pseudo_azimuth`) of the sector starts ``(m + 1/2) 360/n``, m = 0..n-1, ascending."""
    n = check_n_sectors(n_sectors)
    b = np.radians((np.arange(n) + 0.5) * (360.0 / n))
    return pseudo_azimuth(np.sin(b), np.cos(b))


def sector_of_components(east, north, n_sectors: int, convention: Convention = "to") -> np.ndarray:
    """Sector of vectors given by components: the number of sector starts at or below its direction, modulo n.

    Equivalent to ``sector_index(azimuth)`` (sector k covers ``[k w - w/2, k w + w/2)``) except within rounding
    of a boundary; this is the rule the compiled climatology uses, so both give identical sector totals.

    Parameters
    ----------
    east, north : array_like
        Vector components, sign of the motion.
    n_sectors : int
        Number of sectors.
    convention : {"to", "from"}
        Sector of where the vector points or of where it comes from.

    Returns
    -------
    numpy.ndarray of int64
        Sector in 0 .. n-1 (zero vectors get the sector of south; give them zero weight).
    """
    n = check_n_sectors(n_sectors)
    sign = 1.0 if check_convention(convention) == "to" else -1.0
    pa = pseudo_azimuth(sign * np.asarray(east, dtype=np.float64), sign * np.asarray(north, dtype=np.float64))
    return np.mod(np.searchsorted(sector_pseudo_boundaries(n), pa, side="right"), n).astype(np.int64)


def sector_lookup_table(n_sectors: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Lookup table of :func:`sector_of_components` on ``4 K`` equal cells of the pseudo-azimuth.

    For a pseudo-azimuth ``p`` in cell ``c = floor(p K)`` (``K`` a power of two, so ``p K`` is exact), the
    sector is ``(count[c] + (p >= inner[c])) mod n``: ``count[c]`` is the number of sector starts at or below the
    cell's start and ``inner[c]`` the one sector start strictly inside the cell (``inf`` if none). ``K >= n``
    keeps at most one start per cell (starts are at least pi/n apart in pseudo-azimuth).

    Parameters
    ----------
    n_sectors : int
        Number of sectors.

    Returns
    -------
    count : numpy.ndarray of int64
        Shape (4 K,).
    inner : numpy.ndarray of float64
        Shape (4 K,).
    K : float
        Cells per unit of pseudo-azimuth.
    """
    n = check_n_sectors(n_sectors)
    k = float(max(64, 1 << int(math.ceil(math.log2(n)))))
    ncell = int(4 * k)
    bounds = sector_pseudo_boundaries(n)
    starts = np.arange(ncell) / k
    count = np.searchsorted(bounds, starts, side="right").astype(np.int64)
    inner = np.full(ncell, np.inf)
    cells = np.floor(bounds * k).astype(np.int64)
    for b, c in zip(bounds, cells):
        if b > starts[c]:
            if np.isfinite(inner[c]):  # pragma: no cover - excluded by K >= n
                raise AssertionError("two sector starts in one lookup cell")
            inner[c] = b
    return count, inner, k


def _weights_like(weights, shape: tuple[int, ...], axis: int) -> np.ndarray:
    """Durations broadcast along ``axis`` of an array of ``shape``; None means 1 per sample."""
    if weights is None:
        return np.ones(shape)
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim == 1:
        if w.shape[0] != shape[axis]:
            raise ValueError(f"weights has length {w.shape[0]}, expected {shape[axis]} (the sample axis)")
        w = w.reshape([-1 if k == axis else 1 for k in range(len(shape))])
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and >= 0")
    try:
        return np.broadcast_to(w, shape)
    except ValueError as exc:
        raise ValueError(f"weights of shape {w.shape} do not broadcast to {shape}") from exc


def _components(east, north) -> tuple[np.ndarray, np.ndarray]:
    e = np.asarray(east, dtype=np.float64)
    n = np.asarray(north, dtype=np.float64)
    try:
        e, n = np.broadcast_arrays(e, n)
    except ValueError as exc:
        raise ValueError(f"east {e.shape} and north {n.shape} components do not broadcast") from exc
    if e.ndim == 0:
        e, n = e.reshape(1), n.reshape(1)
    return e, n


def sector_totals(
    east, north, weights=None, *, n_sectors: int = 16, convention: Convention = "to", axis: int = 0
) -> np.ndarray:
    """Weighted sector totals of vector samples: sum of ``|Q| dt`` by direction.

    Parameters
    ----------
    east, north : array_like
        Vector components, sign of the motion (e.g. mass flux [kg m-1 s-1]). Samples where either is NaN
        contribute nothing.
    weights : array_like, optional
        Duration of each sample [s] (1-D along ``axis`` or broadcastable); None weighs every sample 1.
    n_sectors : int
        Number of sectors (module docstring for the convention).
    convention : {"to", "from"}
        Bin by where the vector points (``"to"``) or where it comes from (``"from"``).
    axis : int
        Sample (time) axis.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_sectors,) + shape without axis``, in units of |Q| times the weights; its sum over sectors
        equals ``drift_potential(...).dp``.
    """
    n = check_n_sectors(n_sectors)
    check_convention(convention)
    e, nn = _components(east, north)
    axis = axis % e.ndim
    w = _weights_like(weights, e.shape, axis)
    mag = np.hypot(e, nn)
    valid = np.isfinite(mag)
    mass = np.where(valid, mag, 0.0) * w
    k = sector_of_components(np.where(valid, e, 0.0), np.where(valid, nn, 0.0), n, convention)
    out = np.stack([np.where(k == s, mass, 0.0).sum(axis=axis) for s in range(n)])
    return out


def drift_potential(east, north, weights=None, *, axis: int = 0) -> DriftStatistics:
    """DP, RDP, RDD and RDP/DP of vector samples (Fryberger & Dean 1979, module docstring).

    Parameters
    ----------
    east, north : array_like
        Vector components (e.g. the titanflux mass flux [kg m-1 s-1], where the sand goes); NaN samples
        contribute nothing.
    weights : array_like, optional
        Sample durations [s]; None weighs each sample 1.
    axis : int
        Sample axis.

    Returns
    -------
    DriftStatistics
        ``dp`` and ``rdp`` in units of the components times the weights (kg m-1 for a flux in kg m-1 s-1 and
        durations in s), ``rdd`` in degrees ("to"), ``ratio`` = RDP/DP.
    """
    e, nn = _components(east, north)
    axis = axis % e.ndim
    w = _weights_like(weights, e.shape, axis)
    valid = np.isfinite(e) & np.isfinite(nn)
    e = np.where(valid, e, 0.0)
    nn = np.where(valid, nn, 0.0)
    dp = (np.hypot(e, nn) * w).sum(axis=axis)
    se = (e * w).sum(axis=axis)
    sn = (nn * w).sum(axis=axis)
    return _statistics(dp, se, sn)


def _statistics(dp, se, sn) -> DriftStatistics:
    rdp = np.hypot(se, sn)
    with np.errstate(invalid="ignore", divide="ignore"):
        rdd = np.where(rdp > 0, np.mod(azimuth_deg(se, sn), 360.0), np.nan)
        ratio = np.where(dp > 0, rdp / np.where(dp > 0, dp, 1.0), np.nan)
    return DriftStatistics(np.asarray(dp), np.asarray(rdp), rdd, ratio)


def fryberger_weight(speed_knots, *, threshold_knots: float = FRYBERGER_THRESHOLD_KNOTS) -> np.ndarray:
    """Fryberger & Dean (1979) sand-drift weight ``V^2 (V - V_t)`` for ``V > V_t``, else 0 [knots^3].

    Parameters
    ----------
    speed_knots : array_like
        Wind speed at 10 m [knots], >= 0; NaN stays NaN.
    threshold_knots : float
        Threshold speed V_t [knots]; 12 knots in Fryberger & Dean (1979).

    Returns
    -------
    numpy.ndarray
        The weight [knot^3].
    """
    if not (np.isfinite(threshold_knots) and threshold_knots >= 0):
        raise ValueError(f"threshold_knots must be a finite number >= 0, got {threshold_knots!r}")
    v = np.asarray(speed_knots, dtype=np.float64)
    if np.any(v < 0):
        raise ValueError("speed_knots must be >= 0")
    with np.errstate(invalid="ignore"):
        return np.where(v > threshold_knots, v * v * (v - threshold_knots), np.where(np.isnan(v), np.nan, 0.0))


def fryberger_drift_potential(
    u_wind,
    v_wind,
    weights=None,
    *,
    threshold_knots: float = FRYBERGER_THRESHOLD_KNOTS,
    speed_units: str = "m s-1",
    axis: int = 0,
) -> DriftStatistics:
    """Classic Fryberger & Dean (1979) DP, RDP, RDD from wind samples, in vector units (VU).

    ``DP = sum_i V_i^2 (V_i - V_t) t_i`` with ``V`` in knots and ``t_i = 100 dt_i / sum(dt)`` the percentage of the
    record the sample stands for; RDP and RDD from the same weights along the direction the wind blows *to*
    (where the sand goes).

    Parameters
    ----------
    u_wind, v_wind : array_like
        Eastward and northward wind at 10 m, sign of the motion, in ``speed_units``. The caller supplies
        10-m winds (a GCM's reference-height wind should be brought to 10 m first). NaN samples are left out of
        the sums and of the record length.
    weights : array_like, optional
        Sample durations [s]; None: equal.
    threshold_knots : float
        Threshold speed [knots], 12 in Fryberger & Dean (1979).
    speed_units : {"m s-1", "knots"}
        Units of ``u_wind`` and ``v_wind``; m s-1 are converted with :data:`KNOT_M_S`.
    axis : int
        Sample axis.

    Returns
    -------
    DriftStatistics
        ``dp``, ``rdp`` [VU = knot^3 percent], ``rdd`` [degrees, "to"], ``ratio`` [-].
    """
    if speed_units not in ("m s-1", "knots"):
        raise ValueError(f"speed_units must be 'm s-1' or 'knots', got {speed_units!r}")
    e, nn = _components(u_wind, v_wind)
    axis = axis % e.ndim
    if speed_units == "m s-1":
        e, nn = e / KNOT_M_S, nn / KNOT_M_S
    w = _weights_like(weights, e.shape, axis)
    valid = np.isfinite(e) & np.isfinite(nn)
    w = np.where(valid, w, 0.0)
    total = w.sum(axis=axis, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        pct = np.where(total > 0, 100.0 * w / np.where(total > 0, total, 1.0), 0.0)
    e = np.where(valid, e, 0.0)
    nn = np.where(valid, nn, 0.0)
    speed = np.hypot(e, nn)
    q = fryberger_weight(speed, threshold_knots=threshold_knots) * pct
    with np.errstate(invalid="ignore", divide="ignore"):
        ue = np.where(speed > 0, e / np.where(speed > 0, speed, 1.0), 0.0)
        un = np.where(speed > 0, nn / np.where(speed > 0, speed, 1.0), 0.0)
    return _statistics(q.sum(axis=axis), (q * ue).sum(axis=axis), (q * un).sum(axis=axis))
