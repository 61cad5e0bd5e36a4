"""The GCM plugin's fused step: one compiled call for eta_q, the mass flux, its direction, flags and accumulation.

:func:`step_points` does, chunk by chunk (:data:`~titanflux.physics.eta_stages.CHUNK` points, so that every
intermediate stays in the L1 cache), what the offline path does in three passes over the whole block:

1. :func:`titanflux.physics.eta_stages.eta_q_chunk` -- eta_q (S17-S22), |Q| (eq. 6) and the kernel's flag bits
   for invalid values (NaN, infinite, negative u*, z_i <= 0, bad thresholds; :mod:`titanflux.core.flags`), the
   body of the offline kernel :func:`titanflux.physics.intermittency.flux_kernel_flagged`;
2. :func:`titanflux.physics.flux_block.finish_points` -- the flux-coefficient field, the plausibility check,
   the east/north components and the masking, the body of the offline block function
   :func:`titanflux.physics.flux_block.flux_block`;
3. :func:`titanflux.physics.accumulate.accumulate_step` -- the climatology's accumulators of this step's year
   (docs/physics.md, "Climatology"), the body of :func:`titanflux.physics.accumulate.accumulate_into`;

and counts the flagged points. The three bodies are the offline ones, called on slices, so a step gives the
offline numbers bit for bit. :func:`step_points_parallel` runs the chunks in parallel (numba threads);
results do not depend on the thread count (each point is written by one chunk).

numpy and numba only (the plugin's step path imports no xarray, dask, matplotlib or netCDF4).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import overload

from titanflux.physics.accumulate import accumulate_step
from titanflux.physics.eta_stages import CHUNK, N_SCRATCH, eta_q_chunk
from titanflux.physics.flux_block import finish_points

__all__ = ["step_points", "step_points_parallel", "step_scratch", "flat"]


def step_scratch(npts: int) -> np.ndarray:
    """Work space of :func:`step_points` for a grid of ``npts`` points (reusable from step to step)."""
    return np.empty(N_SCRATCH * CHUNK + 3 * npts)


@numba.njit(nogil=True, cache=True, error_model="numpy")
def _count_flagged(flag):  # pragma: no cover  (compiled)
    k = 0
    for i in range(flag.shape[0]):
        k += 1 if flag[i] != 0 else 0
    return k


def flat(a):
    """The memory-order flat view of a C- or Fortran-contiguous array (compiled: the overload below)."""
    return a.ravel(order="K")


@overload(flat, inline="always")
def _flat_overload(a):
    if isinstance(a, types.Array) and a.layout == "F":
        return lambda a: a.T.reshape(a.size)
    return lambda a: a.reshape(a.size)


@numba.njit(nogil=True, cache=True, error_model="numpy")
def _chunk(lo, hi, u, il, zi, zi_f, east, north, statics, c0, qfac, bounds, eta, q, qe, qn, flag, scratch):  # pragma: no cover
    """Kernel and second pass on the chunk ``[lo, hi)`` of the flat arrays; its number of flagged points."""
    uc, etc, qc, fc, qec, qnc = u[lo:hi], eta[lo:hi], q[lo:hi], flag[lo:hi], qe[lo:hi], qn[lo:hi]
    it = statics[0, lo:hi]
    ft = statics[1, lo:hi]
    eta_q_chunk(uc, il[lo:hi], zi[lo:hi], it, ft, c0, qfac, True, etc, qc, fc, scratch)
    finish_points(etc, qc, fc, uc, zi_f[lo:hi], east[lo:hi], north[lo:hi], statics[2, lo:hi], bounds, qec, qnc,
                  scratch[:2])
    return _count_flagged(fc)


@numba.njit(nogil=True, cache=True, error_model="numpy")
def step_points(u, il, zi, zi_f, east, north, statics, c0, qfac, bounds, acc, row, wt, sign, count, inner, cells,
                eta, q, qe, qn, flag, scratch):  # pragma: no cover  (compiled)
    """One model step on the grid, single-threaded; returns the number of flagged points.

    Parameters
    ----------
    u, il, zi : arrays (nlat, nlon), C- or Fortran-contiguous, all in the same order
        u* [m s-1] (float32 or float64: the output dtype), 1/L [m-1] and z_i [m] (float32 or float64), as the
        kernel reads them.
    zi_f, east, north : arrays like u (u*'s dtype)
        z_i for the plausibility check, and the wind [m s-1] or stress [Pa] components (the block function's
        second pass reads them in u*'s dtype).
    statics : float64 array (3, P)
        Per point, in memory order: u*it, u*ft [m s-1] and the flux-coefficient factor (ones for a scalar C,
        which is then in ``qfac``).
    c0, qfac : float
        :func:`titanflux.physics.intermittency.kernel_constants`.
    bounds : float64 array
        :func:`titanflux.physics.flux_block.plausible_bounds`, or empty (no plausibility check).
    acc : float64 array (n_years, N_ACC + n_sectors, P)
        The accumulators; row ``row`` (this step's year) is added to.
    wt, sign : float
        The step's weight [s]; +1 (sectors of where the sand goes) or -1 (where the wind comes from).
    count, inner, cells
        :func:`titanflux.physics.drift.sector_lookup_table`.
    eta, q, qe, qn, flag : arrays like u (u*'s dtype; uint8)
        Outputs, filled: eta_q [-], |Q|, Q east, Q north [kg m-1 s-1] (NaN where flagged), the flag bits.
    scratch : float64 array
        :func:`step_scratch`.
    """
    uf, ilf, zif, zff, ef, nf = flat(u), flat(il), flat(zi), flat(zi_f), flat(east), flat(north)
    etaf, qf, qef, qnf, flf = flat(eta), flat(q), flat(qe), flat(qn), flat(flag)
    npts = uf.shape[0]
    chunk_work = scratch[: N_SCRATCH * CHUNK].reshape((N_SCRATCH, CHUNK))
    nflag = 0
    for lo in range(0, npts, CHUNK):
        nflag += _chunk(lo, min(lo + CHUNK, npts), uf, ilf, zif, zff, ef, nf, statics, c0, qfac, bounds, etaf, qf,
                        qef, qnf, flf, chunk_work)  # fmt: skip
    accumulate_step(acc[row], qef, qnf, uf, etaf, wt, statics[0], statics[1], sign, count, inner, cells,
                    scratch[N_SCRATCH * CHUNK :])  # fmt: skip
    return nflag


@numba.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def step_points_parallel(u, il, zi, zi_f, east, north, statics, c0, qfac, bounds, acc, row, wt, sign, count, inner,
                         cells, eta, q, qe, qn, flag):  # pragma: no cover  (compiled)
    """:func:`step_points` with the chunks in parallel (numba threads), each with its own work space."""
    uf, ilf, zif, zff, ef, nf = flat(u), flat(il), flat(zi), flat(zi_f), flat(east), flat(north)
    etaf, qf, qef, qnf, flf = flat(eta), flat(q), flat(qe), flat(qn), flat(flag)
    npts = uf.shape[0]
    nchunks = (npts + CHUNK - 1) // CHUNK
    nflag = 0
    for c in numba.prange(nchunks):
        lo = c * CHUNK
        chunk_work = np.empty((N_SCRATCH, CHUNK))
        nflag += _chunk(lo, min(lo + CHUNK, npts), uf, ilf, zif, zff, ef, nf, statics, c0, qfac, bounds, etaf, qf,
                        qef, qnf, flf, chunk_work)  # fmt: skip
    a = acc[row]
    for c in numba.prange(nchunks):  # the accumulators of disjoint chunks of points
        lo = c * CHUNK
        hi = min(lo + CHUNK, npts)
        work = np.empty(3 * CHUNK)
        accumulate_step(a[:, lo:hi], qef[lo:hi], qnf[lo:hi], uf[lo:hi], etaf[lo:hi], wt, statics[0, lo:hi],
                        statics[1, lo:hi], sign, count, inner, cells, work)  # fmt: skip
    return nflag
