"""The flux operator on GCM fields: eta_q (S17-S22) and the vector mass flux (eq. 6) on xarray/dask data.

Three layers, as in xclim (design.md section 3):

1. **Pure block function** :func:`flux_block` on numpy arrays: one fused pass of
   :func:`titanflux.kernel.flux_kernel_flagged` (eta_q, |Q| and the invalid-input flag) followed by a compiled
   pass that turns the wind (or surface-stress) components into the flux direction and checks the inputs
   against the plausible ranges of :mod:`titanflux.variables`.
2. **xarray operator** :func:`compute_flux`: checks variables, dimensions and time at the boundary, resolves the
   thresholds (shipped table, explicit values, or fields varying in space), applies :func:`flux_block` through
   ``xarray.apply_ufunc(dask="parallelized")`` -- lazy: nothing is computed until ``.compute()`` or writing --
   and attaches CF metadata (docs/conventions.md, "Flux file").
3. **I/O edges**: :func:`open_gcm` reads model files (FMS/TAM, WRF/TitanWRF or a user mapping), converts units
   and time once; :func:`write_flux` streams the result block by block into a compressed netCDF file written
   under a temporary name and renamed when complete, counting the invalid points on the way (no second pass).

Direction convention: :mod:`titanflux.direction`. The flux vector points where the sand goes: it is the
magnitude |Q| times the unit vector of the near-surface wind (or of the surface stress exerted by the wind on
the ground), so an easterly wind (u < 0) gives ``mass_flux_east < 0``. A calm point (zero wind vector) has zero
components whatever |Q|, never NaN.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import math
import os
import warnings
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import numpy as np
import xarray as xr

from titanflux import __version__
from titanflux.atomic import temporary_name
from titanflux.environment import Environment, Thresholds, Titan
from titanflux.kernel import FLAG_BITS as KERNEL_FLAG_BITS
from titanflux.kernel import flux_kernel_flagged
from titanflux.units import conversion_factor
from titanflux.variables import CANONICAL, DIM_ALIASES, detect_model, model_aliases

__all__ = [
    "FLAG_BITS",
    "INVALID_MASK",
    "FLUX_VARIABLES",
    "FIELD_DIMS",
    "InvalidInputWarning",
    "ImplausibleInputWarning",
    "check_plausible",
    "FluxWriteSummary",
    "flux_block",
    "to_canonical",
    "open_gcm",
    "compute_flux",
    "flag_counts",
    "warn_invalid",
    "write_flux",
    "scheduler_context",
]

#: Bits of the flux file's ``invalid_flag``: the kernel's bits (u_star 1, inv_L 2, z_i 4, thresholds 8), plus
#: ``wind`` (16, NaN/infinite direction components). Points with any bit set carry NaN in every float output.
FLAG_BITS: dict[str, int] = {**KERNEL_FLAG_BITS, "wind": 16}
#: Points with any of these bits carry NaN in every float output (all bits of :data:`FLAG_BITS`).
INVALID_MASK: int = 1 | 2 | 4 | 8 | 16
_FLAG_MEANINGS = {
    "u_star": "invalid_u_star",
    "inv_L": "invalid_inv_L",
    "z_i": "invalid_z_i",
    "thresholds": "invalid_thresholds",
    "wind": "invalid_wind",
}
_FLAG_PROBLEMS = {
    "u_star": "u_star NaN, infinite or negative",
    "inv_L": "inv_L NaN or infinite (L = 0?)",
    "z_i": "z_i NaN, infinite or <= 0",
    "thresholds": "thresholds NaN or <= 0, u_star_ft < u_star_it, or C invalid",
    "wind": "wind/stress components NaN or infinite",
}

#: Time-dependent variables of the flux file (docs/conventions.md).
FLUX_VARIABLES: tuple[str, ...] = (
    "eta_q",
    "mass_flux",
    "mass_flux_east",
    "mass_flux_north",
    "u_star",
    "invalid_flag",
)
#: Dimensions of every gridded field.
FIELD_DIMS: tuple[str, str, str] = ("time", "lat", "lon")
#: Default number of grid points in one block (dask chunk): 2**21 points, 8 MB per float32 variable.
DEFAULT_BLOCK_POINTS: int = 2**21

_TIME_ATTRS = {
    "units": "seconds since 2000-01-01 00:00:00",
    "calendar": "proleptic_gregorian",
    "standard_name": "time",
    "long_name": "elapsed time (seconds on Titan; the epoch is nominal)",
    "axis": "T",
}


class InvalidInputWarning(UserWarning):
    """Some points had invalid input; they are masked (NaN) and counted per reason in ``invalid_flag``."""


class ImplausibleInputWarning(UserWarning):
    """Input values outside the plausible range of :mod:`titanflux.variables` (often wrongly labelled units)."""


# ==============================================================================================================
# 1. pure layer
# ==============================================================================================================


@numba.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def _finish_block(eta, q, flag, east, north, c_fac, qe, qn):  # pragma: no cover  (compiled)
    """Second pass over flat arrays after the kernel: flux-coefficient field, direction, masking.

    Written without calls or early exits so that LLVM vectorises it (it is memory-bound, ~10 bytes moved per
    point and array). ``c_fac`` may have length 1 (one value for all points).
    """
    s_c = 1 if c_fac.shape[0] > 1 else 0
    for i in numba.prange(eta.shape[0]):
        f = np.int32(flag[i])
        e = np.float64(east[i])
        nn = np.float64(north[i])
        c = c_fac[i * s_c]
        s2 = e * e + nn * nn
        f |= np.int32(0 if s2 < np.inf else 16)  # NaN/infinite components (or |wind| > 1e154)
        f |= np.int32(0 if (c > 0.0 and c < np.inf) else 8)  # invalid flux coefficient
        bad = (f & 31) != 0
        # unit vector from components scaled by their larger magnitude, so that tiny winds (whose squares
        # underflow) keep their direction; calm (both zero) gives a zero vector, never NaN
        m = max(abs(e), abs(nn))
        mm = m if m > 0.0 else 1.0  # (a division, not a reciprocal: 1/m overflows for subnormal m)
        es = e / mm
        ns = nn / mm
        s2s = es * es + ns * ns
        inv = 1.0 / math.sqrt(s2s) if s2s > 0.0 else 0.0
        qq = np.nan if bad else np.float64(q[i]) * c
        eta[i] = np.nan if bad else eta[i]
        q[i] = qq
        qe[i] = qq * (es * inv)
        qn[i] = qq * (ns * inv)
        flag[i] = np.uint8(f)


def _flat(name: str, value, shape, dtype) -> np.ndarray:
    """Scalar -> length-1 array; array -> flat contiguous array of ``shape`` (broadcast, copied only if needed)."""
    arr = np.asarray(value)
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
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """eta_q (S17-S22), |Q| (eq. 6, reconstructed, physics.md 10.6), its east/north components and the flag.

    One call of :func:`titanflux.kernel.flux_kernel_flagged` on the whole block (eta_q, Q and the kernel's
    flag bits, unchanged), then one compiled, vectorised pass for a flux-coefficient field, the direction from
    the components, the plausibility check and the masking.

    Parameters
    ----------
    u_star : numpy.ndarray
        Friction velocity [m s-1]; sets the block shape and the output float dtype (float32 stays float32,
        anything else is float64; arithmetic is float64).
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

    Returns
    -------
    eta_q, Q, Q_east, Q_north : numpy.ndarray
        Intermittency factor [-] and mass flux [kg m-1 s-1] with its components (where the sand goes).
        NaN where ``flag & INVALID_MASK``.
    flag : numpy.ndarray of uint8
        Bitwise OR of :data:`FLAG_BITS`.

    Raises
    ------
    ValueError
        Invalid scalar parameters (kappa, z_s, z0, rho_f, g, f_omega) or non-broadcastable arrays.
    """
    u_arr = np.asarray(u_star)
    if u_arr.dtype.kind not in "fiu":
        raise ValueError(f"u_star must be numeric, got dtype {u_arr.dtype}")
    dtype = np.float32 if u_arr.dtype == np.float32 else np.float64
    shape = u_arr.shape
    c_arr = np.asarray(C, dtype=np.float64)
    c_scalar = c_arr.size == 1
    c0 = float(c_arr.reshape(-1)[0]) if c_scalar else 1.0
    c_ok = math.isfinite(c0) and c0 > 0
    eta, q, flag = flux_kernel_flagged(
        u_arr, inv_L, z_i, u_star_it, u_star_ft,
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
    qe = np.empty(shape, dtype=dtype)
    qn = np.empty(shape, dtype=dtype)
    _finish_block(eta.reshape(-1), q.reshape(-1), flag.reshape(-1), e, nn, c_fac, qe.reshape(-1), qn.reshape(-1))
    return eta, q, qe, qn, flag


def flag_counts(flag) -> dict[str, int]:
    """Number of points with each bit of :data:`FLAG_BITS` set, and the number of invalid (masked) points.

    Parameters
    ----------
    flag : array_like of uint8
        Values of ``invalid_flag`` (numpy; a dask-backed DataArray is computed).

    Returns
    -------
    dict
        ``{name: count}`` for every name of :data:`FLAG_BITS`, plus ``"invalid"`` (points with any bit of
        :data:`INVALID_MASK`, i.e. NaN outputs) and ``"points"`` (total).
    """
    f = np.asarray(flag)
    if f.dtype != np.uint8:
        f = f.astype(np.uint8)
    hist = np.bincount(f.reshape(-1), minlength=256)  # one pass; counts per flag value
    values = np.arange(256)
    out = {name: int(hist[(values & bit) != 0].sum()) for name, bit in FLAG_BITS.items()}
    out["invalid"] = int(hist[(values & INVALID_MASK) != 0].sum())
    out["points"] = int(f.size)
    return out


def _add_counts(total: dict[str, int], part: dict[str, int]) -> None:
    for k, v in part.items():
        total[k] = total.get(k, 0) + v


def warn_invalid(counts: Mapping[str, int], *, where: str = "flux", stacklevel: int = 2) -> None:
    """Emit an :class:`InvalidInputWarning` reporting the counts of :func:`flag_counts`, if any are non-zero."""
    parts = [f"{_FLAG_PROBLEMS[name]}: {counts[name]} point(s)" for name in FLAG_BITS if counts.get(name, 0)]
    if not parts:
        return
    total = counts.get("points", 0)
    msg = (
        f"{where}: {counts.get('invalid', 0)} of {total} point(s) masked (NaN, reason in invalid_flag) -- "
        + "; ".join(parts)
    )
    warnings.warn(msg, InvalidInputWarning, stacklevel=stacklevel + 1)


# ==============================================================================================================
# 2. canonical variables: names, units, stability, dimensions, time
# ==============================================================================================================


def _units_of(da: xr.DataArray, override: str | None, name: str, source: str) -> str:
    if override is not None:
        return override
    units = da.attrs.get("units")
    if units is None or (isinstance(units, str) and not units.strip()):
        raise ValueError(
            f"{name} (file variable {source!r}) has no units attribute; set it in the file or pass "
            f"units={{'{name}': '...'}} (expected units of {CANONICAL[name].units!r})"
        )
    return str(units)


def _convert_units(da: xr.DataArray, name: str, source: str, units_override: str | None) -> xr.DataArray:
    spec = CANONICAL[name]
    units = _units_of(da, units_override, name, source)
    factor = conversion_factor(units, spec.units, name=f"{name} (file variable {source!r})")
    keep = {k: v for k, v in da.attrs.items() if k in ("cell_methods", "comment", "history")}
    out = da * factor if factor != 1.0 else da.copy(deep=False)
    if np.issubdtype(da.dtype, np.integer):
        out = out.astype(np.float64)
    out.attrs = {**spec.attrs(), **keep, "source_variable": source}
    if units != spec.units:
        out.attrs["source_units"] = units
    return out.rename(name)


def _rename_dims(ds: xr.Dataset) -> xr.Dataset:
    renames = {d: c for d, c in DIM_ALIASES.items() if d in ds.dims and c not in ds.dims and c not in ds.variables}
    if renames:
        ds = ds.rename(renames)  # renames the dimension and its coordinate variable, if any
    for coord in ("lat", "lon"):
        if coord in ds.dims and coord not in ds.variables:
            ds = _coord_from_2d(ds, coord)
    return ds


def _coord_from_2d(ds: xr.Dataset, coord: str) -> xr.Dataset:
    """1-D lat/lon from WRF's XLAT/XLONG (time, lat, lon) fields on a regular latitude-longitude grid."""
    src = {"lat": ("XLAT", "XLAT_M"), "lon": ("XLONG", "XLONG_M")}[coord]
    name = next((s for s in src if s in ds.variables), None)
    if name is None:
        return ds
    v = ds[name]
    other = "lon" if coord == "lat" else "lat"
    v = v.isel({d: 0 for d in v.dims if d not in (coord, other)})
    vals2 = np.asarray(v.transpose(*[d for d in (coord, other) if d in v.dims]).values, dtype=np.float64)
    if vals2.ndim == 2:
        line = vals2[:, 0]
        if not np.allclose(vals2, line[:, None], atol=1e-6, rtol=0):
            raise ValueError(
                f"{name} varies along {other}: a curvilinear grid; only regular latitude-longitude grids are supported"
            )
    else:
        line = vals2
    units = "degrees_north" if coord == "lat" else "degrees_east"
    std = "latitude" if coord == "lat" else "longitude"
    return ds.assign_coords({coord: (coord, line, {"units": units, "standard_name": std, "long_name": std})})


def _fix_field_dims(da: xr.DataArray, name: str, *, require_time: bool = True) -> xr.DataArray:
    """Squeeze size-1 extra dimensions and order as (time, lat, lon); wrong dimensions -> ValueError."""
    extra = [d for d in da.dims if d not in FIELD_DIMS]
    for d in extra:
        if da.sizes[d] != 1:
            raise ValueError(
                f"{name} has dimensions {tuple(da.dims)}; expected {FIELD_DIMS} (extra dimension {d!r} of size "
                f"{da.sizes[d]}; select one level first)"
            )
        da = da.isel({d: 0}, drop=True)
    want = FIELD_DIMS if require_time else tuple(d for d in FIELD_DIMS if d != "time")
    if set(da.dims) != set(want):
        raise ValueError(f"{name} has dimensions {tuple(da.dims)}; expected {want}")
    return da.transpose(*want)


@numba.njit(parallel=True, nogil=True, cache=True, error_model="numpy")
def _inv_l_loop(b, u, kappa, out):  # pragma: no cover  (compiled)
    for i in numba.prange(b.shape[0]):
        uu = np.float64(u[i])
        bb = np.float64(b[i])
        # u* <= 0 or invalid: 0 (-0.0), or NaN if b* itself is not finite
        out[i] = -kappa * bb / (uu * uu) if uu > 0.0 else -kappa * bb * 0.0


def _inv_l_from_b_star(b, u, *, kappa: float) -> np.ndarray:
    """1/L = -kappa b*/u*^2 in one pass (FMS buoyancy scale, design.md 4); 0 where u* <= 0."""
    b, u = np.broadcast_arrays(np.asarray(b), np.asarray(u))
    dtype = np.result_type(b.dtype, u.dtype, np.float32)
    out = np.empty(b.shape, dtype=dtype)
    _inv_l_loop(np.ascontiguousarray(b).reshape(-1), np.ascontiguousarray(u).reshape(-1), kappa, out.reshape(-1))
    return out


def _stability_from(ds: xr.Dataset, kappa: float) -> xr.DataArray | None:
    """inv_L from whichever of inv_L, L, b_star the dataset holds (physics.md 10.7; design.md 4)."""
    if "inv_L" in ds:
        return ds["inv_L"]
    spec = CANONICAL["inv_L"]
    if "L" in ds:
        L = ds["L"]
        inv = 1.0 / L.where(L != 0)  # L = 0 is invalid -> NaN (flagged); 1/(+-inf) = 0: neutral
        inv.attrs = {**spec.attrs(), "comment": "1/L from the Obukhov length L (L = +-inf -> 0, L = 0 -> NaN)"}
        return inv.rename("inv_L")
    if "b_star" in ds:
        if "u_star" not in ds:
            raise ValueError("inv_L from b_star needs u_star")
        b, u = ds["b_star"], ds["u_star"]
        # 1/L = -kappa b*/u*^2 (FMS monin_obukhov: zeta = -kappa b* z/u*^2, design.md 4). At u* = 0 (and where u*
        # itself is invalid, flagged through u_star) stability is irrelevant (eta_q = Q = 0): set 1/L = 0.
        dtype = np.result_type(b.dtype, u.dtype, np.float32)
        inv = xr.apply_ufunc(
            _inv_l_from_b_star, b, u, kwargs={"kappa": float(kappa)}, dask="parallelized", output_dtypes=[dtype]
        )
        inv.attrs = {
            **spec.attrs(),
            "comment": f"1/L = -kappa b_star/u_star^2 with kappa = {kappa} (FMS buoyancy scale); 0 where u_star <= 0",
        }
        return inv.rename("inv_L")
    return None


def to_canonical(
    ds: xr.Dataset,
    *,
    model: str = "auto",
    mapping: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    kappa: float = 0.4,
    require: Iterable[str] = ("u_star",),
    source: str = "input",
) -> xr.Dataset:
    """Rename a model's variables to the canonical ones, convert their units and derive ``inv_L``.

    Parameters
    ----------
    ds : xarray.Dataset
        Model output (lazy or in memory).
    model : {"auto", "fms", "wrf", "canonical"}
        Alias table of :data:`titanflux.variables.MODEL_ALIASES`; ``"auto"`` guesses from the names.
    mapping : dict, optional
        ``{canonical name: file variable name}``, overriding the model aliases (e.g. ``{"L": "obukhov_len"}``).
    units : dict, optional
        ``{canonical name: units}`` for variables whose units attribute is missing or wrong.
    kappa : float
        von Karman constant used to derive 1/L from FMS ``b_star`` [-] (FMS uses 0.4).
    require : iterable of str
        Canonical variables that must be found (``"inv_L"`` is satisfied by any of ``inv_L``, ``L``, ``b_star``;
        ``"direction"`` by ``u_wind``/``v_wind`` or ``tau_x``/``tau_y``).
    source : str
        Label used in error messages (file name).

    Returns
    -------
    xarray.Dataset
        Canonical variables (:data:`titanflux.variables.CANONICAL`) in canonical units with dimensions
        ``(time, lat, lon)``, the stability as ``inv_L``; other variables dropped, coordinates kept.

    Raises
    ------
    ValueError
        Missing required variables, unknown or inconvertible units, wrong dimensions, unknown mapping keys.
    """
    mapping = dict(mapping or {})
    units = dict(units or {})
    for key in list(mapping) + list(units):
        if key not in CANONICAL:
            raise ValueError(f"unknown canonical variable {key!r} in mapping/units; expected one of {list(CANONICAL)}")
    names = set(ds.data_vars)
    if model == "auto":
        try:
            model = detect_model(names | {v for v in mapping.values()})
        except ValueError:
            if "u_star" not in mapping:
                raise
            model = "canonical"
    aliases = dict(model_aliases(model))
    if mapping:
        # a user stability variable replaces the model's
        if any(k in mapping for k in ("inv_L", "L", "b_star")):
            for k in ("inv_L", "L", "b_star"):
                aliases.pop(k, None)
        if any(k in mapping for k in ("tau_x", "tau_y", "u_wind", "v_wind")):
            for k in ("tau_x", "tau_y", "u_wind", "v_wind"):
                if k not in mapping:
                    aliases.pop(k, None)
        aliases.update(mapping)
    ds = _rename_dims(ds)
    out = {}
    recipe: dict[str, tuple[str, float | None]] = {}
    for canon, fname in aliases.items():
        if fname in ds.variables and fname not in ds.dims:
            da = _fix_field_dims(ds[fname], f"{canon} (file variable {fname!r})")
            out[canon] = _convert_units(da, canon, fname, units.get(canon))
            recipe[canon] = (fname, _plain_read_factor(ds[fname], canon, units.get(canon)))
        elif canon in mapping:
            raise ValueError(f"{canon}: variable {fname!r} given in mapping is not in {source} (has {sorted(names)})")
    # stability: prefer inv_L, then L, then b_star
    stab_source = next((k for k in ("inv_L", "L", "b_star") if k in out), None)
    tmp = xr.Dataset(out)
    inv = _stability_from(tmp, kappa)
    for k in ("L", "b_star"):
        out.pop(k, None)
    if inv is not None:
        out["inv_L"] = inv
    # direction: both components of one kind
    for a, b in (("u_wind", "v_wind"), ("tau_x", "tau_y")):
        if (a in out) != (b in out):
            have, miss = (a, b) if a in out else (b, a)
            raise ValueError(f"{miss} missing in {source}: found {have} ({aliases.get(have)!r}) but not its partner")
    for need in require:
        if need == "direction":
            if not ({"u_wind", "v_wind"} <= set(out) or {"tau_x", "tau_y"} <= set(out)):
                raise ValueError(
                    f"no wind or surface-stress components in {source}: looked for u_wind/v_wind "
                    f"({aliases.get('u_wind')!r}/{aliases.get('v_wind')!r}) and tau_x/tau_y "
                    f"({aliases.get('tau_x')!r}/{aliases.get('tau_y')!r}); variables present: {sorted(names)}; "
                    "pass mapping={'u_wind': NAME, 'v_wind': NAME}"
                )
        elif need not in out:
            looked = (
                [aliases[k] for k in ("inv_L", "L", "b_star") if k in aliases] if need == "inv_L"
                else [aliases.get(need)]
            )
            hint = " (or pass stability='neutral')" if need in ("inv_L", "z_i") else ""
            raise ValueError(
                f"{need} ({CANONICAL[need].long_name}) not found in {source}: looked for {looked} (model {model!r}); "
                f"variables present: {sorted(names)}; pass mapping={{'{need}': NAME}}{hint}"
            )
    result = xr.Dataset(out, coords={k: v for k, v in ds.coords.items() if set(v.dims) <= set(FIELD_DIMS)})
    result.attrs = {k: v for k, v in ds.attrs.items() if k in ("history", "title", "source", "institution")}
    result.attrs["titanflux_input_model"] = model
    # how each variable follows from the file's, for write_flux's direct reader (private; see _direct_plan)
    result.encoding[_RECIPE_KEY] = {
        "vars": {
            k: recipe[k] for k in [*result.data_vars, "L", "b_star"] if k in recipe and (k in result or k == stab_source)
        },
        "stability": stab_source if "inv_L" in result else None,
        "kappa": float(kappa),
    }
    return result


#: Private encoding keys of the direct-read recipe: per file (to_canonical), of the inputs (open_gcm) and of the
#: flux dataset (compute_flux, read by write_flux).
_RECIPE_KEY = "_titanflux_recipe"
_INPUTS_PLAN_KEY = "_titanflux_inputs_plan"
_FLUX_PLAN_KEY = "_titanflux_flux_plan"


def _plain_read_factor(da: xr.DataArray, name: str, units_override: str | None) -> float | None:
    """The unit factor of a variable that is a plain netCDF read times that factor, else None.

    Plain: float32/float64 in the file and in memory, dimensions exactly (time, lat, lon), no scale_factor,
    add_offset or non-NaN fill value to decode (xarray's decoding is then the identity).
    """
    enc = da.encoding
    if tuple(da.dims) != FIELD_DIMS or da.dtype not in (np.float32, np.float64):
        return None
    if np.dtype(enc.get("dtype", da.dtype)) != da.dtype:
        return None
    for key in ("scale_factor", "add_offset"):
        if key in enc or key in da.attrs:
            return None
    for key in ("_FillValue", "missing_value"):
        for v in (enc.get(key), da.attrs.get(key)):
            if v is not None and not np.all(np.isnan(np.asarray(v, dtype=np.float64))):
                return None
    try:
        units = _units_of(da, units_override, name, "?")
        return float(conversion_factor(units, CANONICAL[name].units, name=name))
    except ValueError:
        return None


def check_plausible(ds: xr.Dataset, *, source: str = "input", warn: bool = True) -> dict[str, tuple[int, int]]:
    """Count values outside the plausible ranges of :data:`titanflux.variables.CANONICAL` (computes ``ds``).

    Meant for a small sample (e.g. the first time step of a file, as :func:`open_gcm` does): a value outside
    these generous bounds usually means wrongly labelled units. Values are not changed.

    Parameters
    ----------
    ds : xarray.Dataset
        Canonical variables (in memory, or small: they are computed).
    source : str
        Label for the warning.
    warn : bool
        Emit an :class:`ImplausibleInputWarning` when any value is outside its range.

    Returns
    -------
    dict
        ``{name: (n_outside, n_finite)}`` for each canonical variable present.
    """
    out = {}
    msgs = []
    for name, spec in CANONICAL.items():
        if name not in ds:
            continue
        vals = np.asarray(ds[name].values, dtype=np.float64)
        fin = vals[np.isfinite(vals)]
        bad = int(np.count_nonzero((fin < spec.plausible_min) | (fin > spec.plausible_max)))
        out[name] = (bad, int(fin.size))
        if bad:
            msgs.append(
                f"{name}: {bad} of {fin.size} value(s) outside [{spec.plausible_min:g}, {spec.plausible_max:g}] "
                f"{spec.units} (range {fin.min():.4g} .. {fin.max():.4g})"
            )
    if msgs and warn:
        warnings.warn(
            f"implausible input in {source} -- " + "; ".join(msgs) + " -- check the units attributes "
            "(values are used as given)",
            ImplausibleInputWarning,
            stacklevel=3,
        )
    return out


def _check_time(time: xr.DataArray, source: str = "input") -> None:
    t = np.asarray(time.values)
    if t.dtype.kind not in "fiu":
        raise ValueError(f"time in {source} must be numeric elapsed time (open with decode_times=False)")
    if t.size and not np.all(np.isfinite(t)):
        raise ValueError(f"time in {source} has missing or non-finite values")
    d = np.diff(t.astype(np.float64))
    if np.any(d <= 0):
        i = int(np.argmax(d <= 0))
        raise ValueError(
            f"time in {source} is not strictly increasing: time[{i}] = {t[i]!r} is followed by time[{i + 1}] = "
            f"{t[i + 1]!r}"
        )


def _time_seconds(ds: xr.Dataset, source: str, epoch: str | None) -> tuple[np.ndarray, str | None, str]:
    from titanflux import titan_time  # noqa: PLC0415

    if "time" not in ds.variables:
        if "XTIME" in ds.variables:
            tv = ds["XTIME"]
        else:
            raise ValueError(f"time: no time coordinate in {source}")
    else:
        tv = ds["time"]
    units = tv.attrs.get("units")
    if not units:
        raise ValueError(f"time in {source} has no units attribute (expected e.g. 'days since 0001-01-01')")
    calendar = tv.attrs.get("calendar", tv.attrs.get("calendar_type"))
    _, ref = titan_time.parse_time_units(units, calendar)
    seconds = titan_time.elapsed_seconds(
        np.asarray(tv.values), units, calendar, epoch=epoch if titan_time.normalize_calendar(calendar) else None
    )
    return seconds, ref, f"{units} ({calendar or 'standard'} calendar)"


def _choose_time_chunk(da: xr.DataArray, chunks, points: int) -> int:
    nt = da.sizes["time"]
    space = max(1, int(np.prod([da.sizes[d] for d in da.dims if d != "time"])))
    if isinstance(chunks, Mapping):
        if "time" in chunks and chunks["time"] not in (None, -1):
            return max(1, int(chunks["time"]))
        chunks = None
    if isinstance(chunks, (int, np.integer)) and not isinstance(chunks, bool):
        return max(1, int(chunks))
    target = max(1, points // space)
    disk = da.encoding.get("chunksizes")
    if disk:
        tdisk = int(disk[list(da.dims).index("time")]) if "time" in da.dims else 1
        if tdisk > 0:
            target = max(tdisk, (target // tdisk) * tdisk)
    return int(min(target, max(nt, 1)))


#: HDF5 chunk cache per input variable [bytes]. netCDF-C's default (64 MiB per variable) is meant for random
#: access; the reader here visits every chunk once, in order, so a small cache saves memory at no cost.
_INPUT_CHUNK_CACHE = 16 * 2**20


def _open_input(path: Path) -> xr.Dataset:
    """Open a GCM file lazily (raw time numbers, no dask yet) with a small HDF5 chunk cache."""
    import netCDF4  # noqa: PLC0415

    old = netCDF4.get_chunk_cache()  # a library-wide default, applied when a file is opened
    netCDF4.set_chunk_cache(_INPUT_CHUNK_CACHE, old[1], old[2])
    try:
        return xr.open_dataset(path, decode_times=False, chunks=None, cache=False, engine="netcdf4")
    finally:
        netCDF4.set_chunk_cache(*old)


def open_gcm(
    paths,
    model: str = "auto",
    mapping: Mapping[str, str] | None = None,
    *,
    chunks: int | Mapping[str, int] | None = None,
    units: Mapping[str, str] | None = None,
    kappa: float = 0.4,
    start_ls: float = 0.0,
    require: Iterable[str] = ("u_star", "inv_L", "z_i", "direction"),
    block_points: int = DEFAULT_BLOCK_POINTS,
    check: bool = True,
) -> xr.Dataset:
    """Open GCM netCDF files as a lazy Dataset of canonical variables (docs/conventions.md, "GCM input").

    Parameters
    ----------
    paths : path-like or sequence of path-like
        One or more files holding the same variables on the same grid, each a stretch of time; they are put in
        time order by their first time and must not overlap.
    model : {"auto", "fms", "tam", "wrf", "titanwrf", "canonical"}
        Variable names to expect (:data:`titanflux.variables.MODEL_ALIASES`); ``"auto"`` guesses.
    mapping : dict, optional
        ``{canonical: file variable}`` overrides (a user mapping), e.g. ``{"u_star": "ustar", "L": "mol"}``.
    chunks : int or dict, optional
        Time steps per dask chunk (``{"time": n}`` or ``n``). Default: about ``block_points`` grid points per
        chunk, rounded to a multiple of the files' own time chunking.
    units : dict, optional
        ``{canonical: units}`` overriding the files' units attributes.
    kappa : float
        von Karman constant for 1/L = -kappa b*/u*^2 (FMS) [-].
    start_ls : float
        Solar longitude at time 0 [deg], for the derived ``solar_longitude`` coordinate (when the files lack one).
    require : iterable of str
        Canonical variables that must be present (see :func:`to_canonical`); drop ``"inv_L"`` and ``"z_i"``
        for neutral-stability runs.
    block_points : int
        Target grid points per chunk for the default chunking.
    check : bool
        Check the first time step of each file against the plausible ranges of :mod:`titanflux.variables`
        (an :class:`ImplausibleInputWarning` points at wrongly labelled units). It reads one time step directly,
        before any dask array exists.

    Returns
    -------
    xarray.Dataset
        Dask-backed canonical variables ``(time, lat, lon)`` in SI units; ``time`` in elapsed seconds since the
        first file's reference date (``units = "seconds since 2000-01-01 00:00:00"``, nominal epoch), derived
        coordinates ``titan_year`` and ``solar_longitude``. Nothing is computed.

    Raises
    ------
    FileNotFoundError
        A path that does not exist.
    ValueError
        Missing variables, unknown units, wrong dimensions, missing or non-monotonic time, grids that differ
        between files.
    """
    from titanflux import titan_time  # noqa: PLC0415

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("no input files given")
    for p in paths:
        if not p.is_file():
            raise FileNotFoundError(f"input file {str(p)!r} does not exist")
    pieces = []
    epoch = None
    first_model = model
    for p in paths:
        label = repr(str(p))
        raw = _open_input(p)
        raw = _rename_dims(raw)
        seconds, ref, desc = _time_seconds(raw, label, epoch)
        if epoch is None:
            epoch = ref
        _check_time(xr.DataArray(seconds, dims="time"), label)
        kw = dict(model=first_model, mapping=mapping, units=units, kappa=kappa, require=require, source=label)
        # the first time step, in memory: names, units and dimensions are checked, values for plausibility
        sample = to_canonical(raw.isel(time=slice(0, 1)).load(), **kw)
        first_model = kw["model"] = sample.attrs["titanflux_input_model"]
        if check:
            check_plausible(sample, source=f"the first time step of {label}")
        # the fields as dask arrays reading the file chunk by chunk; small coordinates in memory
        u_name = sample["u_star"].attrs["source_variable"]
        tchunk = _choose_time_chunk(raw[u_name], chunks, block_points)
        small = [c for c in raw.coords if c not in raw.dims]
        raw = raw.assign_coords({c: raw[c].load() for c in small})
        raw = raw.assign(
            {v: raw[v].chunk({d: (tchunk if d == "time" else -1) for d in raw[v].dims})
             for v in raw.data_vars if "time" in raw[v].dims}
        )  # fmt: skip
        canon = to_canonical(raw, **kw)
        recipe = canon.encoding.get(_RECIPE_KEY)
        canon = canon.drop_vars([c for c in ("time", "XTIME") if c in canon.variables and c not in canon.dims])
        canon = canon.assign_coords(time=("time", seconds))
        canon["time"].attrs = {**_TIME_ATTRS, "comment": f"elapsed time since {ref}; input time units: {desc}"}
        pieces.append((float(seconds[0]) if seconds.size else math.inf, str(p), canon, recipe))
    pieces.sort(key=lambda x: x[0])
    if len(pieces) == 1:
        ds = pieces[0][2]
    else:
        for (_, pa, a, _), (_, pb, b, _) in zip(pieces[:-1], pieces[1:]):
            if a.sizes["time"] and b.sizes["time"] and not float(a["time"][-1]) < float(b["time"][0]):
                raise ValueError(f"time in {pb!r} overlaps {pa!r}: time is not strictly increasing across files")
            for c in ("lat", "lon"):
                if c in a.coords and c in b.coords and not np.array_equal(a[c].values, b[c].values):
                    raise ValueError(f"{c} differs between {pa!r} and {pb!r}: files must share one grid")
        ds = xr.concat([x[2] for x in pieces], dim="time", data_vars="minimal", coords="minimal", compat="override",
                       join="override", combine_attrs="drop_conflicts")
        tchunk = ds["u_star"].chunks[0][0]
        ds = ds.assign({v: ds[v].chunk({"time": tchunk}) for v in ds.data_vars})
        ds["time"].attrs = pieces[0][2]["time"].attrs
    _check_time(ds["time"])
    t = ds["time"].values
    if "titan_year" not in ds.coords:
        ds = ds.assign_coords(
            titan_year=("time", titan_time.titan_year(t), {"units": "1", "long_name": "Titan years since the start"})
        )
    if "solar_longitude" not in ds.coords:
        ds = ds.assign_coords(
            solar_longitude=(
                "time",
                titan_time.solar_longitude(t, start_ls=start_ls) if t.size else t,
                {"units": "degree", "long_name": "solar longitude Ls", "comment": f"Ls = {start_ls} at time 0"},
            )
        )
    hist = ds.attrs.get("history", "")
    ds.attrs["titanflux_inputs"] = " ".join(str(p) for p in paths)
    if hist:
        ds.attrs["history"] = hist
    ds.encoding.pop(_RECIPE_KEY, None)
    plan = _segments_plan(ds, pieces)
    if plan is not None:
        ds.encoding[_INPUTS_PLAN_KEY] = plan
    return ds


def _segments_plan(ds: xr.Dataset, pieces) -> dict | None:
    """The direct-read description of :func:`open_gcm`'s result, or None when some variable is not plain.

    ``segments``: ``(path, time steps, {canonical: (file variable, unit factor)})`` in time order;
    ``names``: the dask name of each variable, which :func:`compute_flux` and :func:`write_flux` compare to
    make sure that the arrays they are given are still these very ones (any later change gives new names).
    """
    segments, stab, kappa = [], None, None
    for i, (_, p, canon, recipe) in enumerate(pieces):
        if not recipe or any(f is None for _, f in recipe["vars"].values()):
            return None
        expected = {k for k in recipe["vars"] if k not in ("L", "b_star")}
        if expected | ({"inv_L"} if recipe["stability"] else set()) != set(canon.data_vars):
            return None
        same = recipe["stability"] == stab and recipe["kappa"] == kappa and set(recipe["vars"]) == set(segments[0][2])
        if i and not same:
            return None
        stab, kappa = recipe["stability"], recipe["kappa"]
        segments.append((p, int(canon.sizes["time"]), dict(recipe["vars"])))
    names = {}
    for v in ds.data_vars:
        name = getattr(ds[v].data, "name", None)
        if not isinstance(name, str) or tuple(ds[v].dims) != FIELD_DIMS:
            return None
        names[v] = name
    return {"segments": segments, "stability": stab, "kappa": kappa, "names": names}


# ==============================================================================================================
# 3. the xarray operator
# ==============================================================================================================


@dataclass(frozen=True)
class _ResolvedThresholds:
    u_star_it: Any  # float or DataArray
    u_star_ft: Any
    C: Any
    source: str
    provisional: bool


def _check_threshold_scalar(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def _as_field_or_scalar(name: str, value, field_dims: Sequence[str]):
    if isinstance(value, xr.DataArray):
        if value.ndim == 0:
            return _check_threshold_scalar(name, value.values)
        bad = [d for d in value.dims if d not in field_dims]
        if bad:
            raise ValueError(f"{name} has dimensions {tuple(value.dims)}; expected a subset of {tuple(field_dims)}")
        return value
    if np.ndim(value) == 0:
        return _check_threshold_scalar(name, value)
    raise ValueError(f"{name} must be a number or an xarray.DataArray over (lat, lon), got {type(value).__name__}")


def _lookup_table(table, grain_size, cohesion, env: Environment):
    """u*it, u*ft, C from a ThresholdTable at the grain size (and cohesion), scalars or lazy fields."""
    d = env.d_mean if grain_size is None else grain_size
    beta = cohesion
    label = table.name or "threshold table"
    if isinstance(d, xr.DataArray) or isinstance(beta, xr.DataArray):
        d_da = d if isinstance(d, xr.DataArray) else xr.DataArray(float(d))
        args = [d_da] if beta is None else [d_da, beta if isinstance(beta, xr.DataArray) else xr.DataArray(float(beta))]

        def _lk(*a):
            v = table.lookup(*a)
            return tuple(np.asarray(x, dtype=np.float64) for x in v)

        it, ft, c = xr.apply_ufunc(
            _lk, *args, dask="parallelized", output_dtypes=[np.float64] * 3, output_core_dims=[[], [], []]
        )
        src = f"{label} interpolated at the grain-size{'/cohesion' if beta is not None else ''} field: {table.source}"
        return _ResolvedThresholds(it, ft, c, src, bool(table.provisional))
    th = table.to_thresholds(d, beta)
    return _ResolvedThresholds(th.u_star_it, th.u_star_ft, th.C, th.source, bool(th.provisional))


def _resolve_thresholds(thresholds, env: Environment, grain_size, cohesion, C, field_dims) -> _ResolvedThresholds:
    from titanflux import thresholds as thmod  # noqa: PLC0415

    if thresholds is None:
        if env.name != "titan":
            raise ValueError(f"thresholds: no default for environment {env.name!r}; pass a table or values")
        thresholds = "titan_paper"
    if isinstance(thresholds, (str, os.PathLike)):
        res = _lookup_table(thmod.load_threshold_table(thresholds), grain_size, cohesion, env)
    elif isinstance(thresholds, thmod.ThresholdTable):
        res = _lookup_table(thresholds, grain_size, cohesion, env)
    elif isinstance(thresholds, Thresholds):
        res = _ResolvedThresholds(
            thresholds.u_star_it, thresholds.u_star_ft, thresholds.C, thresholds.source, thresholds.provisional
        )
    elif isinstance(thresholds, (Mapping, xr.Dataset)):
        keys = set(thresholds.keys()) if isinstance(thresholds, Mapping) else set(thresholds.data_vars)
        for k in ("u_star_it", "u_star_ft"):
            if k not in keys:
                raise ValueError(f"thresholds: {k} missing (given {sorted(keys)})")
        c = thresholds["C"] if "C" in keys else C
        if c is None:
            raise ValueError("thresholds: C missing; pass C= or include 'C' in the thresholds")
        src = thresholds.get("source", "explicit values") if isinstance(thresholds, Mapping) else "explicit fields"
        prov = bool(thresholds.get("provisional", False)) if isinstance(thresholds, Mapping) else False
        res = _ResolvedThresholds(thresholds["u_star_it"], thresholds["u_star_ft"], c, str(src), prov)
    else:
        raise ValueError(
            "thresholds must be None, a table name or path, a ThresholdTable, a Thresholds, or a mapping with "
            f"u_star_it, u_star_ft (and C); got {type(thresholds).__name__}"
        )
    if grain_size is not None or cohesion is not None:
        if not isinstance(thresholds, (str, os.PathLike, thmod.ThresholdTable)):
            raise ValueError("grain_size/cohesion fields need a threshold table (thresholds=NAME or a ThresholdTable)")
    c_val = res.C if C is None else C
    it = _as_field_or_scalar("u_star_it", res.u_star_it, field_dims)
    ft = _as_field_or_scalar("u_star_ft", res.u_star_ft, field_dims)
    c_val = _as_field_or_scalar("C", c_val, field_dims)
    if isinstance(it, float) and isinstance(ft, float) and ft < it:
        raise ValueError(f"u_star_ft ({ft}) must be >= u_star_it ({it})")
    return _ResolvedThresholds(it, ft, c_val, res.source, res.provisional)


def _is_lazy(obj) -> bool:
    return getattr(getattr(obj, "data", None), "dask", None) is not None or hasattr(
        getattr(obj, "data", None), "__dask_graph__"
    )


def _history_line(params: Mapping[str, Any]) -> str:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    args = ", ".join(f"{k}={v}" for k, v in params.items())
    return f"{stamp}: titanflux {__version__} compute_flux({args})"


def compute_flux(
    ds: xr.Dataset | Mapping[str, xr.DataArray],
    thresholds=None,
    env: Environment | None = None,
    *,
    grain_size=None,
    cohesion=None,
    C: float | xr.DataArray | None = None,
    stability: str = "monin_obukhov",
    direction: str = "auto",
    keep_u_star: bool = True,
    warn: bool = True,
) -> xr.Dataset:
    """Intermittency factor and vector saltation mass flux on gridded fields, lazily (S17-S22, eq. 6).

    Parameters
    ----------
    ds : xarray.Dataset or mapping of DataArray
        Canonical variables (:func:`open_gcm` or :func:`to_canonical`): ``u_star`` [m s-1], ``inv_L`` [m-1] (or
        ``L`` [m] or ``b_star`` [m s-2]), ``z_i`` [m], and ``u_wind``/``v_wind`` [m s-1] or ``tau_x``/``tau_y``
        [Pa], with dimensions ``(time, lat, lon)`` and a strictly increasing ``time``. Values must be in the
        canonical units (unit conversion is :func:`to_canonical`'s job); they may be dask-backed.
    thresholds : str, path, ThresholdTable, Thresholds or mapping, optional
        A shipped table name (default ``"titan_paper"`` for Titan) or table file, looked up at ``grain_size``
        (and ``cohesion``); a :class:`~titanflux.environment.Thresholds`; or ``{"u_star_it": .., "u_star_ft": ..,
        "C": ..}`` with numbers or DataArrays over (lat, lon) (thresholds varying in space).
    env : Environment, optional
        Planet preset; default :class:`~titanflux.environment.Titan`. Supplies rho_f, g, kappa, z_s, z0_gcm,
        f_omega and the default grain size.
    grain_size : float or DataArray, optional
        Grain diameter [m] (a field over (lat, lon) allowed) at which the table is read; default ``env.d_mean``.
    cohesion : float or DataArray, optional
        Splash cohesion beta [N m-1] for tables with a beta axis.
    C : float or DataArray, optional
        Flux coefficient of eq. 6 [-], overriding the table's (provisional, physics.md 10.6).
    stability : {"monin_obukhov", "neutral"}
        ``"neutral"`` ignores inv_L and z_i (S22 with z_i/L = 0).
    direction : {"auto", "wind", "stress"}
        Which components give the flux direction; ``"auto"`` prefers the wind.
    keep_u_star : bool
        Copy ``u_star`` into the result (the climatology's transport statistics use it).
    warn : bool
        For in-memory (numpy) input, warn at once about invalid points (lazy input is reported by
        :func:`write_flux`, or by :func:`warn_invalid` on :func:`flag_counts` of ``invalid_flag``).

    Returns
    -------
    xarray.Dataset
        ``eta_q``, ``mass_flux``, ``mass_flux_east``, ``mass_flux_north`` (float dtype of u_star),
        ``invalid_flag`` (uint8, :data:`FLAG_BITS`), ``u_star``, ``u_star_it``, ``u_star_ft`` (and
        ``flux_coefficient_C`` when C varies), the input coordinates, CF attributes and a history line. Lazy
        (dask) when the input is.

    Raises
    ------
    ValueError
        Missing variables, wrong dimensions, missing or non-monotonic time, invalid scalar parameters.
    """
    env = Titan() if env is None else env
    if not isinstance(ds, xr.Dataset):
        ds = xr.Dataset(dict(ds))
    if stability not in ("monin_obukhov", "neutral"):
        raise ValueError(f"stability must be 'monin_obukhov' or 'neutral', got {stability!r}")
    if "u_star" not in ds:
        raise ValueError(f"u_star (friction velocity) missing from the input (has {sorted(ds.data_vars)})")
    u = _fix_field_dims(ds["u_star"], "u_star")
    if "time" not in ds.coords:
        raise ValueError("time: the input has no time coordinate")
    _check_time(ds["time"])
    fields = {"u_star": u}
    if stability == "monin_obukhov":
        inv = _stability_from(ds, env.kappa)
        if inv is None:
            raise ValueError(
                "inv_L (inverse Obukhov length) missing: give inv_L, L or b_star, or use stability='neutral'"
            )
        fields["inv_L"] = _fix_field_dims(inv, "inv_L")
        if "z_i" not in ds:
            raise ValueError("z_i (boundary-layer depth) missing; give z_i or use stability='neutral'")
        fields["z_i"] = _fix_field_dims(ds["z_i"], "z_i")
    if direction not in ("auto", "wind", "stress"):
        raise ValueError(f"direction must be 'auto', 'wind' or 'stress', got {direction!r}")
    have_wind = "u_wind" in ds and "v_wind" in ds
    have_stress = "tau_x" in ds and "tau_y" in ds
    if direction == "auto":
        direction = "wind" if have_wind else "stress" if have_stress else "none"
    if direction == "wind" and not have_wind or direction == "stress" and not have_stress or direction == "none":
        want = "u_wind and v_wind" if direction != "stress" else "tau_x and tau_y"
        raise ValueError(f"{want} missing: the flux direction needs wind (or surface-stress) components")
    ce, cn = ("u_wind", "v_wind") if direction == "wind" else ("tau_x", "tau_y")
    fields["east"] = _fix_field_dims(ds[ce], ce)
    fields["north"] = _fix_field_dims(ds[cn], cn)
    try:
        xr.align(*fields.values(), join="exact")
    except ValueError as exc:
        raise ValueError(f"input fields are not on the same grid/time axis: {exc}") from None

    th = _resolve_thresholds(thresholds, env, grain_size, cohesion, C, FIELD_DIMS)
    params = dict(rho_f=env.rho_f, g=env.g, kappa=env.kappa, z_s=env.z_s, z0=env.z0_gcm, f_omega=env.f_omega)
    # validate the scalar parameters once, eagerly (the kernel would raise inside a dask task otherwise)
    flux_kernel_flagged(
        np.zeros(1), 0.0, None, 0.03, 0.12, C=1.0, rho_f=env.rho_f, g=env.g, kappa=env.kappa, z_s=env.z_s,
        z0=env.z0_gcm, f_omega=env.f_omega,
    )
    names = ["u_star", "inv_L", "z_i", "east", "north"]
    present = [n for n in names if n in fields]
    extras = {"u_star_it": th.u_star_it, "u_star_ft": th.u_star_ft, "C": th.C}
    extra_arrays = {k: v for k, v in extras.items() if isinstance(v, xr.DataArray)}
    extra_scalars = {k: v for k, v in extras.items() if not isinstance(v, xr.DataArray)}
    order = present + list(extra_arrays)

    def _block(*arrays):
        got = dict(zip(order, arrays))
        vals = {**extra_scalars, **{k: got[k] for k in extra_arrays}}
        return flux_block(
            got["u_star"],
            got.get("inv_L", 0.0),
            got.get("z_i"),
            got["east"],
            got["north"],
            vals["u_star_it"],
            vals["u_star_ft"],
            vals["C"],
            **params,
        )

    dtype = np.float32 if u.dtype == np.float32 else np.float64
    inputs = [fields[n] for n in present] + list(extra_arrays.values())
    lazy = any(_is_lazy(a) for a in inputs)
    outs = xr.apply_ufunc(
        _block,
        *inputs,
        dask="parallelized",
        output_dtypes=[dtype, dtype, dtype, dtype, np.uint8],
        output_core_dims=[[], [], [], [], []],
        keep_attrs=False,
    )
    outs = [o.transpose(*FIELD_DIMS) for o in outs]
    cell_methods = u.attrs.get("cell_methods", "time: point")
    common = {"cell_methods": cell_methods}
    meta = {
        "eta_q": {
            "units": "1",
            "long_name": "saltation intermittency factor",
            "description": "fraction of time with active saltation, eta_q of Comola et al. (2022) eq. S17",
        },
        "mass_flux": {
            "units": "kg m-1 s-1",
            "long_name": "saltation mass flux magnitude",
            "description": "|Q| = eta_q C (rho_f/g)(u*^2 - u*it^2)(u* + u*it) for u* > u*it, else 0 (eq. 6, "
            "reconstructed, physics.md 10.6)",
        },
        "mass_flux_east": {
            "units": "kg m-1 s-1",
            "long_name": "eastward saltation mass flux",
            "description": f"eastward component of the flux vector, along the {direction} (where the sand goes)",
            "direction_convention": "to",
        },
        "mass_flux_north": {
            "units": "kg m-1 s-1",
            "long_name": "northward saltation mass flux",
            "description": f"northward component of the flux vector, along the {direction} (where the sand goes)",
            "direction_convention": "to",
        },
        "invalid_flag": {
            "units": "1",
            "long_name": "invalid input flag",
            "flag_masks": np.array(list(FLAG_BITS.values()), dtype=np.uint8),
            "flag_meanings": " ".join(_FLAG_MEANINGS[k] for k in FLAG_BITS),
            "comment": "bitwise OR of the reasons; every float output is NaN where invalid_flag != 0",
        },
    }
    data_vars = {}
    for name, arr in zip(("eta_q", "mass_flux", "mass_flux_east", "mass_flux_north", "invalid_flag"), outs):
        arr.attrs = {**meta[name], **common}
        data_vars[name] = arr
    if keep_u_star:
        us = u.copy(deep=False)
        us.attrs = {**CANONICAL["u_star"].attrs(), "cell_methods": cell_methods}
        data_vars["u_star"] = us
    thr_attrs = {
        "u_star_it": {"units": "m s-1", "long_name": "impact threshold friction velocity"},
        "u_star_ft": {"units": "m s-1", "long_name": "fluid threshold friction velocity"},
    }
    for k in ("u_star_it", "u_star_ft"):
        v = th.u_star_it if k == "u_star_it" else th.u_star_ft
        da = v.copy(deep=False) if isinstance(v, xr.DataArray) else xr.DataArray(np.float64(v))
        da.attrs = {**thr_attrs[k], "source": th.source}
        data_vars[k] = da
    if isinstance(th.C, xr.DataArray):
        cda = th.C.copy(deep=False)
        cda.attrs = {"units": "1", "long_name": "flux coefficient C of eq. 6", "source": th.source}
        data_vars["flux_coefficient_C"] = cda
    out = xr.Dataset(data_vars, coords=u.coords)
    for c in ds.coords:
        if c not in out.coords and set(ds[c].dims) <= set(FIELD_DIMS):
            out = out.assign_coords({c: ds[c]})
    c_attr = float(th.C) if not isinstance(th.C, xr.DataArray) else "variable flux_coefficient_C"
    record = dict(
        thresholds=(thresholds if isinstance(thresholds, (str, os.PathLike)) else type(thresholds).__name__)
        if thresholds is not None else "titan_paper",
        u_star_it=th.u_star_it if isinstance(th.u_star_it, float) else "field",
        u_star_ft=th.u_star_ft if isinstance(th.u_star_ft, float) else "field",
        C=c_attr,
        grain_size="field" if isinstance(grain_size, xr.DataArray) else grain_size,
        cohesion="field" if isinstance(cohesion, xr.DataArray) else cohesion,
        env=env.name,
        stability=stability,
        direction=direction,
    )
    record = {k: v for k, v in record.items() if v is not None}
    hist = _history_line(record)
    old = ds.attrs.get("history")
    out.attrs = {
        "Conventions": "CF-1.8",
        "title": "Saltation intermittency and mass flux (titanflux)",
        "titanflux_version": __version__,
        "history": hist + ("\n" + old if old else ""),
        "references": "Comola et al. (2022, Geophysical Research Letters) and its supplement (S17-S22, eq. 6)",
        "flux_coefficient_C": c_attr,
        "thresholds_source": th.source,
        "thresholds_provisional": "true" if th.provisional else "false",
        "direction_convention": "to",
        "direction_source": direction,
        "stability": stability,
        "environment": env.name,
        "kappa": env.kappa,
        "z_s": env.z_s,
        "z0": env.z0_gcm,
        "f_omega": env.f_omega,
        "rho_f": env.rho_f,
        "g": env.g,
    }
    for k in ("titanflux_inputs", "titanflux_input_model"):
        if k in ds.attrs:
            out.attrs[k] = ds.attrs[k]
    plan = ds.encoding.get(_INPUTS_PLAN_KEY) if lazy and not extra_arrays else None
    if plan is not None:
        canon_of = {"u_star": "u_star", "inv_L": "inv_L", "z_i": "z_i", "east": ce, "north": cn}
        inputs = {n: canon_of[n] for n in present}
        if all(getattr(fields[n].data, "name", None) == plan["names"].get(c) for n, c in inputs.items()):
            out.encoding[_FLUX_PLAN_KEY] = {
                "segments": plan["segments"], "stability": plan["stability"], "kappa": plan["kappa"],
                "inputs": inputs, "scalars": dict(extra_scalars), "params": dict(params),
                "names": {v: out[v].data.name for v in out.data_vars if _is_lazy(out[v])},
            }  # fmt: skip
    if warn and not lazy:
        warn_invalid(flag_counts(out["invalid_flag"].values), where="compute_flux")
    return out


# ==============================================================================================================
# 4. writing: streamed, compressed, atomic
# ==============================================================================================================


@dataclass
class FluxWriteSummary:
    """What :func:`write_flux` wrote.

    Attributes
    ----------
    path : pathlib.Path
        The final file.
    counts : dict
        :func:`flag_counts` totals over the whole file.
    blocks : int
        Number of blocks streamed.
    seconds : float
        Wall time of the write, computing included [s].
    compute_wait_seconds : float
        Time the writing loop waited for blocks to be computed (reading + kernel) [s].
    write_seconds : float
        Time it spent handing blocks to the writer, or waiting for it (the writer is the bottleneck when
        this is large) [s].
    writer : str
        ``"process"`` or ``"thread"``.
    reader : str
        ``"direct"`` (the input files read block by block with netCDF4, see :func:`write_flux`), ``"dask"``
        (the dask graph computed) or ``"memory"`` (in-memory dataset).
    """

    path: Path
    counts: dict[str, int] = field(default_factory=dict)
    blocks: int = 0
    seconds: float = 0.0
    compute_wait_seconds: float = 0.0
    write_seconds: float = 0.0
    writer: str = ""
    reader: str = ""


def _netcdf_lock():
    """The lock xarray holds around netCDF-C/HDF5 calls (neither library is thread-safe)."""
    try:
        from xarray.backends.netCDF4_ import NETCDF4_PYTHON_LOCK  # noqa: PLC0415

        return NETCDF4_PYTHON_LOCK
    except ImportError:  # pragma: no cover
        from xarray.backends.locks import HDF5_LOCK  # noqa: PLC0415

        return HDF5_LOCK


def _attr_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (np.ndarray, list, tuple)):
        return np.asarray(v)
    if isinstance(v, (int, float, str, np.number)):
        return v
    return str(v)


def _time_blocks(var: xr.DataArray, time_chunk: int) -> list[tuple[int, int]]:
    nt = var.sizes["time"]
    chunks = getattr(var.data, "chunks", None)
    if chunks is not None:
        lengths = chunks[var.dims.index("time")]
    else:
        lengths = [time_chunk] * (nt // time_chunk) + ([nt % time_chunk] if nt % time_chunk else [])
    out, t0 = [], 0
    for n in lengths:
        out.append((t0, t0 + int(n)))
        t0 += int(n)
    return [b for b in out if b[1] > b[0]]


@contextlib.contextmanager
def scheduler_context(scheduler: Any = None):
    """Resolve a scheduler specification into something :func:`write_flux` can compute with.

    Parameters
    ----------
    scheduler : None, str or distributed.Client
        ``None`` (dask's default, threads unless a distributed client is active), ``"threads"``,
        ``"synchronous"``, ``"processes"``, ``"local"`` or ``"local:N"`` (start a ``distributed.LocalCluster``
        of N single-threaded worker processes, default 2, closed on exit), an address such as
        ``"tcp://host:8786"`` (connect a ``distributed.Client``), or a ``distributed.Client``.

    Yields
    ------
    distributed.Client or str or None
        A client, a dask scheduler name, or None.
    """
    if scheduler is None or scheduler in ("threads", "synchronous", "sync", "processes", "single-threaded"):
        if scheduler is None:
            try:
                from distributed import default_client  # noqa: PLC0415

                yield default_client()
                return
            except (ImportError, ValueError):
                pass
        yield scheduler
        return
    if not isinstance(scheduler, str):
        yield scheduler  # a distributed.Client (or compatible)
        return
    from distributed import Client, LocalCluster  # noqa: PLC0415

    if scheduler == "local" or scheduler.startswith("local:"):
        n = int(scheduler.split(":", 1)[1]) if ":" in scheduler else 2
        if n < 1:
            raise ValueError(f"scheduler {scheduler!r}: need at least one worker")
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            with Client(cluster) as client:
                yield client
        return
    with Client(scheduler) as client:
        yield client


def _is_client(obj) -> bool:
    return hasattr(obj, "compute") and hasattr(obj, "gather") and hasattr(obj, "scheduler")


def _nc_create(spec: dict):
    """Create the netCDF file described by ``spec`` (coordinates and static variables written); returns
    ``(dataset, {name: variable})``. Self-contained (numpy, netCDF4): it also runs in the writer process."""
    import netCDF4  # noqa: PLC0415
    import numpy as np  # noqa: PLC0415

    nc = netCDF4.Dataset(spec["path"], "w", format="NETCDF4")
    try:
        for d, n in spec["dims"].items():
            nc.createDimension(d, n)
        for name, dims, values, attrs in spec["coords"]:
            v = nc.createVariable(name, values.dtype, dims)
            v.set_auto_maskandscale(False)
            v.setncatts(attrs)
            v[...] = values
        ncvars = {}
        for name, dtype, dims, fill, kwargs, attrs, cache in spec["variables"]:
            v = nc.createVariable(name, np.dtype(dtype), dims, fill_value=fill, **kwargs)
            v.set_auto_maskandscale(False)
            if cache:
                v.set_var_chunk_cache(size=cache, nelems=1009, preemption=0.75)
            v.setncatts(attrs)
            ncvars[name] = v
        nc.setncatts(spec["global_attrs"])
        for name, values in spec["static"].items():
            ncvars[name][...] = values
    except BaseException:
        nc.close()
        raise
    return nc, ncvars


def _writer_child_main() -> None:  # pragma: no cover  (runs in the writer process; tested through write_flux)
    """Writer process: create the file, write the blocks handed over in shared memory, close.

    Runs in a fresh interpreter (``python -c`` with this function's source and :func:`_nc_create`'s), so it
    imports only numpy and netCDF4 and has its own HDF5 library state: compression overlaps with the reading and
    computing in the main process. Messages are pickles on stdin/stdout.
    """
    import os  # noqa: PLC0415
    import pickle  # noqa: PLC0415
    import sys  # noqa: PLC0415
    from multiprocessing import resource_tracker, shared_memory  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    chan_in, chan_out = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # keep the message channel clean

    def send(msg):
        pickle.dump(msg, chan_out, protocol=pickle.HIGHEST_PROTOCOL)
        chan_out.flush()

    nc = shm = None
    spec = {}
    try:
        spec = pickle.load(chan_in)
        try:
            shm = shared_memory.SharedMemory(name=spec["shm_name"], track=False)
        except TypeError:  # Python < 3.13: stop the resource tracker from unlinking the parent's segment
            shm = shared_memory.SharedMemory(name=spec["shm_name"])
            resource_tracker.unregister(shm._name, "shared_memory")
        nc, ncvars = _nc_create(spec)  # noqa: F821  (defined in the child's source)
        send(("ready",))
        while True:
            msg = pickle.load(chan_in)
            if msg[0] == "block":
                _, slot, t0, t1, layout = msg
                for name, offset, shape, dtype in layout:
                    view = np.ndarray(shape, dtype=dtype, buffer=shm.buf, offset=offset)
                    ncvars[name][t0:t1, ...] = view
                    del view
                send(("done", slot))
            elif msg[0] == "finish":
                for name, attrs in msg[1].items():
                    ncvars[name].setncatts(attrs)
                nc.close()
                nc = None
                send(("closed",))
                return
            else:  # "abort"
                raise RuntimeError("aborted by the main process")
    except BaseException as exc:  # noqa: BLE001
        if nc is not None:
            try:
                nc.close()
            except Exception:  # noqa: BLE001
                pass
        if spec.get("path"):
            try:
                os.remove(spec["path"])
            except OSError:
                pass
        try:
            send(("error", f"{type(exc).__name__}: {exc}"))
        except Exception:  # noqa: BLE001
            pass
    finally:
        if shm is not None:
            shm.close()


class _ThreadWriter:
    """Writes blocks in this process, under the netCDF/HDF5 lock that xarray's readers hold."""

    def __init__(self, spec: dict):
        self.lock = _netcdf_lock()
        with self.lock:
            self.nc, self.vars = _nc_create(spec)

    def write(self, t0: int, t1: int, block: Mapping[str, np.ndarray]) -> int:
        with self.lock:
            for name, vals in block.items():
                v = self.vars[name]
                v[t0:t1, ...] = vals.astype(v.dtype, copy=False)
        return t1 - t0

    def drain(self) -> int:
        return 0

    def finish(self, attrs: Mapping[str, Mapping[str, Any]]) -> int:
        with self.lock:
            for name, a in attrs.items():
                self.vars[name].setncatts(a)
            self.nc.close()
            self.nc = None
        return 0

    def abort(self) -> None:
        if self.nc is not None:
            with contextlib.suppress(Exception), self.lock:
                self.nc.close()
            self.nc = None


class _ProcessWriter:
    """Writes blocks in a separate process (its own HDF5), handing them over through shared memory."""

    def __init__(self, spec: dict, layout: Sequence[tuple[str, tuple[int, ...], str]], slots: int = 3):
        import inspect  # noqa: PLC0415
        import pickle  # noqa: PLC0415
        import subprocess  # noqa: PLC0415
        import sys  # noqa: PLC0415
        from multiprocessing import shared_memory  # noqa: PLC0415

        self._pickle = pickle
        self.layout = []
        offset = 0
        for name, shape, dtype in layout:  # shape: the largest block
            nbytes = int(np.prod(shape)) * np.dtype(dtype).itemsize
            self.layout.append((name, offset, tuple(shape), np.dtype(dtype).str))
            offset += (nbytes + 63) // 64 * 64
        self.slot_bytes = max(offset, 64)
        self.shm = shared_memory.SharedMemory(create=True, size=self.slot_bytes * slots)
        self.free = deque(range(slots))
        self.busy: dict[int, int] = {}
        code = (
            inspect.getsource(_nc_create) + "\n" + inspect.getsource(_writer_child_main) + "\n_writer_child_main()\n"
        )
        self.proc = None
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=None
            )
            self._send({**spec, "shm_name": self.shm.name})
            self._expect("ready")
        except BaseException:
            self.abort()
            raise

    def _send(self, msg) -> None:
        try:
            self._pickle.dump(msg, self.proc.stdin, protocol=self._pickle.HIGHEST_PROTOCOL)
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self._died()

    def _died(self):
        code = self.proc.wait(timeout=30)
        raise OSError(f"the netCDF writer process ended unexpectedly (exit code {code})")

    def _recv(self):
        try:
            msg = self._pickle.load(self.proc.stdout)
        except EOFError:
            self._died()
        if msg[0] == "error":
            raise OSError(f"writing the flux file failed in the writer process: {msg[1]}")
        return msg

    def _expect(self, kind: str):
        msg = self._recv()
        if msg[0] != kind:
            raise OSError(f"writer process protocol error: expected {kind!r}, got {msg[0]!r}")
        return msg

    def _collect_one(self) -> int:
        msg = self._expect("done")
        slot = msg[1]
        self.free.append(slot)
        return self.busy.pop(slot)

    def write(self, t0: int, t1: int, block: Mapping[str, np.ndarray]) -> int:
        written = 0
        while not self.free:
            written += self._collect_one()
        slot = self.free.popleft()
        base = slot * self.slot_bytes
        layout = []
        for name, offset, shape, dtype in self.layout:
            vals = block[name]
            n = vals.shape[0]
            sub = (n, *shape[1:])
            view = np.ndarray(sub, dtype=dtype, buffer=self.shm.buf, offset=base + offset)
            np.copyto(view, vals, casting="same_kind")
            del view
            layout.append((name, base + offset, sub, dtype))
        self.busy[slot] = t1 - t0
        self._send(("block", slot, t0, t1, layout))
        return written

    def drain(self) -> int:
        written = 0
        while self.busy:
            written += self._collect_one()
        return written

    def finish(self, attrs: Mapping[str, Mapping[str, Any]]) -> int:
        written = self.drain()
        self._send(("finish", dict(attrs)))
        self._expect("closed")
        self.proc.wait(timeout=60)
        self._release()
        return written

    def abort(self) -> None:
        if self.proc is not None:
            with contextlib.suppress(Exception):
                if self.proc.poll() is None:
                    self.proc.kill()
                self.proc.wait(timeout=30)
        self._release()

    def _release(self) -> None:
        if self.proc is not None:
            with contextlib.suppress(Exception):
                self.proc.stdin.close()
            with contextlib.suppress(Exception):
                self.proc.stdout.close()
        if self.shm is not None:
            with contextlib.suppress(Exception):
                self.shm.close()
            with contextlib.suppress(Exception):
                self.shm.unlink()
            self.shm = None


def _malloc_trim():
    """A function returning freed heap memory to the OS (glibc ``malloc_trim``), or a no-op elsewhere.

    Blocks of tens of MB are allocated and freed at every step; glibc's adaptive mmap threshold then serves
    them from the heap, whose freed pages it keeps: without trimming, resident memory creeps up with the
    number of blocks (measured: 0.6 -> 1.0 GB over 25 blocks).
    """
    import ctypes  # noqa: PLC0415
    import sys  # noqa: PLC0415

    if sys.platform.startswith("linux"):
        try:
            fn = ctypes.CDLL(None).malloc_trim
            fn.argtypes = [ctypes.c_size_t]
            return lambda: fn(0)
        except (OSError, AttributeError):  # pragma: no cover  (musl and others)
            pass
    return lambda: None


#: Outputs smaller than this are written in-process (a writer process costs ~0.5 s to start) [bytes].
_PROCESS_WRITER_MIN_BYTES = 256 * 2**20


def write_flux(
    ds: xr.Dataset,
    path: str | os.PathLike,
    *,
    scheduler: Any = None,
    progress: bool = True,
    compression: str | None = "zstd",
    complevel: int = 1,
    time_chunk: int | None = None,
    float_dtype: str = "float32",
    writer: str = "auto",
    warn: bool = True,
) -> FluxWriteSummary:
    """Write a :func:`compute_flux` result to netCDF, streaming time blocks (out of core), atomically.

    Each block (one dask chunk along time) is computed -- all variables from one evaluation of the block
    function -- and written while the next block is being computed. The file is created under a temporary name
    in the target folder and renamed when complete; on any error (or interruption) the temporary file is
    removed and no file appears under ``path``. Invalid-point counts are gathered from the blocks as they are
    written (no second pass), stored as attributes of ``invalid_flag`` and reported in an
    :class:`InvalidInputWarning`.

    Direct reader: when ``ds`` is, unchanged, the result of :func:`compute_flux` on :func:`open_gcm` output
    whose variables are plain netCDF floats (no scale/offset or non-NaN fill value to decode; units, renames
    and b_star or L -> 1/L are applied to the numpy blocks), with scalar thresholds, and ``scheduler`` is None
    (no distributed client active), the input blocks are read with netCDF4 directly -- a background thread
    reads the next blocks while this one runs the kernel -- instead of through the dask graph (xarray's
    indexing layers cost ~30 % of the read time). The values are the same operations on the same numbers, bit
    for bit; any other dataset, or any ``scheduler``, takes the dask path. ``FluxWriteSummary.reader`` says which.

    Parameters
    ----------
    ds : xarray.Dataset
        Flux dataset (lazy or in memory) with dimensions (time, lat, lon).
    path : path-like
        Output file.
    scheduler : None, str or distributed.Client
        See :func:`scheduler_context`.
    progress : bool
        Show a tqdm progress bar (time steps written).
    compression : {"zstd", "zlib", None}
        HDF5 compression filter, with byte shuffle. ``"zstd"`` (default) compresses about 5x faster than zlib
        and as well on these fields; it needs netCDF-C >= 4.9 with the HDF5 filter plugins (shipped with the
        netCDF4 Python wheels). ``"zlib"`` is readable by every netCDF-4 tool.
    complevel : int
        Compression level: zlib 1..9, zstd -22..22 (negative levels trade ratio for speed); default 1.
    time_chunk : int, optional
        Time steps per netCDF chunk and per block for in-memory input; default the dask chunk length.
    float_dtype : {"float32", "float64"}
        Storage type of the float variables.
    writer : {"auto", "process", "thread"}
        ``"process"`` compresses and writes in a separate process (its own HDF5 library state), so that
        writing overlaps with reading and computing instead of queueing behind the HDF5 lock; ``"thread"``
        writes in this process; ``"auto"`` uses a process for outputs above 256 MiB.
    warn : bool
        Emit the :class:`InvalidInputWarning`.

    Returns
    -------
    FluxWriteSummary
    """
    import time as _time  # noqa: PLC0415

    from tqdm.auto import tqdm  # noqa: PLC0415

    t_start = _time.perf_counter()
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"output folder {str(path.parent)!r} does not exist")
    if compression not in ("zlib", "zstd", None, "none"):
        raise ValueError(f"compression must be 'zstd', 'zlib' or None, got {compression!r}")
    compression = None if compression == "none" else compression
    lo, hi = {"zlib": (1, 9), "zstd": (-22, 22)}.get(compression, (-(2**31), 2**31))
    if not (isinstance(complevel, (int, np.integer)) and lo <= complevel <= hi):
        raise ValueError(f"complevel for {compression} must be an integer in [{lo}, {hi}], got {complevel!r}")
    if float_dtype not in ("float32", "float64"):
        raise ValueError(f"float_dtype must be 'float32' or 'float64', got {float_dtype!r}")
    if writer not in ("auto", "process", "thread"):
        raise ValueError(f"writer must be 'auto', 'process' or 'thread', got {writer!r}")
    if "time" not in ds.dims:
        raise ValueError("the dataset to write has no time dimension")
    streamed = [v for v in ds.data_vars if "time" in ds[v].dims]
    static = [v for v in ds.data_vars if "time" not in ds[v].dims]
    if not streamed:
        raise ValueError("nothing to write: no variable depends on time")
    plan = ds.encoding.get(_FLUX_PLAN_KEY)
    if any(_is_lazy(ds[v]) for v in streamed):
        ds = ds.unify_chunks()
    arrays = {v: ds[v].transpose("time", *[d for d in ds[v].dims if d != "time"]) for v in streamed}
    plan = _direct_plan(plan, arrays) if scheduler is None else None
    first = arrays[streamed[0]]
    space = int(np.prod([first.sizes[d] for d in first.dims if d != "time"])) or 1
    blocks = _time_blocks(first, time_chunk or max(1, DEFAULT_BLOCK_POINTS // space))
    nt = ds.sizes["time"]
    chunk_t = int(time_chunk or (max(b1 - b0 for b0, b1 in blocks) if blocks else 1))
    chunk_t = max(1, min(chunk_t, nt))
    max_block = max((b1 - b0 for b0, b1 in blocks), default=1)

    # ---- the file's description (small values computed now, before any lock is taken)
    def out_dtype(da):
        return np.dtype(float_dtype) if np.dtype(da.dtype).kind == "f" else np.dtype(da.dtype)

    coords = []
    for c in ds.coords:
        vals = np.asarray(ds[c].values)
        if vals.dtype.kind in "OUSMm":
            continue
        attrs = {k: _attr_value(a) for k, a in ds[c].attrs.items() if a is not None}
        coords.append((c, tuple(ds[c].dims), vals, attrs))
    aux = [c for c, dims, _, _ in coords if c not in ds.dims]
    variables, layout = [], []
    for name in streamed + static:
        var = arrays.get(name, ds[name])
        dt = out_dtype(var)
        fill = dt.type(np.nan) if dt.kind == "f" else False
        kwargs: dict[str, Any] = {}
        cache = 0
        if name in arrays:
            if compression is not None:
                kwargs = dict(compression=compression, complevel=int(complevel), shuffle=True)
            kwargs["chunksizes"] = [chunk_t if d == "time" else max(1, ds.sizes[d]) for d in var.dims]
            # room for one chunk (full chunks are written whole; a partial one waits for its rest)
            cache = int(np.prod(kwargs["chunksizes"])) * dt.itemsize + (1 << 20)
            layout.append((name, (max_block, *var.shape[1:]), dt.str))
        attrs = {k: _attr_value(a) for k, a in var.attrs.items() if a is not None and k != "_FillValue"}
        mine = [c for c in aux if set(ds[c].dims) <= set(var.dims)]
        if mine:
            attrs["coordinates"] = " ".join(mine)
        variables.append((name, dt.str, tuple(var.dims), fill, kwargs, attrs, cache))
    tmp = temporary_name(path)
    spec = {
        "path": str(tmp),
        "dims": {d: int(n) for d, n in ds.sizes.items()},
        "coords": coords,
        "variables": variables,
        "global_attrs": {k: _attr_value(a) for k, a in ds.attrs.items() if a is not None},
        "static": {v: np.asarray(ds[v].values).astype(out_dtype(ds[v])) for v in static},
    }
    total_bytes = sum(int(np.prod(shape[1:])) * nt * np.dtype(dt).itemsize for _, shape, dt in layout)
    use_process = writer == "process" or (writer == "auto" and total_bytes >= _PROCESS_WRITER_MIN_BYTES)

    counts: dict[str, int] = {}
    reader = ""
    waited = writing = 0.0
    trim = _malloc_trim()
    sink = None
    bar = tqdm(total=nt, unit="step", desc=f"flux -> {path.name}", disable=not progress, leave=False)
    try:
        if use_process:
            try:
                sink = _ProcessWriter(spec, layout)
            except (OSError, TypeError) as exc:  # no shared memory, no source to run, child failed to start
                if writer == "process":
                    raise
                warnings.warn(f"writer process unavailable ({exc}); writing in this process", stacklevel=2)
                with contextlib.suppress(FileNotFoundError):
                    os.remove(tmp)
                use_process = False
        if not use_process:
            sink = _ThreadWriter(spec)
        with scheduler_context(scheduler) as sched:
            t_wait = _time.perf_counter()
            if plan is not None and sched is None:
                reader, source = "direct", _iter_blocks_direct(plan, blocks, streamed)
            else:
                reader = "dask" if any(_is_lazy(a) for a in arrays.values()) else "memory"
                source = _iter_blocks(arrays, blocks, sched)
            with contextlib.closing(source):  # on error: stop the prefetching and close the inputs at once
                for (t0, t1), block in source:
                    t_got = _time.perf_counter()
                    waited += t_got - t_wait
                    if "invalid_flag" in block:
                        _add_counts(counts, flag_counts(block["invalid_flag"]))
                    bar.update(sink.write(t0, t1, block))
                    del block
                    trim()
                    t_wait = _time.perf_counter()
                    writing += t_wait - t_got
        final = {}
        if "invalid_flag" in arrays and counts:
            final["invalid_flag"] = {f"count_{_FLAG_MEANINGS[k]}": np.int64(counts[k]) for k in FLAG_BITS}
            final["invalid_flag"]["count_invalid_points"] = np.int64(counts["invalid"])
        t_fin = _time.perf_counter()
        bar.update(sink.finish(final))
        writing += _time.perf_counter() - t_fin
        sink = None
        os.replace(tmp, path)
    except BaseException:
        if sink is not None:
            sink.abort()
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise
    finally:
        bar.close()
    summary = FluxWriteSummary(
        path=path, counts=counts, blocks=len(blocks), seconds=_time.perf_counter() - t_start,
        compute_wait_seconds=waited, write_seconds=writing, writer="process" if use_process else "thread",
        reader=reader,
    )  # fmt: skip
    if warn and counts:
        warn_invalid(counts, where=f"write_flux({path.name})", stacklevel=2)
    return summary


def _direct_plan(plan: Mapping[str, Any] | None, arrays: Mapping[str, xr.DataArray]) -> dict | None:
    """The recipe of :func:`compute_flux` if every variable to write is still the array it describes, else None.

    The dask name of an array is a hash of its whole graph: any selection, arithmetic or rechunking done after
    :func:`compute_flux` changes it, and the general (dask) path is then taken.
    """
    if not plan:
        return None
    names = plan.get("names", {})
    for v, a in arrays.items():
        if v not in FLUX_VARIABLES or names.get(v) is None or getattr(a.data, "name", None) != names[v]:
            return None
    return dict(plan)


def _direct_block(plan: Mapping[str, Any], raw: Mapping[str, np.ndarray], names: Sequence[str]) -> dict:
    """The flux variables of one block from the raw file values: the same operations, in the same order, as
    the dask graph of :func:`open_gcm` + :func:`compute_flux` (1/L, :func:`flux_block`; the unit factors are
    applied by the reader)."""
    vals = dict(raw)
    stab = plan["stability"]
    if stab == "L":
        L = vals["L"]
        vals["inv_L"] = 1.0 / np.where(L != 0, L, np.nan)
    elif stab == "b_star":
        vals["inv_L"] = _inv_l_from_b_star(vals["b_star"], vals["u_star"], kappa=float(plan["kappa"]))
    inp = {role: vals[canon] for role, canon in plan["inputs"].items()}
    sc = plan["scalars"]
    eta, q, qe, qn, flag = flux_block(
        inp["u_star"], inp.get("inv_L", 0.0), inp.get("z_i"), inp["east"], inp["north"],
        sc["u_star_it"], sc["u_star_ft"], sc["C"], **plan["params"],
    )  # fmt: skip
    out = {"eta_q": eta, "mass_flux": q, "mass_flux_east": qe, "mass_flux_north": qn, "invalid_flag": flag,
           "u_star": inp["u_star"]}  # fmt: skip
    return {n: out[n] for n in names}


def _iter_blocks_direct(plan: Mapping[str, Any], blocks, names: Sequence[str], depth: int = 2):
    """Yield ((t0, t1), {name: numpy block}) reading the input files directly with netCDF4.

    A background thread reads the next ``depth`` blocks (netCDF4 releases the GIL in the HDF5 calls, under the
    netCDF/HDF5 lock) while this thread converts units and runs the kernel on the current one.
    """
    from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415

    import netCDF4  # noqa: PLC0415

    lock = _netcdf_lock()
    segments = plan["segments"]
    need = set(plan["inputs"].values())
    if plan["stability"] in ("L", "b_star"):
        need = (need - {"inv_L"}) | {plan["stability"], "u_star"}
    need = sorted(need)
    files: list = []
    starts = np.cumsum([0] + [n for _, n, _ in segments])

    def read(t0: int, t1: int) -> dict[str, np.ndarray]:
        parts: dict[str, list[np.ndarray]] = {c: [] for c in need}
        with lock:
            for k, (nc, (_, _, rec)) in enumerate(zip(files, segments)):
                a, b = max(t0, int(starts[k])), min(t1, int(starts[k + 1]))
                if a >= b:
                    continue
                for c in need:
                    fname, factor = rec[c]
                    arr = np.asarray(nc.variables[fname][a - starts[k] : b - starts[k]])
                    parts[c].append(arr * factor if factor != 1.0 else arr)  # as to_canonical does
        return {c: p[0] if len(p) == 1 else np.concatenate(p) for c, p in parts.items()}

    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="titanflux-read")
    pending: deque = deque()
    try:
        with lock:
            old = netCDF4.get_chunk_cache()
            netCDF4.set_chunk_cache(_INPUT_CHUNK_CACHE, old[1], old[2])
            try:
                for path, _, _ in segments:
                    nc = netCDF4.Dataset(path, "r")
                    files.append(nc)
                    nc.set_auto_maskandscale(False)
            finally:
                netCDF4.set_chunk_cache(*old)
        it = iter(blocks)
        for b in it:
            pending.append((b, pool.submit(read, *b)))
            if len(pending) >= depth:
                break
        while pending:
            b, fut = pending.popleft()
            nxt = next(it, None)
            if nxt is not None:
                pending.append((nxt, pool.submit(read, *nxt)))
            yield b, _direct_block(plan, fut.result(), names)
    finally:
        for _, fut in pending:
            fut.cancel()
        pool.shutdown(wait=True)
        with lock:
            for nc in files:
                with contextlib.suppress(Exception):
                    nc.close()


def _iter_blocks(arrays: Mapping[str, xr.DataArray], blocks, sched):
    """Yield ((t0, t1), {name: numpy block}) in time order, computing the next block while one is written."""
    names = list(arrays)
    lazy = [n for n in names if _is_lazy(arrays[n])]

    def pieces(t0, t1):
        return [arrays[n].data[t0:t1] for n in lazy]

    def assemble(t0, t1, computed):
        out = {}
        it = iter(computed)
        for n in names:
            out[n] = np.asarray(next(it)) if n in lazy else np.asarray(arrays[n].values[t0:t1])
        return out

    if not lazy:
        for t0, t1 in blocks:
            yield (t0, t1), assemble(t0, t1, [])
        return
    if _is_client(sched):
        depth = 2
        pending: deque = deque()
        it = iter(blocks)
        for _ in range(depth):
            b = next(it, None)
            if b is None:
                break
            pending.append((b, sched.compute(pieces(*b))))
        while pending:
            b, futs = pending.popleft()
            nxt = next(it, None)
            if nxt is not None:
                pending.append((nxt, sched.compute(pieces(*nxt))))
            result = sched.gather(futs)
            yield b, assemble(*b, result)
        return
    from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415

    import dask  # noqa: PLC0415

    def run(b):
        return dask.compute(*pieces(*b), scheduler=sched)

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="titanflux-prefetch") as pool:
        fut = None
        for i, b in enumerate(blocks):
            if fut is None:
                fut = pool.submit(run, b)
            result = fut.result()
            fut = pool.submit(run, blocks[i + 1]) if i + 1 < len(blocks) else None
            try:
                yield b, assemble(*b, result)
            except GeneratorExit:
                if fut is not None:
                    fut.cancel()
                raise
