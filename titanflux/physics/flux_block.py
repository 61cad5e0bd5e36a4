"""The pure block function of the flux operator: numpy arrays in, eta_q, |Q|, its components and flags out.

One fused pass of the compiled kernel :func:`titanflux.physics.intermittency.flux_kernel_flagged` (eta_q, |Q|
and the kernel's flag bits) is followed by one compiled, vectorised pass that applies a flux-coefficient field,
turns the wind (or surface-stress) components into the flux direction and masks the invalid points
(docs/physics.md, "Flux operator"). The xarray operator (:mod:`titanflux.fields.operator`), the direct block
reader of the writer (:mod:`titanflux.fields.plan`) and the GCM plugin all call :func:`flux_block`. It lives in
the physics layer (re-exported by :mod:`titanflux.fields`) so that the plugin's step path can import it without
running ``titanflux.fields.__init__``, which imports xarray and netCDF4.

Direction convention (:mod:`titanflux.core.direction`): the flux vector points where the sand goes, |Q| times
the unit vector of the wind (or of the stress the wind exerts on the ground); a calm point (zero vector) has zero
components whatever |Q|, never NaN.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from titanflux.core.flags import FLAG_BITS, INVALID_MASK
from titanflux.core.validation import float_dtype_of, unmasked
from titanflux.core.variables import CANONICAL
from titanflux.physics.eta_stages import CHUNK
from titanflux.physics.fastmath import at
from titanflux.physics.intermittency import flux_kernel_flagged

__all__ = ["flux_block", "plausible_bounds", "inv_l_from_b_star", "finish_points", "per_point"]

_BIT_WIND = FLAG_BITS["wind"]
_BIT_THRESHOLDS = FLAG_BITS["thresholds"]
_BIT_IMPLAUSIBLE = FLAG_BITS["implausible"]
_MASK = INVALID_MASK


#: Plausible ranges checked on every point (titanflux.core.variables): the indices of ``plausible_bounds``.
_P_U_MAX, _P_IL_MAX, _P_ZI_MIN, _P_ZI_MAX, _P_COMP_MAX = range(5)


def plausible_bounds(direction: str = "wind") -> np.ndarray:
    """The plausible-range bounds the block function checks, from :data:`titanflux.core.variables.CANONICAL`.

    Parameters
    ----------
    direction : {"wind", "stress"}
        Which components give the direction (their bound: |wind| <= 200 m s-1, |stress| <= 100 Pa).

    Returns
    -------
    numpy.ndarray
        ``[u* max, |1/L| max (informational: not checked per point, see ``_finish_block``), z_i min, z_i max,
        |component| max]`` in canonical units.
    """
    comp = CANONICAL["u_wind" if direction == "wind" else "tau_x"]
    return np.array([
        CANONICAL["u_star"].plausible_max,
        max(abs(CANONICAL["inv_L"].plausible_min), abs(CANONICAL["inv_L"].plausible_max)),
        CANONICAL["z_i"].plausible_min,
        CANONICAL["z_i"].plausible_max,
        max(abs(comp.plausible_min), abs(comp.plausible_max)),
    ])  # fmt: skip


_OPTS = dict(nogil=True, cache=True, error_model="numpy")


@numba.njit(**_OPTS)
def _finish_flags(flag, east, north, c_fac, u, zi, bounds):  # pragma: no cover  (compiled)
    """Wind, flux-coefficient and plausibility bits; ``c_fac`` and ``zi`` are arrays or one value for all."""
    check = bounds.shape[0] == 5
    u_max = bounds[_P_U_MAX] if check else np.inf
    zi_min = bounds[_P_ZI_MIN] if check else -np.inf
    zi_max = bounds[_P_ZI_MAX] if check else np.inf
    comp_max = bounds[_P_COMP_MAX] if check else np.inf
    for i in range(flag.shape[0]):
        f = np.int32(flag[i])
        e = np.float64(east[i])
        nn = np.float64(north[i])
        c = at(c_fac, i)
        s2 = e * e + nn * nn
        f |= np.int32(0 if s2 < np.inf else _BIT_WIND)  # NaN/infinite components (or |wind| > 1e154)
        f |= np.int32(0 if (c > 0.0 and c < np.inf) else _BIT_THRESHOLDS)  # invalid flux coefficient
        # valid but outside the plausible ranges (NaN, infinite, negative u* or z_i <= 0 have their own bits)
        uu = np.float64(u[i])
        zz = at(zi, i)
        odd = (u_max < uu < np.inf) or (0.0 < zz < zi_min) or (zi_max < zz < np.inf)
        odd = odd or (comp_max < abs(e) < np.inf) or (comp_max < abs(nn) < np.inf)
        f |= np.int32(_BIT_IMPLAUSIBLE if odd else 0)
        flag[i] = np.uint8(f)


@numba.njit(**_OPTS)
def _unit_vectors(east, north, ux, uy):  # pragma: no cover  (compiled)
    """The unit vector of (east, north); calm (both zero) gives a zero vector, never NaN."""
    for i in range(east.shape[0]):
        e = np.float64(east[i])
        nn = np.float64(north[i])
        # components scaled by their larger magnitude, so that tiny winds (whose squares underflow) keep their
        # direction
        m = max(abs(e), abs(nn))
        mm = m if m > 0.0 else 1.0  # (a division, not a reciprocal: 1/m overflows for subnormal m)
        es = e / mm
        ns = nn / mm
        s2s = es * es + ns * ns
        inv = 1.0 / math.sqrt(s2s) if s2s > 0.0 else 0.0
        ux[i] = es * inv
        uy[i] = ns * inv


@numba.njit(**_OPTS)
def _mask(eta, q, flag, c_fac):  # pragma: no cover  (compiled)
    """NaN at the invalid points; |Q| times the flux-coefficient factor elsewhere."""
    for i in range(eta.shape[0]):
        bad = (np.int32(flag[i]) & _MASK) != 0
        eta[i] = np.nan if bad else eta[i]
        q[i] = np.nan if bad else np.float64(q[i]) * at(c_fac, i)


@numba.njit(**_OPTS)
def _components(q, flag, c_fac, ux, uy, qe, qn):  # pragma: no cover  (compiled)
    """The flux components (before :func:`_mask`: from the float64 product, not from the stored |Q|)."""
    for i in range(q.shape[0]):
        bad = (np.int32(flag[i]) & _MASK) != 0
        qq = np.nan if bad else np.float64(q[i]) * at(c_fac, i)
        qe[i] = qq * ux[i]
        qn[i] = qq * uy[i]


@numba.njit(**_OPTS)
def finish_points(eta, q, flag, u, zi, east, north, c_fac, bounds, qe, qn, work):  # pragma: no cover  (compiled)
    """Second pass over flat points after the kernel: flux-coefficient field, plausibility, direction, masking.

    Serial, over the arrays it is given (the whole block, or one chunk of it: :func:`_finish_block`, the
    plugin's fused step :mod:`titanflux.physics.step_kernel`), in four short loops that each vectorise.
    Compiled without fast-math flags, so every caller gets the same IEEE results. ``c_fac`` and ``zi`` may have
    length 1 (one value for all points), ``zi`` length 0 (no z_i); ``bounds`` is :func:`plausible_bounds`, or
    empty for no plausibility check; ``work`` is float64 (2, >= points).

    The stability 1/L is not range-checked here: a large |1/L| is physical near calm (1/L = -kappa b*/u*^2
    grows without bound as u* -> 0, free convection), and 1/L enters only through sigma ~ (z_i |1/L|)^(1/3).
    The reader's first-step check (:func:`~titanflux.fields.check_plausible`) still screens L, 1/L and b* for
    unit errors.
    """
    npts = eta.shape[0]
    if zi.shape[0] == 0:  # no z_i: a value inside the plausible range (NaN without bounds: never odd)
        zmid = 0.5 * (bounds[_P_ZI_MIN] + bounds[_P_ZI_MAX]) if bounds.shape[0] == 5 else np.nan
        if c_fac.shape[0] == 1:
            _finish_flags(flag, east, north, c_fac[0], u, zmid, bounds)
        else:
            _finish_flags(flag, east, north, c_fac, u, zmid, bounds)
    elif zi.shape[0] == 1:
        if c_fac.shape[0] == 1:
            _finish_flags(flag, east, north, c_fac[0], u, np.float64(zi[0]), bounds)
        else:
            _finish_flags(flag, east, north, c_fac, u, np.float64(zi[0]), bounds)
    elif c_fac.shape[0] == 1:
        _finish_flags(flag, east, north, c_fac[0], u, zi, bounds)
    else:
        _finish_flags(flag, east, north, c_fac, u, zi, bounds)
    ux = work[0, :npts]
    uy = work[1, :npts]
    _unit_vectors(east, north, ux, uy)
    if c_fac.shape[0] == 1:
        _components(q, flag, c_fac[0], ux, uy, qe, qn)
        _mask(eta, q, flag, c_fac[0])
    else:
        _components(q, flag, c_fac, ux, uy, qe, qn)
        _mask(eta, q, flag, c_fac)


@numba.njit(nogil=True, cache=True)
def per_point(a, lo, hi):  # pragma: no cover  (compiled)
    """``a[lo:hi]``, or ``a`` itself when it holds one value (or none) for all points."""
    return a[lo:hi] if a.shape[0] > 1 else a


@numba.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def _finish_block(eta, q, flag, u, zi, east, north, c_fac, bounds, qe, qn):  # pragma: no cover  (compiled)
    """:func:`finish_points` over the block, chunks of :data:`~titanflux.physics.eta_stages.CHUNK` points in parallel."""
    npts = eta.shape[0]
    for c in numba.prange((npts + CHUNK - 1) // CHUNK):
        lo = c * CHUNK
        hi = min(lo + CHUNK, npts)
        work = np.empty((2, CHUNK))
        finish_points(eta[lo:hi], q[lo:hi], flag[lo:hi], u[lo:hi], per_point(zi, lo, hi), east[lo:hi],
                      north[lo:hi], per_point(c_fac, lo, hi), bounds, qe[lo:hi], qn[lo:hi], work)  # fmt: skip


def _flat(name: str, value, shape, dtype) -> np.ndarray:
    """Scalar -> length-1 array; array -> flat contiguous array of ``shape`` (broadcast, copied only if needed).

    Masked points of a ``numpy.ma`` array become NaN (invalid input, flagged downstream).
    """
    arr = unmasked(value)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be numeric, got dtype {arr.dtype}")
    if arr.size == 1:
        return arr.astype(dtype).reshape(1)
    if arr.shape != shape:
        try:
            arr = np.broadcast_to(arr, shape)
        except ValueError as exc:
            raise ValueError(f"{name} has shape {arr.shape}, not broadcastable to {shape}") from exc
    return np.ascontiguousarray(arr, dtype=dtype).reshape(-1)


def flux_block(
    u_star,
    inv_L,
    z_i,
    east,
    north,
    u_star_it,
    u_star_ft,
    C,
    *,
    rho_f: float,
    g: float,
    kappa: float = 0.4,
    z_s: float = 0.1,
    z0: float = 0.005,
    f_omega: float = 0.8,
    plausible: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """eta_q (S17-S22), |Q| (eq. 6, reconstructed, physics.md 10.6), its east/north components and the flag.

    One call of :func:`titanflux.physics.intermittency.flux_kernel_flagged` on the whole block (eta_q, Q and the
    kernel's flag bits, unchanged), then one compiled, vectorised pass for a flux-coefficient field, the
    plausibility check, the direction from the components and the masking.

    Parameters
    ----------
    u_star : numpy.ndarray
        Friction velocity [m s-1]; sets the block shape and the output float dtype (4-byte floats of either byte
        order give native float32, anything else float64; arithmetic is float64).
    inv_L : numpy.ndarray or float
        Inverse Obukhov length [m-1] (0 for neutral), broadcastable to ``u_star``.
    z_i : numpy.ndarray, float or None
        Boundary-layer depth [m]; None means neutral (S22 with z_i/L = 0, physics.md 10.7).
    east, north : numpy.ndarray
        Eastward and northward wind [m s-1] or surface stress [Pa] (only their direction is used),
        broadcastable to ``u_star``.
    u_star_it, u_star_ft : numpy.ndarray or float
        Impact and fluid thresholds [m s-1], scalars or broadcastable to ``u_star`` (a field in space).
    C : numpy.ndarray or float
        Flux coefficient of eq. 6 [-] (provisional, physics.md 10.6); a scalar or a field. Q is linear in C.
    rho_f, g, kappa, z_s, z0, f_omega : float
        Air density [kg m-3], gravity [m s-2], von Karman constant [-], saltation height [m] (S20), GCM
        roughness [m] (S20) and low-pass factor [-] (S22), from the :class:`~titanflux.environment.Environment`.
    plausible : numpy.ndarray, optional
        :func:`plausible_bounds`: points whose u*, z_i or wind/stress components lie outside them get the
        ``implausible`` flag and NaN outputs (a value there usually means wrongly labelled units). None: no
        plausibility check.

    Returns
    -------
    eta_q, Q, Q_east, Q_north : numpy.ndarray
        Intermittency factor [-] and mass flux [kg m-1 s-1] with its components (where the sand goes).
        NaN where ``flag & INVALID_MASK`` (:mod:`titanflux.core.flags`).
    flag : numpy.ndarray of uint8
        Bitwise OR of :data:`titanflux.core.flags.FLAG_BITS`.

    Raises
    ------
    ValueError
        Invalid scalar parameters (kappa, z_s, z0, rho_f, g, f_omega) or non-broadcastable arrays.
    """
    u_arr = unmasked(u_star)
    if u_arr.dtype.kind not in "fiu":
        raise ValueError(f"u_star must be numeric, got dtype {u_arr.dtype}")
    dtype = float_dtype_of(u_arr)
    shape = u_arr.shape
    c_arr = unmasked(C).astype(np.float64)
    c_scalar = c_arr.size == 1
    c0 = float(c_arr.reshape(-1)[0]) if c_scalar else 1.0
    c_ok = math.isfinite(c0) and c0 > 0
    il_in = unmasked(inv_L)
    zi_in = None if z_i is None else unmasked(z_i)
    eta, q, flag = flux_kernel_flagged(
        u_arr, il_in, zi_in, u_star_it, u_star_ft,
        C=c0 if c_ok else 1.0, rho_f=rho_f, g=g, kappa=kappa, z_s=z_s, z0=z0, f_omega=f_omega,
    )  # fmt: skip
    nval = eta.size
    if c_scalar:
        c_fac = np.ones(1) if c_ok else np.full(1, np.nan)
    else:
        c_fac = _flat("C", c_arr, shape, np.float64)
    e = _flat("east", east, shape, dtype)
    nn = _flat("north", north, shape, dtype)
    if e.shape[0] != nval:
        e = np.full(nval, e[0], dtype=dtype)
    if nn.shape[0] != nval:
        nn = np.full(nval, nn[0], dtype=dtype)
    u_flat = np.ascontiguousarray(u_arr, dtype=dtype).reshape(-1)
    if u_flat.shape[0] != nval:
        u_flat = np.full(nval, u_flat[0], dtype=dtype)
    zi_flat = np.empty(0) if zi_in is None else _flat("z_i", zi_in, shape, np.float64 if np.ndim(zi_in) == 0 else dtype)
    bounds = np.empty(0) if plausible is None else np.asarray(plausible, dtype=np.float64)
    qe = np.empty(shape, dtype=dtype)
    qn = np.empty(shape, dtype=dtype)
    _finish_block(eta.reshape(-1), q.reshape(-1), flag.reshape(-1), u_flat, zi_flat, e, nn, c_fac,
                  bounds, qe.reshape(-1), qn.reshape(-1))  # fmt: skip
    return eta, q, qe, qn, flag

@numba.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def _inv_l_loop(b, u, kappa, out):  # pragma: no cover  (compiled)
    for i in numba.prange(b.shape[0]):
        uu = np.float64(u[i])
        bb = np.float64(b[i])
        # u* <= 0 or invalid: 0 (-0.0), or NaN if b* itself is not finite
        out[i] = -kappa * bb / (uu * uu) if uu > 0.0 else -kappa * bb * 0.0


def inv_l_from_b_star(b, u, *, kappa: float) -> np.ndarray:
    """1/L = -kappa b*/u*^2 in one pass (FMS buoyancy scale, docs/conventions.md "GCM input"); 0 where u* <= 0.

    Parameters
    ----------
    b, u : array_like
        Buoyancy scale b* [m s-2] and friction velocity u* [m s-1], broadcastable.
    kappa : float
        von Karman constant [-].

    Returns
    -------
    numpy.ndarray
        1/L [m-1], float32 or wider.
    """
    b, u = np.broadcast_arrays(np.asarray(b), np.asarray(u))
    dtype = np.result_type(b.dtype, u.dtype, np.float32)
    out = np.empty(b.shape, dtype=dtype)
    _inv_l_loop(np.ascontiguousarray(b).reshape(-1), np.ascontiguousarray(u).reshape(-1), kappa, out.reshape(-1))
    return out
