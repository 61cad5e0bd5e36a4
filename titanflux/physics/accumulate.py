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


_OPTS = dict(nogil=True, cache=True, error_model="numpy")


@numba.njit(**_OPTS)
def _valid_and_flux(e, n, u, eta, wt, valid, qw_buf):  # pragma: no cover  (compiled)
    """A sample is valid when its four values are finite; |Q| w [kg m-1] of the valid ones (0 otherwise)."""
    for p in range(e.shape[0]):
        ev = np.float64(e[p])
        nv = np.float64(n[p])
        total = ev + nv + np.float64(u[p]) + np.float64(eta[p])
        ok = total - total == 0.0  # False if any value is NaN or infinite
        wv = wt if ok else 0.0
        ev = ev if ok else 0.0
        nv = nv if ok else 0.0
        qw_buf[p] = math.sqrt(ev * ev + nv * nv) * wv
        valid[p] = 1 if ok else 0


@numba.njit(**_OPTS)
def _add_weighted(r0, r1, x, y, valid, wt):  # pragma: no cover  (compiled)
    """r0 += x w, r1 += y w over the valid samples (the vector transport)."""
    for p in range(x.shape[0]):
        ok = valid[p] != 0
        wv = wt if ok else 0.0
        r0[p] += (np.float64(x[p]) if ok else 0.0) * wv
        r1[p] += (np.float64(y[p]) if ok else 0.0) * wv


@numba.njit(**_OPTS)
def _add_one(r, x, valid, wt):  # pragma: no cover  (compiled)
    """r += x w over the valid samples (the eta_q integral)."""
    for p in range(x.shape[0]):
        ok = valid[p] != 0
        r[p] += (np.float64(x[p]) if ok else 0.0) * (wt if ok else 0.0)


@numba.njit(**_OPTS)
def _add_regimes(r3, r4, r5, r6, r8, u, it, ft, valid, qw_buf, wt):  # pragma: no cover  (compiled)
    """Valid duration, durations below / between / above the thresholds, intermittent-regime transport."""
    for p in range(u.shape[0]):
        wv = wt if valid[p] != 0 else 0.0
        uv = np.float64(u[p])
        below = uv < it[p]
        above = uv > ft[p]
        between = not (below or above)
        r3[p] += wv
        r4[p] += wv if below else 0.0
        r5[p] += wv if between else 0.0
        r6[p] += wv if above else 0.0
        r8[p] += qw_buf[p] if between else 0.0


@numba.njit(**_OPTS)
def _add_totals(r2, r9, valid, qw_buf):  # pragma: no cover  (compiled)
    """Drift potential (sum of |Q| w) and the invalid-sample count."""
    for p in range(qw_buf.shape[0]):
        r2[p] += qw_buf[p]
        r9[p] += 0.0 if valid[p] != 0 else 1.0


@numba.njit(**_OPTS)
def _sectors(e, n, sign, count, inner, cells, n_sectors, pa_buf, k_buf):  # pragma: no cover  (compiled)
    """The direction sector of every point (used only where there is flux), without data-dependent branches.

    Two loops: the pseudo-azimuths (a division: vectorised), then the table lookup (two gathers). One fused
    loop does not vectorise and took twice as long (scripts/bench_plugin.py breakdown). ``pa_buf`` (float64)
    and ``k_buf`` (int64) may be two views of the same memory: each point's value is read before its sector is
    written in its place.
    """
    for p in range(e.shape[0]):
        pa = pseudo_azimuth_nb(sign * np.float64(e[p]), sign * np.float64(n[p]))
        pa_buf[p] = pa if pa == pa else 0.0  # NaN components (no flux there): any cell will do
    for p in range(e.shape[0]):
        k_buf[p] = sector_from_table_nb(pa_buf[p], count, inner, cells, n_sectors)


@numba.njit(**_OPTS)
def _add_sectors(a, k_buf, qw_buf):  # pragma: no cover  (compiled)
    """Transported mass in each direction sector, for the points that carry flux."""
    for p in range(qw_buf.shape[0]):
        qw = qw_buf[p]
        if qw > 0.0:
            a[N_ACC + k_buf[p], p] += qw


@numba.njit(**_OPTS)
def accumulate_step(a, e, n, u, eta, wt, it, ft, sign, count, inner, cells, work):  # pragma: no cover
    """Add one time step of points (1-d inputs) into ``a`` (N_ACC + n_sectors, points) of its year.

    A sample is invalid when any of its four values is not finite; it then adds only to ``invalid_count``.
    The fields are added in short passes of one to five accumulator rows each (so that each pass vectorises:
    a single loop writing ten rows of one array does not), then the sector totals of the points that carry flux,
    with the pseudo-azimuth lookup table of :func:`titanflux.physics.drift.sector_lookup_table` (identical to
    :func:`titanflux.physics.drift.sector_of_components`). Every (field, point) gets the same one addition as in
    a single loop, so the sums do not depend on how the passes are cut. ``wt`` [s] is the step's weight; ``it``,
    ``ft`` are per point; ``work`` is float64 work space of at least 3 x points. Compiled without fast-math
    flags: the sums are IEEE, whoever calls it (the block accumulator :func:`accumulate_into`, the plugin's
    fused step :mod:`titanflux.physics.step_kernel`).
    """
    npts = e.shape[0]
    if work.shape[0] < 3 * npts:
        raise ValueError("accumulate_step: work must hold 3 x points float64")
    qw_buf = work[:npts]
    valid = work[npts : 2 * npts].view(np.uint8)[:npts]
    pa_buf = work[2 * npts : 3 * npts]
    k_buf = pa_buf.view(np.int64)  # the sectors overwrite the pseudo-azimuths point by point
    _valid_and_flux(e, n, u, eta, wt, valid, qw_buf)
    _add_weighted(a[0], a[1], e, n, valid, wt)
    _add_totals(a[2], a[9], valid, qw_buf)
    _add_regimes(a[3], a[4], a[5], a[6], a[8], u, it, ft, valid, qw_buf, wt)
    _add_one(a[7], eta, valid, wt)
    _sectors(e, n, sign, count, inner, cells, a.shape[0] - N_ACC, pa_buf, k_buf)
    _add_sectors(a, k_buf, qw_buf)


@numba.njit(nogil=True, cache=True, error_model="numpy")
def accumulate_into(acc, e, n, u, eta, w, yidx, it, ft, sign, count, inner, cells):  # pragma: no cover
    """Add one time block, points flattened ((ct, P) inputs), into ``acc`` (n_years, N_ACC + n_sectors, P).

    Per time step :func:`accumulate_step` into the row ``yidx[t]`` with the weight ``w[t]`` [s]; ``it``, ``ft``
    per point. Each point's sums run over time in order, so adding step by step (the plugin) gives the same
    sums as a block whose per-step contributions are added in the same order.
    """
    work = np.empty(3 * e.shape[1])
    for t in range(e.shape[0]):
        accumulate_step(acc[yidx[t]], e[t], n[t], u[t], eta[t], w[t], it, ft, sign, count, inner, cells, work)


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
