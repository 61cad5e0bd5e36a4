"""The climatology's compiled accumulators (numba, numpy only): one pass over a time block of fluxes.

:func:`accumulate` adds, per Titan year and grid point, the fields of :data:`ACC_FIELDS` -- time integrals of the
vector mass flux and of |Q|, the valid duration, the durations below, between and above the thresholds, the
eta_q integral, the transport in the intermittent regime and the invalid-sample count -- followed by the
transported mass in each direction sector. Inputs are the mass-flux components [kg m-1 s-1], u* [m s-1], eta_q
and the time weights [s] (:mod:`titanflux.climatology.timeweights`). The offline climatology applies it to dask
blocks (:func:`accumulate_block`); the GCM plugin calls it every step on its arrays. No xarray or dask here.
The module lives in the physics layer, not in :mod:`titanflux.climatology` (which re-exports
:data:`ACC_FIELDS`), because importing any module of a package runs its ``__init__``, and the climatology's
pulls in xarray and dask: the plugin's step path must stay free of them (docs/conventions.md, "Plugin").

Sector rule: the pseudo-azimuth lookup of :func:`titanflux.physics.drift.sector_lookup_table` (identical to
:func:`titanflux.physics.drift.sector_of_components`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from titanflux.physics.drift import KNOT_M_S, pseudo_azimuth_nb, sector_from_table_nb

__all__ = ["ACC_FIELDS", "N_ACC", "accumulate", "accumulate_step", "accumulate_into", "accumulate_block", "accumulate_fryberger", "fryberger_block"]

#: Accumulator fields of the compiled pass, in order; the sector totals follow them.
ACC_FIELDS: tuple[str, ...] = (
    "transport_east",
    "transport_north",
    "drift_potential",
    "valid_duration",
    "duration_below_impact_threshold",
    "duration_between_thresholds",
    "duration_above_fluid_threshold",
    "eta_q_integral",
    "intermittent_transport",
    "invalid_count",
)
#: Number of accumulator fields before the sector totals.
N_ACC = len(ACC_FIELDS)


@numba.njit(nogil=True, cache=True, error_model="numpy")
def accumulate_step(a, e, n, u, eta, wt, it, ft, sign, count, inner, cells, qw_buf):  # pragma: no cover
    """Add one time step of points (1-d inputs) into ``a`` (N_ACC + n_sectors, points) of its year.

    Two loops over the points: a branch-free one (selects only, so it vectorises) for the fixed accumulators
    and the threshold regimes, then the sector totals of the points that carry flux, with the pseudo-azimuth
    lookup table of :func:`titanflux.physics.drift.sector_lookup_table` (identical to
    :func:`titanflux.physics.drift.sector_of_components`). A sample is invalid when any of its four values is
    not finite. ``wt`` [s] is the step's weight; ``it``, ``ft`` are per point; ``qw_buf`` is work space of at
    least as many points. Compiled without fast-math flags: the sums are IEEE, whoever calls it (the block
    accumulator :func:`accumulate_into`, the plugin's fused step :mod:`titanflux.physics.step_kernel`).
    """
    npts = e.shape[0]
    n_sectors = a.shape[0] - N_ACC
    for p in range(npts):
        ev = np.float64(e[p])
        nv = np.float64(n[p])
        uv = np.float64(u[p])
        hv = np.float64(eta[p])
        total = ev + nv + uv + hv
        valid = total - total == 0.0  # False if any value is NaN or infinite
        wv = wt if valid else 0.0
        ev = ev if valid else 0.0
        nv = nv if valid else 0.0
        hv = hv if valid else 0.0
        qw = math.sqrt(ev * ev + nv * nv) * wv
        qw_buf[p] = qw
        below = uv < it[p]
        above = uv > ft[p]
        between = not (below or above)
        a[0, p] += ev * wv
        a[1, p] += nv * wv
        a[2, p] += qw
        a[3, p] += wv
        a[4, p] += wv if below else 0.0
        a[5, p] += wv if between else 0.0
        a[6, p] += wv if above else 0.0
        a[7, p] += hv * wv
        a[8, p] += qw if between else 0.0
        a[9, p] += 0.0 if valid else 1.0
    for p in range(npts):
        qw = qw_buf[p]
        if qw > 0.0:
            pa = pseudo_azimuth_nb(sign * np.float64(e[p]), sign * np.float64(n[p]))
            a[N_ACC + sector_from_table_nb(pa, count, inner, cells, n_sectors), p] += qw


@numba.njit(nogil=True, cache=True, error_model="numpy")
def accumulate_into(acc, e, n, u, eta, w, yidx, it, ft, sign, count, inner, cells):  # pragma: no cover
    """Add one time block, points flattened ((ct, P) inputs), into ``acc`` (n_years, N_ACC + n_sectors, P).

    Per time step :func:`accumulate_step` into the row ``yidx[t]`` with the weight ``w[t]`` [s]; ``it``, ``ft``
    per point. Each point's sums run over time in order, so adding step by step (the plugin) gives the same
    sums as a block whose per-step contributions are added in the same order.
    """
    qw_buf = np.empty(e.shape[1])
    for t in range(e.shape[0]):
        accumulate_step(acc[yidx[t]], e[t], n[t], u[t], eta[t], w[t], it, ft, sign, count, inner, cells, qw_buf)


@numba.njit(nogil=True, cache=True, error_model="numpy")
def accumulate(e, n, u, eta, w, yidx, it, ft, n_years, n_sectors, sign, count, inner, cells):  # pragma: no cover
    """:func:`accumulate_into` a new zero array (n_years, N_ACC + n_sectors, P)."""
    acc = np.zeros((n_years, N_ACC + n_sectors, e.shape[1]))
    accumulate_into(acc, e, n, u, eta, w, yidx, it, ft, sign, count, inner, cells)
    return acc


def _flat(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x).reshape(x.shape[0], -1)


def accumulate_block(e, n, u, eta, w, yidx, it, ft, *, n_years, n_sectors, sign, table):
    """:func:`accumulate` on a (time, lat, lon) block -> (1, N_ACC + n_sectors, n_years, lat, lon) (dask blockwise)."""
    ct, cy, cx = e.shape
    count, inner, cells = table
    out = accumulate(_flat(e), _flat(n), _flat(u), _flat(eta), w, yidx,
                      np.ascontiguousarray(it, dtype=np.float64).reshape(-1),
                      np.ascontiguousarray(ft, dtype=np.float64).reshape(-1),
                      n_years, n_sectors, sign, count, inner, cells)  # fmt: skip
    return np.moveaxis(out, 1, 0).reshape(out.shape[1], n_years, cy, cx)[None]


@numba.njit(nogil=True, cache=True)
def accumulate_fryberger(speed, de, dn, w, yidx, vt, n_years):  # pragma: no cover - compiled
    """One time block -> (n_years, cy, cx, 4): sum q w, sum q w ue, sum q w un, valid duration; q in knot^3."""
    ct, cy, cx = speed.shape
    out = np.zeros((n_years, cy, cx, 4))
    for t in range(ct):
        y = yidx[t]
        wt = w[t]
        for i in range(cy):
            for j in range(cx):
                v = np.float64(speed[t, i, j]) / KNOT_M_S
                if not math.isfinite(v) or v < 0.0:
                    continue
                acc = out[y, i, j]
                acc[3] += wt
                if v > vt:
                    qw = v * v * (v - vt) * wt
                    acc[0] += qw
                    ev = np.float64(de[t, i, j])
                    nv = np.float64(dn[t, i, j])
                    norm = math.sqrt(ev * ev + nv * nv)
                    if math.isfinite(norm) and norm > 0.0:
                        acc[1] += qw * ev / norm
                        acc[2] += qw * nv / norm
    return out


def fryberger_block(speed, de, dn, w, yidx, *, vt, n_years):
    """:func:`accumulate_fryberger` on a block -> (1, 4, n_years, lat, lon) (dask blockwise)."""
    return np.moveaxis(accumulate_fryberger(speed, de, dn, w, yidx, vt, n_years), 3, 0)[None]
