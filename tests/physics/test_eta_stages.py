"""The staged kernel (physics.eta_stages) gives the point function's numbers bit for bit."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from titanflux.physics.eta_stages import CHUNK, N_SCRATCH, eta_q_chunk
from titanflux.physics.fastmath import FASTMATH, at, float32_like
from titanflux.physics.intermittency import flux_kernel_flagged, flux_point, kernel_constants

PARAMS = dict(C=3.7, rho_f=5.4, g=1.35, kappa=0.4, z_s=0.1, z0=0.005, f_omega=0.8)


@numba.njit(error_model="numpy", fastmath=FASTMATH)
def _point_loop(u, il, zi, it, ft, c0, qfac, use_zi, eta_out, q_out, flag_out):  # pragma: no cover
    """The fused one-point-at-a-time loop the kernel used to be (flux_point inlined, the kernel's flags)."""
    low = float32_like(eta_out)
    for i in range(u.shape[0]):
        e, q, fl = flux_point(np.float64(u[i]), at(il, i), at(zi, i), at(it, i), at(ft, i), c0, qfac, use_zi, low)
        eta_out[i] = e
        q_out[i] = q
        flag_out[i] = fl


def _inputs(rng, n, dtype, per_point_thresholds):
    u = 10.0 ** rng.uniform(-6, 1, n)
    u[rng.random(n) < 0.02] = 0.0
    r = rng.random(n)
    u[r < 0.004] = np.nan
    u[(r >= 0.004) & (r < 0.008)] = -0.1
    u[(r >= 0.008) & (r < 0.010)] = np.inf
    u[(r >= 0.010) & (r < 0.012)] = 1e30  # float32 overflow of Q
    il = rng.normal(0.0, 1.0, n) * 10.0 ** rng.uniform(-6, 2, n)
    il[rng.random(n) < 0.004] = np.nan
    il[rng.random(n) < 0.004] = -np.inf
    zi = 10.0 ** rng.uniform(-1, 5, n)
    zi[rng.random(n) < 0.004] = 0.0
    zi[rng.random(n) < 0.004] = np.nan
    if per_point_thresholds:
        it = 10.0 ** rng.uniform(-3, 0, n)
        ft = it * rng.uniform(0.9, 5.0, n)
        it[rng.random(n) < 0.004] = np.nan
        it, ft = it.astype(dtype), ft.astype(dtype)
    else:
        it, ft = 0.0307, 0.12
    return u.astype(dtype), il.astype(dtype), zi.astype(dtype), it, ft


@pytest.mark.parametrize(
    "dtype, per_point_thresholds, use_zi",
    [(np.float64, False, True), (np.float32, True, True), (np.float64, True, False), (np.float32, False, False)],
)
def test_kernel_is_the_point_function_bit_for_bit(dtype, per_point_thresholds, use_zi):
    rng = np.random.default_rng(11)
    n = 5 * CHUNK + 37  # full chunks and a partial one
    u, il, zi, it, ft = _inputs(rng, n, dtype, per_point_thresholds)
    c0, qfac = kernel_constants(**PARAMS)
    ref = (np.empty(n, dtype), np.empty(n, dtype), np.empty(n, np.uint8))
    _point_loop(u, il, zi if use_zi else 1.0, it, ft, c0, qfac, use_zi, *ref)
    got = flux_kernel_flagged(u, il, zi if use_zi else None, it, ft, **PARAMS)
    for r, g in zip(ref, got):
        np.testing.assert_array_equal(r.view(np.uint8), g.view(np.uint8))  # bits, NaN included
    assert np.count_nonzero(ref[2]) > 0 and np.nanmax(ref[1]) > 0  # the edge cases are there


def test_one_chunk_call_matches_and_uses_only_its_scratch():
    rng = np.random.default_rng(12)
    u, il, zi, it, ft = _inputs(rng, 100, np.float64, True)
    c0, qfac = kernel_constants(**PARAMS)
    ref = (np.empty(100), np.empty(100), np.empty(100, np.uint8))
    _point_loop(u, il, zi, it, ft, c0, qfac, True, *ref)
    out = (np.full(100, 7.0), np.full(100, 7.0), np.zeros(100, np.uint8))
    scratch = np.full((N_SCRATCH, CHUNK), np.nan)
    eta_q_chunk(u, il, zi, it, ft, c0, qfac, True, *out, scratch)
    for r, g in zip(ref, out):
        np.testing.assert_array_equal(r.view(np.uint8), g.view(np.uint8))
