"""Checkpoint and restore of the GCM plugin: one netCDF4 file, written atomically, read back bit for bit.

A checkpoint holds everything :class:`~titanflux.plugin.component.FluxComponent` needs to go on as if never
stopped: the grid, the preset, the resolved thresholds (so a restart does not depend on the table files of the
day), the options, the clock and step count, the per-year bookkeeping, the accumulators (float64, exact) and
the memory order they are kept in, and the flag counts. A run interrupted and restored from it gives
bit-identical accumulations to an uninterrupted one (``tests/plugin``). The file is written under a temporary
name and renamed when complete (:func:`titanflux.core.atomic.atomic_output`), so a crash during a checkpoint
leaves the previous one intact.

Layout (docs/conventions.md, "Plugin"): dims ``year``, ``field`` (N_ACC + n_sectors), ``lat``, ``lon``;
variables ``accumulators(year, field, lat, lon)``, ``year``, ``year_duration``, ``year_lower``,
``year_upper``, ``sample_count``, ``lat``, ``lon``, ``u_star_it``, ``u_star_ft``, ``C`` (lat, lon); the rest
as global attributes (``titanflux_checkpoint`` = the format version). Only this module imports netCDF4.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from titanflux import __version__
from titanflux.core.atomic import atomic_output
from titanflux.environment import PRESETS, Environment
from titanflux.plugin.thresholds import GridThresholds

__all__ = ["CHECKPOINT_FORMAT", "write_checkpoint", "read_checkpoint"]

#: Version of the checkpoint layout (a file of another version is refused).
CHECKPOINT_FORMAT = 1
_SCALAR_FLAG = "scalar"


def _env_to_json(env: Environment) -> str:
    return json.dumps({"class": type(env).__name__, "fields": dataclasses.asdict(env)})


def _env_from_json(text: str) -> Environment:
    data = json.loads(text)
    classes = {cls.__name__: cls for cls in PRESETS.values()}
    return classes.get(data["class"], Environment)(**data["fields"])


def write_checkpoint(comp, path: str | os.PathLike) -> Path:
    """Write the state of ``comp`` to ``path`` atomically (module docstring for the layout)."""
    import netCDF4  # noqa: PLC0415 - only checkpoints need it

    path = Path(path)
    years, acc = comp.accumulators()
    rec = comp.year_records()
    th: GridThresholds = comp.thresholds
    nlat, nlon = comp.shape
    with atomic_output(path) as tmp:
        with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
            nc.createDimension("year", len(years))
            nc.createDimension("field", acc.shape[0])
            nc.createDimension("lat", nlat)
            nc.createDimension("lon", nlon)
            var = nc.createVariable("accumulators", "f8", ("year", "field", "lat", "lon"), zlib=True, complevel=1)
            var[:] = np.moveaxis(acc, 0, 1)
            for name, dims, dtype, data in (
                ("year", ("year",), "i8", rec["years"]),
                ("year_duration", ("year",), "f8", rec["duration"]),
                ("year_lower", ("year",), "f8", rec["lower"]),
                ("year_upper", ("year",), "f8", rec["upper"]),
                ("sample_count", ("year",), "i8", rec["sample_count"]),
                ("lat", ("lat",), "f8", comp.lat),
                ("lon", ("lon",), "f8", comp.lon),
            ):
                nc.createVariable(name, dtype, dims)[:] = data
            scalars = {}
            for name in ("u_star_it", "u_star_ft", "C"):
                v = getattr(th, name)
                nc.createVariable(name, "f8", ("lat", "lon"))[:] = th.field(name, comp.shape)
                scalars[name] = isinstance(v, float)
            nc.setncatts({
                "titanflux_checkpoint": np.int32(CHECKPOINT_FORMAT),
                "titanflux_version": __version__,
                "title": "titanflux GCM plugin checkpoint (FluxComponent)",
                "time": np.float64(comp.time),
                "n_steps": np.int64(comp.n_steps),
                "n_sectors": np.int32(comp.n_sectors),
                "convention": comp.convention,
                "year_length": np.float64(comp.year_length),
                "time_units": comp.time_units,
                "plausibility": np.int8(comp.plausibility),
                "threads": np.int32(0 if comp.threads is None else comp.threads),
                "layout": comp._layout or "",
                "environment": _env_to_json(comp.env),
                "thresholds_scalar": json.dumps(scalars),
                "thresholds_source": th.source,
                "thresholds_provisional": np.int8(th.provisional),
                "thresholds_label": th.label,
                "flag_counts": json.dumps(comp.flag_counts),
                "flags_warned": np.int8(comp._warned),
            })  # fmt: skip
    return path


def read_checkpoint(cls, path: str | os.PathLike):
    """A new ``cls`` (FluxComponent) in the state saved in ``path``."""
    import netCDF4  # noqa: PLC0415

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint file {str(path)!r} does not exist")
    try:
        nc = netCDF4.Dataset(path, "r")
    except OSError as exc:
        raise ValueError(f"checkpoint {str(path)!r} is not a readable netCDF file ({exc})") from None
    with nc:
        nc.set_auto_mask(False)
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
        fmt = attrs.get("titanflux_checkpoint")
        if fmt is None:
            raise ValueError(f"{str(path)!r} is not a titanflux plugin checkpoint (no titanflux_checkpoint attribute)")
        if int(fmt) != CHECKPOINT_FORMAT:
            raise ValueError(f"checkpoint {str(path)!r} has format {int(fmt)}; this titanflux reads {CHECKPOINT_FORMAT}")
        data = {name: np.array(nc[name][:]) for name in nc.variables}
    scalars = json.loads(attrs["thresholds_scalar"])
    values = {k: float(data[k].reshape(-1)[0]) if scalars[k] else data[k] for k in ("u_star_it", "u_star_ft", "C")}
    th = GridThresholds(**values, source=str(attrs["thresholds_source"]),
                        provisional=bool(attrs["thresholds_provisional"]), label=str(attrs["thresholds_label"]))  # fmt: skip
    comp = cls.__new__(cls)
    comp._setup(data["lat"], data["lon"], _env_from_json(attrs["environment"]), th, int(attrs["n_sectors"]),
                str(attrs["convention"]), float(attrs["time"]), float(attrs["year_length"]), str(attrs["time_units"]),
                bool(attrs["plausibility"]))  # fmt: skip
    comp.threads = int(attrs["threads"]) or None
    comp.n_steps = int(attrs["n_steps"])
    comp._flag_totals = {k: int(v) for k, v in json.loads(attrs["flag_counts"]).items()}
    comp._warned = bool(attrs["flags_warned"])
    layout = str(attrs["layout"])
    if layout not in ("", "C", "F"):
        raise ValueError(f"checkpoint {str(path)!r} has memory layout {layout!r}; expected 'C', 'F' or '' (no step yet)")
    if layout:
        comp._set_layout(layout)
    years = data["year"].astype(np.int64)
    comp._years = [int(y) for y in years]
    comp._rows = {y: i for i, y in enumerate(comp._years)}
    comp._duration = [float(v) for v in data["year_duration"]]
    comp._lower = [float(v) for v in data["year_lower"]]
    comp._upper = [float(v) for v in data["year_upper"]]
    comp._count = [int(v) for v in data["sample_count"]]
    acc = data["accumulators"]  # (year, field, lat, lon)
    if layout == "F":
        acc = acc.transpose(0, 1, 3, 2)
    comp._acc = np.ascontiguousarray(acc, dtype=np.float64).reshape(len(years), acc.shape[1], -1)
    return comp
