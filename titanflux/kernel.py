"""Point-wise intermittency factor (S17-S22) and mass flux (eq. 6): the hot path.

Two implementations of the same equations:

* :func:`flux_reference` -- plain numpy in float64, written to be read against the supplement;
* :func:`flux_kernel` / :func:`flux_kernel_flagged` -- one fused, compiled (numba) pass over the points.

Equations (supplement section S5; physics.md sections 5 and 10.7)::

    u_x    = (u*_x / kappa) ln(z_s/z0)                           (S20, S21; x = ft, it, or the local u*)
    sigma  = f(Omega) u* (12 + 0.5 z_i max(-1/L, 0))^(1/3)        (S22; stable/neutral air -> neutral value)
    P_x    = 1/2 [1 + erf((u_x - <u>)/(sqrt(2) sigma))]           (S18)
    alpha  = 1/(1 + exp[(u_ft^2 - u_it^2 - 2<u>(u_ft - u_it))/(2 sigma^2)])   (S19, exponent clipped)
    eta_q  = 1 - P_ft + alpha (P_ft - P_it)                       (S17)
    Q      = eta_q C (rho_f/g) (u*^2 - u*it^2)(u* + u*it)  if u* > u*it else 0     (eq. 6, reconstructed,
                                                                                   physics.md 10.6)

Written with x_ft = (u_ft - <u>)/(sqrt(2) sigma) and x_it likewise, 1 - P_ft = erfc(x_ft)/2,
P_ft - P_it = (erfc(x_it) - erfc(x_ft))/2 and the alpha exponent is x_ft^2 - x_it^2, which keeps full
relative precision for tiny eta_q. u* = 0 gives eta_q = 0 (the sigma -> 0 limit).

Invalid input is reported through a flag (bit values in :data:`FLAG_BITS`) with NaN outputs at those
points; :func:`flux_kernel` raises a ``ValueError`` naming the argument instead.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.special import erfc as _erfc

__all__ = [
    "FLAG_BITS",
    "intermittency_reference",
    "mass_flux_reference",
    "flux_reference",
    "flux_kernel",
    "flux_kernel_flagged",
    "describe_flags",
]

#: Bit values of the invalid-input flag returned by :func:`flux_kernel_flagged`.
FLAG_BITS: dict[str, int] = {
    "u_star": 1,  # NaN, infinite or negative friction velocity
    "inv_L": 2,  # NaN or infinite inverse Obukhov length (L = 0)
    "z_i": 4,  # NaN, infinite or non-positive boundary-layer depth
    "thresholds": 8,  # NaN/non-positive thresholds, or u*ft < u*it
}

_ALPHA_EXP_MAX = 700.0  # exp(700) ~ 1e304: alpha exponent clip, avoids overflow (physics.md 10.7)


def describe_flags(flag_value: int) -> list[str]:
    """Names of the inputs marked invalid in one flag value.

    Parameters
    ----------
    flag_value : int
        A value of the flag array.

    Returns
    -------
    list of str
        Names (keys of :data:`FLAG_BITS`) whose bit is set.
    """
    return [name for name, bit in FLAG_BITS.items() if int(flag_value) & bit]


def _log_ratio(kappa: float, z_s: float, z0: float) -> float:
    """ln(z_s/z0)/kappa [-], the law-of-the-wall factor of S20-S21."""
    for name, value in (("kappa", kappa), ("z_s", z_s), ("z0", z0)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    if z_s <= z0:
        raise ValueError(f"z_s ({z_s}) must exceed z0 ({z0})")
    return math.log(z_s / z0) / kappa


def _check_scalar_params(C: float, rho_f: float, g: float, f_omega: float) -> None:
    for name, value in (("C", C), ("rho_f", rho_f), ("g", g), ("f_omega", f_omega)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


def intermittency_reference(
    u_star,
    inv_L,
    z_i,
    u_star_it,
    u_star_ft,
    *,
    kappa: float = 0.4,
    z_s: float = 0.1,
    z0: float = 0.005,
    f_omega: float = 0.8,
) -> np.ndarray:
    """Intermittency factor eta_q (S17-S22), numpy reference in float64.

    Parameters
    ----------
    u_star : array_like
        Friction velocity u* [m s-1], >= 0.
    inv_L : array_like
        Inverse Obukhov length 1/L [m-1]; negative is unstable, 0 neutral.
    z_i : array_like or None
        Boundary-layer depth [m], > 0; None means neutral (z_i/L = 0).
    u_star_it, u_star_ft : array_like
        Impact and fluid threshold friction velocities [m s-1].
    kappa : float
        von Karman constant [-].
    z_s : float
        Saltation reference height [m] (S20).
    z0 : float
        GCM aerodynamic roughness [m] (S20).
    f_omega : float
        Low-pass filter factor f(Omega) [-] (S22).

    Returns
    -------
    numpy.ndarray
        eta_q in [0, 1] [-], float64, broadcast shape of the inputs. Invalid input gives NaN.
    """
    lr = _log_ratio(kappa, z_s, z0)
    u = np.asarray(u_star, dtype=np.float64)
    il = np.asarray(inv_L, dtype=np.float64)
    zi = np.zeros(()) if z_i is None else np.asarray(z_i, dtype=np.float64)
    it = np.asarray(u_star_it, dtype=np.float64)
    ft = np.asarray(u_star_ft, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        stab = 12.0 + 0.5 * zi * np.maximum(-il, 0.0)  # S22, stable/neutral -> 12 (physics.md 10.7)
        sigma_over_u = f_omega * np.cbrt(stab)  # sigma_u~ / u*
        # x = (u_x - <u>)/(sqrt(2) sigma) with u_x = u*_x lr and <u> = u* lr  (S18, S20, S21)
        denom = np.sqrt(2.0) * sigma_over_u * u
        x_ft = (ft - u) * lr / denom
        x_it = (it - u) * lr / denom
        erfc_ft = _erfc(x_ft)
        erfc_it = _erfc(x_it)
        expo = np.minimum(x_ft * x_ft - x_it * x_it, _ALPHA_EXP_MAX)  # S19 exponent
        alpha = 1.0 / (1.0 + np.exp(expo))
        eta = 0.5 * erfc_ft + alpha * 0.5 * (erfc_it - erfc_ft)  # S17
        eta = np.where(u == 0.0, 0.0, eta)
    bad = ~np.isfinite(u) | (u < 0) | ~np.isfinite(il) | ~np.isfinite(it) | ~np.isfinite(ft)
    bad |= (it <= 0) | (ft < it)
    if z_i is not None:
        bad = bad | ~np.isfinite(zi) | (zi <= 0)
    return np.where(bad, np.nan, eta)


def mass_flux_reference(u_star, eta_q, u_star_it, *, C: float, rho_f: float, g: float) -> np.ndarray:
    """Saltation mass flux, eq. (6) (reconstructed, physics.md section 10.6).

    Parameters
    ----------
    u_star : array_like
        Friction velocity [m s-1].
    eta_q : array_like
        Intermittency factor [-].
    u_star_it : array_like
        Impact threshold friction velocity [m s-1].
    C : float
        Dimensionless flux coefficient (provisional until fitted, physics.md 10.6).
    rho_f : float
        Air density [kg m-3].
    g : float
        Gravity [m s-2].

    Returns
    -------
    numpy.ndarray
        Q = eta_q C (rho_f/g)(u*^2 - u*it^2)(u* + u*it) for u* > u*it, else 0 [kg m-1 s-1].
    """
    _check_scalar_params(C, rho_f, g, 1.0)
    u = np.asarray(u_star, dtype=np.float64)
    it = np.asarray(u_star_it, dtype=np.float64)
    eta = np.asarray(eta_q, dtype=np.float64)
    q = eta * C * (rho_f / g) * (u * u - it * it) * (u + it)
    return np.where(u > it, q, np.where(np.isnan(eta), np.nan, 0.0))


def flux_reference(
    u_star,
    inv_L,
    z_i,
    u_star_it,
    u_star_ft,
    *,
    C: float,
    rho_f: float,
    g: float,
    kappa: float = 0.4,
    z_s: float = 0.1,
    z0: float = 0.005,
    f_omega: float = 0.8,
) -> tuple[np.ndarray, np.ndarray]:
    """eta_q (S17-S22) and Q (eq. 6) with numpy, float64; see :func:`intermittency_reference`.

    Returns
    -------
    eta_q : numpy.ndarray
        Intermittency factor [-].
    Q : numpy.ndarray
        Mass flux [kg m-1 s-1].
    """
    _check_scalar_params(C, rho_f, g, f_omega)
    eta = intermittency_reference(
        u_star, inv_L, z_i, u_star_it, u_star_ft, kappa=kappa, z_s=z_s, z0=z0, f_omega=f_omega
    )
    return eta, mass_flux_reference(u_star, eta, u_star_it, C=C, rho_f=rho_f, g=g)


@numba.njit(cache=True, inline="always")
def _point(u, il, zi, it, ft, lr, f_omega, qfac, use_zi):
    """One point: returns (eta, Q, flag). Scalar float64 arithmetic."""
    flag = 0
    if not (u >= 0.0) or u == np.inf:
        flag |= 1
    if not (abs(il) < np.inf):
        flag |= 2
    if use_zi and (not (zi > 0.0) or zi == np.inf):
        flag |= 4
    if not (it > 0.0) or not (ft >= it) or ft == np.inf:
        flag |= 8
    if flag != 0:
        return np.nan, np.nan, flag
    if u == 0.0:
        return 0.0, 0.0, 0
    stab = 12.0
    if use_zi and il < 0.0:
        stab = 12.0 - 0.5 * zi * il
    inv_den = lr / (1.4142135623730951 * f_omega * np.cbrt(stab) * u)
    x_ft = (ft - u) * inv_den
    x_it = (it - u) * inv_den
    e_ft = math.erfc(x_ft)
    e_it = math.erfc(x_it)
    expo = min(x_ft * x_ft - x_it * x_it, _ALPHA_EXP_MAX)
    alpha = 1.0 / (1.0 + math.exp(expo))
    eta = 0.5 * e_ft + alpha * 0.5 * (e_it - e_ft)
    q = 0.0
    if u > it:
        q = eta * qfac * (u * u - it * it) * (u + it)
    return eta, q, 0


@numba.njit(parallel=True, cache=True)
def _kernel_1d(u, il, zi, it, ft, lr, f_omega, qfac, use_zi, eta_out, q_out, flag_out):
    n = u.shape[0]
    # stride 0 for inputs given as a single value (scalars), 1 for full arrays
    s_zi = 1 if zi.shape[0] > 1 else 0
    s_it = 1 if it.shape[0] > 1 else 0
    s_ft = 1 if ft.shape[0] > 1 else 0
    for i in numba.prange(n):
        e, q, fl = _point(
            np.float64(u[i]),
            np.float64(il[i]),
            np.float64(zi[i * s_zi]),
            np.float64(it[i * s_it]),
            np.float64(ft[i * s_ft]),
            lr,
            f_omega,
            qfac,
            use_zi,
        )
        eta_out[i] = e
        q_out[i] = q
        flag_out[i] = fl


def _as_flat(name: str, value, shape: tuple[int, ...], dtype) -> np.ndarray:
    """Flatten an input that is either full-shape or a scalar; other shapes are broadcast (copied)."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be numeric, got dtype {arr.dtype}")
    if arr.size == 1:
        return arr.astype(dtype, copy=False).reshape(1)
    if arr.shape != shape:
        try:
            arr = np.broadcast_to(arr, shape)
        except ValueError as exc:
            raise ValueError(f"{name} has shape {arr.shape}, not broadcastable to {shape}") from exc
    return np.ascontiguousarray(arr, dtype=dtype).reshape(-1)


def flux_kernel_flagged(
    u_star,
    inv_L,
    z_i,
    u_star_it,
    u_star_ft,
    *,
    C: float,
    rho_f: float,
    g: float,
    kappa: float = 0.4,
    z_s: float = 0.1,
    z0: float = 0.005,
    f_omega: float = 0.8,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compiled fused eta_q + Q kernel that never raises on point data.

    Parameters are those of :func:`flux_reference`. ``u_star`` sets the output shape and dtype
    (float32 stays float32; anything else is computed and returned as float64); the other arrays must be
    scalars or broadcastable to it. Arithmetic is float64 internally.

    Returns
    -------
    eta_q : numpy.ndarray
        Intermittency factor [-]; NaN where flagged.
    Q : numpy.ndarray
        Mass flux [kg m-1 s-1]; NaN where flagged.
    flag : numpy.ndarray of uint8
        Bitwise OR of :data:`FLAG_BITS` for invalid inputs; 0 where the point is valid.
    """
    _check_scalar_params(C, rho_f, g, f_omega)
    lr = _log_ratio(kappa, z_s, z0)
    u_arr = np.asarray(u_star)
    dtype = np.float32 if u_arr.dtype == np.float32 else np.float64
    shape = u_arr.shape
    u = _as_flat("u_star", u_arr, shape, dtype) if u_arr.size != 1 else u_arr.astype(dtype).reshape(1)
    n = u.shape[0]
    il = _as_flat("inv_L", inv_L, shape, dtype)
    if il.shape[0] != n:
        il = np.full(n, il[0], dtype=dtype)
    use_zi = z_i is not None
    zi = _as_flat("z_i", 1.0 if z_i is None else z_i, shape, dtype)
    it = _as_flat("u_star_it", u_star_it, shape, np.float64)
    ft = _as_flat("u_star_ft", u_star_ft, shape, np.float64)
    eta = np.empty(n, dtype=dtype)
    q = np.empty(n, dtype=dtype)
    flag = np.empty(n, dtype=np.uint8)
    _kernel_1d(u, il, zi, it, ft, lr, float(f_omega), float(C * rho_f / g), use_zi, eta, q, flag)
    return eta.reshape(shape), q.reshape(shape), flag.reshape(shape)


def flux_kernel(
    u_star,
    inv_L,
    z_i,
    u_star_it,
    u_star_ft,
    *,
    C: float,
    rho_f: float,
    g: float,
    kappa: float = 0.4,
    z_s: float = 0.1,
    z0: float = 0.005,
    f_omega: float = 0.8,
) -> tuple[np.ndarray, np.ndarray]:
    """Compiled fused eta_q (S17-S22) and Q (eq. 6); raises on invalid input.

    Same parameters and outputs as :func:`flux_kernel_flagged`, without the flag.

    Raises
    ------
    ValueError
        Naming the offending argument (``u_star``, ``inv_L``, ``z_i`` or the thresholds) and the number of
        points concerned.
    """
    eta, q, flag = flux_kernel_flagged(
        u_star, inv_L, z_i, u_star_it, u_star_ft,
        C=C, rho_f=rho_f, g=g, kappa=kappa, z_s=z_s, z0=z0, f_omega=f_omega,
    )
    if flag.any():
        problems = {
            "u_star": "NaN, infinite or negative",
            "inv_L": "NaN or infinite (L = 0?)",
            "z_i": "NaN, infinite or <= 0",
            "thresholds": "u_star_it/u_star_ft NaN or <= 0, or u_star_ft < u_star_it",
        }
        msgs = []
        for name, bit in FLAG_BITS.items():
            count = int(np.count_nonzero(flag & bit))
            if count:
                msgs.append(f"{name}: {problems[name]} at {count} point(s)")
        raise ValueError("invalid input to flux_kernel -- " + "; ".join(msgs))
    return eta, q
