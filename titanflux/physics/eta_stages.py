"""The intermittency kernel (S17-S22, eq. 6) in stages over chunks of points: same numbers, more throughput.

:func:`eta_q_chunk` computes, for up to :data:`CHUNK` points, exactly what the point function
:func:`titanflux.physics.intermittency.flux_point` computes, bit for bit (the same operations, in the same order,
with the same fast-math flags; tests/physics/test_eta_stages.py checks it on edge values, both output types and
scalar or per-point thresholds). It is the body of the offline kernel
(:func:`titanflux.physics.intermittency.flux_kernel_flagged`) and of the GCM plugin's fused step
(:mod:`titanflux.physics.step_kernel`), so online and offline share it.

Why stages (docs/physics.md, "Intermittency kernel"): the per-point body is ~250 vector instructions whose
dependency chain (1/u*, x^(-1/3), two exponentials, one division, a degree-17 polynomial) is ~300 cycles long.
In one fused loop the out-of-order window holds about one iteration, so the loop runs at the chain's latency,
not at the machine's throughput. Cut into six short loops over a chunk (intermediates in a small scratch
array that stays in L1), each loop body has one short chain and several iterations overlap; the vectorised
code is the same, only the order in which points are visited changes. Every cut is placed where a value is
stored whole (after a min/max, a select, a division or a product that is not the operand of an addition), so
that no fused multiply-add of the fused loop is lost or gained: the results are identical.

Stages, per chunk (scratch rows in brackets):

1. ``k = c0 (12 + 0.5 z_i max(-1/L, 0))^(-1/3)`` (S22, [k]);
2. the kernel flag bits, 1/u*, x_ft, x_it (S18, S20-S21; [x_ft], [x_it], the flag output);
3. exp(-min(x_ft^2, x_it^2)) and exp(-|x_ft^2 - x_it^2|) ([e_lo], [e]);
4. the division shared by both erfcx and the S19 logistic, alpha ([d_ft], [d_it], [alpha]); the two exponential
   factors of erfc ([e_lo], [e] overwritten);
5. erfc(x_ft) and erfc(x_it) = exp(-x^2) erfcx(|x|) (2 - ... for x < 0) ([d_ft], [d_it] overwritten);
6. eta_q (S17), Q (eq. 6), overflow flag, NaN at flagged points, into the outputs.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import overload

from titanflux.core.flags import KERNEL_FLAG_BITS
from titanflux.physics.fastmath import (
    ERFCX32_A,
    ERFCX32_B,
    ERFCX32_L,
    ERFCX_A,
    ERFCX_B,
    ERFCX_L,
    ERFCX_TMAX,
    FASTMATH,
    at,
    erfcx_h,
    erfcx_h32,
    exp_neg,
    exp_neg32,
    float32_like,
    inv_cbrt,
)

__all__ = ["CHUNK", "N_SCRATCH", "eta_q_chunk", "input_flags", "part", "X_CLIP", "FLOAT32_MAX", "FLOAT64_MAX"]

#: Points per chunk: 8 scratch rows of 256 float64 (16 KiB) stay in a 32 KiB L1 data cache.
CHUNK = 256
#: Scratch rows :func:`eta_q_chunk` needs: ``np.empty((N_SCRATCH, CHUNK))``.
N_SCRATCH = 8

_BIT_U_STAR = KERNEL_FLAG_BITS["u_star"]
_BIT_INV_L = KERNEL_FLAG_BITS["inv_L"]
_BIT_Z_I = KERNEL_FLAG_BITS["z_i"]
_BIT_THRESHOLDS = KERNEL_FLAG_BITS["thresholds"]
_BIT_OVERFLOW = KERNEL_FLAG_BITS["overflow"]
#: Largest finite float32 and float64: a larger |Q| is flagged ``overflow`` (never infinite).
FLOAT32_MAX = float(np.finfo(np.float32).max)
FLOAT64_MAX = float(np.finfo(np.float64).max)
#: |x_ft|, |x_it| clip (see :mod:`titanflux.physics.intermittency`).
X_CLIP = 1e150

_OPTS = dict(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH)


def part(a, lo, hi):
    """``a[lo:hi]`` for an array, ``a`` itself for a scalar (compiled code: the overload below, at compile time)."""
    return a[lo:hi] if np.ndim(a) else a


@overload(part, inline="always")
def _part_overload(a, lo, hi):
    if isinstance(a, types.Array):
        return lambda a, lo, hi: a[lo:hi]
    return lambda a, lo, hi: a


@numba.njit(**_OPTS)
def _stage_k(il, zi, c0, use_zi, kk):  # pragma: no cover  (compiled)
    """Stage 1: k = c0 stab^(-1/3), stab = 12 + 0.5 z_i max(-1/L, 0) (S22; stable/neutral -> 12)."""
    for j in range(kk.shape[0]):
        l = at(il, j)
        z = at(zi, j)
        stab = 12.0
        if use_zi and l < 0.0:
            stab = min(12.0 - 0.5 * z * l, 1e300)
        kk[j] = c0 * inv_cbrt(stab)


@numba.njit(inline="always", **_OPTS)
def input_flags(u, il, zi, it, ft, use_zi):  # pragma: no cover  (compiled)
    """Flag bits of one point's inputs (core.flags.KERNEL_FLAG_BITS): u* negative, NaN or infinite; 1/L not
    finite; z_i not positive and finite (when used); thresholds not 0 < u*it <= u*ft < inf."""
    flag = 0
    if not (u >= 0.0) or u == np.inf:
        flag |= _BIT_U_STAR
    if not (abs(il) < np.inf):
        flag |= _BIT_INV_L
    if use_zi and (not (zi > 0.0) or zi == np.inf):
        flag |= _BIT_Z_I
    if not (it > 0.0) or not (ft >= it) or ft == np.inf:
        flag |= _BIT_THRESHOLDS
    return flag


@numba.njit(**_OPTS)
def _stage_x(u, il, zi, it, ft, use_zi, kk, xf, xi, fl):  # pragma: no cover  (compiled)
    """Stage 2: flag bits of the inputs; x = (u*_x/u* - 1) k, clipped (S18, S20-S21)."""
    for j in range(u.shape[0]):
        uu = np.float64(u[j])
        l = at(il, j)
        z = at(zi, j)
        t = at(it, j)
        f = at(ft, j)
        fl[j] = input_flags(uu, l, z, t, f, use_zi)
        k = kk[j]
        ru = 1.0 / uu
        xf[j] = min(max((f * ru - 1.0) * k, -X_CLIP), X_CLIP)
        xi[j] = min(max((t * ru - 1.0) * k, -X_CLIP), X_CLIP)


@numba.njit(**_OPTS)
def _stage_exp(xf, xi, elo, ee, ref):  # pragma: no cover  (compiled)
    """Stage 3: exp(-min(x_ft^2, x_it^2)) and exp(-|x_ft^2 - x_it^2|) (S18-S19 share them)."""
    low = float32_like(ref)
    for j in range(xf.shape[0]):
        x_ft = xf[j]
        x_it = xi[j]
        dd = (x_ft - x_it) * (x_ft + x_it)  # S19 exponent x_ft^2 - x_it^2
        m2 = x_it * x_it if dd >= 0.0 else x_ft * x_ft
        if low:
            elo[j] = exp_neg32(m2)
            ee[j] = exp_neg32(abs(dd))
        else:
            elo[j] = exp_neg(m2)
            ee[j] = exp_neg(abs(dd))


@numba.njit(**_OPTS)
def _stage_div(xf, xi, elo, ee, dft, dit, al, ref):  # pragma: no cover  (compiled)
    """Stage 4: one division for 1/(L + |x_ft|), 1/(L + |x_it|), 1/(1 + e); alpha (S19); erfc's exp factors."""
    low = float32_like(ref)
    big_l = ERFCX32_L if low else ERFCX_L
    for j in range(xf.shape[0]):
        x_ft = xf[j]
        x_it = xi[j]
        e = ee[j]
        e_lo = elo[j]
        pos = (x_ft - x_it) * (x_ft + x_it) >= 0.0
        e_hi = e_lo * e  # exp(-max(x_ft^2, x_it^2))
        a_ft = big_l + min(abs(x_ft), ERFCX_TMAX)
        a_it = big_l + min(abs(x_it), ERFCX_TMAX)
        ope = 1.0 + e
        rcp = 1.0 / (a_ft * a_it * ope)
        dft[j] = rcp * a_it * ope
        dit[j] = rcp * a_ft * ope
        al[j] = min((e if pos else 1.0) * (rcp * a_ft * a_it), 1.0)  # S19: 1/(1 + exp(dd)), <= 1
        elo[j] = e_hi if pos else e_lo  # exp(-x_ft^2)
        ee[j] = e_lo if pos else e_hi  # exp(-x_it^2)


@numba.njit(**_OPTS)
def _stage_erfc(d, ex, x, ref):  # pragma: no cover  (compiled)
    """Stage 5 (once per threshold): erfc(x) = exp(-x^2) erfcx(|x|), 2 - ... for x < 0, in place of d."""
    low = float32_like(ref)
    for j in range(d.shape[0]):
        dj = d[j]
        if low:
            w = (2.0 * ERFCX32_L * dj) * erfcx_h32(ERFCX32_A * dj + ERFCX32_B)
        else:
            w = (2.0 * ERFCX_L * dj) * erfcx_h(ERFCX_A * dj + ERFCX_B)
        er = ex[j] * w
        d[j] = 2.0 - er if x[j] < 0.0 else er


@numba.njit(**_OPTS)
def _stage_eta(u, it, qfac, eft, eit, al, eta_out, q_out, fl):  # pragma: no cover  (compiled)
    """Stage 6: eta_q (S17) in [0, 1], Q (eq. 6), the overflow bit and NaN at flagged points."""
    low = float32_like(eta_out)
    qmax = FLOAT32_MAX if low else FLOAT64_MAX
    for j in range(u.shape[0]):
        uu = np.float64(u[j])
        t = at(it, j)
        alpha = al[j]
        erfc_ft = eft[j]
        erfc_it = eit[j]
        eta = min(max(0.5 * erfc_ft + alpha * 0.5 * (erfc_it - erfc_ft), 0.0), 1.0)
        if uu == 0.0:
            eta = 0.0
        q = eta * qfac * (uu * uu - t * t) * (uu + t) if uu > t else 0.0
        flag = np.int32(fl[j])
        # finite inputs whose flux does not fit the output type (float32: u* > ~5e12 m/s): flagged, never inf
        over = flag == 0 and not (q <= qmax)
        flag |= np.int32(_BIT_OVERFLOW if over else 0)
        bad = flag != 0
        eta_out[j] = np.nan if bad else eta
        q_out[j] = np.nan if bad else q
        fl[j] = np.uint8(flag)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def eta_q_chunk(u, il, zi, it, ft, c0, qfac, use_zi, eta_out, q_out, flag_out, scratch):  # pragma: no cover
    """eta_q (S17-S22), Q (eq. 6) and the kernel flag of up to :data:`CHUNK` points, as ``flux_point`` does.

    Parameters
    ----------
    u : 1-d array (float32 or float64)
        u* [m s-1] of the chunk's points.
    il, zi, it, ft : 1-d arrays of len(u), or floats
        1/L [m-1], z_i [m] (ignored unless ``use_zi``), u*it and u*ft [m s-1].
    c0, qfac : float
        From :func:`titanflux.physics.intermittency.kernel_constants`.
    use_zi : bool
        z_i given (stability in S22).
    eta_out, q_out : 1-d arrays of len(u) (float32 or float64, which selects the series)
        eta_q [-] and Q [kg m-1 s-1], NaN where flagged.
    flag_out : 1-d uint8 array of len(u)
        The bits of :data:`titanflux.core.flags.KERNEL_FLAG_BITS`.
    scratch : float64 array (N_SCRATCH, >= len(u))
        Work space (overwritten).
    """
    n = u.shape[0]
    kk = scratch[0, :n]
    xf = scratch[1, :n]
    xi = scratch[2, :n]
    elo = scratch[3, :n]
    ee = scratch[4, :n]
    dft = scratch[5, :n]
    dit = scratch[6, :n]
    al = scratch[7, :n]
    _stage_k(il, zi, c0, use_zi, kk)
    _stage_x(u, il, zi, it, ft, use_zi, kk, xf, xi, flag_out)
    _stage_exp(xf, xi, elo, ee, eta_out)
    _stage_div(xf, xi, elo, ee, dft, dit, al, eta_out)
    _stage_erfc(dft, elo, xf, eta_out)
    _stage_erfc(dit, ee, xi, eta_out)
    _stage_eta(u, it, qfac, dft, dit, al, eta_out, q_out, flag_out)
