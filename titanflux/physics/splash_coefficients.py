"""Named sets of the splash coefficients mu, a, b of eq. (S3): the provisional placeholders and DEM fits.

A fitted set lives in a shipped csv, ``titanflux/data/splash_coefficients_<planet>.csv``, written by
``titanflux dem fit`` (:func:`titanflux.dem.write_splash_coefficients`): ``#`` header lines ``key: value``
(``name``, ``provisional``, ``source``, ``reproduce``, ``command``, ...) then the columns
``name, value, standard_error, unit, description`` with one row each for mu, a and b. This module reads it
with the standard library only (physics imports no I/O stacks) and keeps the registry
:data:`COEFFICIENT_FILES` (set name -> shipped file). :class:`titanflux.physics.splash.SplashCoefficients`
and its registry ``SPLASH_COEFFICIENT_SETS`` are built from these values; docs/physics.md, "DEM of granular
splash (S2)", describes the fit.
"""

from __future__ import annotations

import csv
import math
from importlib import resources
from pathlib import Path
from types import MappingProxyType

__all__ = ["PROVISIONAL", "COEFFICIENT_FILES", "DEFAULT_SET", "read_coefficient_file", "coefficient_values"]

#: The placeholders used until the DEM fit (physics.md 1.2 and 10.3) -- provisional.
PROVISIONAL = MappingProxyType({
    "name": "provisional",
    "mu": 0.13,
    "a": 0.020,
    "b": 1.0,
    "mu_se": math.nan,
    "a_se": math.nan,
    "b_se": math.nan,
    "provisional": True,
    "source": (
        "provisional placeholders (physics.md 1.2 and 10.3): mu = 0.13 from COMSALT's (1 - alpha_R)/2.5, "
        "a = 0.020 COMSALT a_splash, b = 1 from the S1 energy argument; to be replaced by a fit to the "
        "project's DEM splash runs (docs/physics.md section 12)"
    ),
})

#: Shipped coefficient files (set name -> file in titanflux/data). "dem_titan" is the fit to the DEM campaign on
#: the supplement's full-size beds (docs/physics.md 12.5); a file says whether its set is provisional.
COEFFICIENT_FILES = MappingProxyType({"dem_titan": "splash_coefficients_titan.csv"})

#: The set SplashCoefficients() uses by default: the DEM fit "dem_titan" (issue 10; docs/physics.md section 12).
#: The threshold tables were made with it (titanflux/data/thresholds_*_simulated.csv, whose source names it).
#: "provisional" (the placeholders) stays selectable.
DEFAULT_SET = "dem_titan"


def read_coefficient_file(path: str | Path | None = None, *, shipped: str | None = None) -> dict:
    """Read a splash-coefficient csv.

    Parameters
    ----------
    path : str or Path, optional
        A file written by ``titanflux dem fit``.
    shipped : str, optional
        Instead of ``path``: the name of a shipped set (key of :data:`COEFFICIENT_FILES`).

    Returns
    -------
    dict
        ``mu, a, b`` and ``mu_se, a_se, b_se`` (floats), ``name`` (str), ``provisional`` (bool),
        ``source`` (str: the file's source, reproduce command and origin), and every other header key.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If a row or a number is missing or malformed.
    """
    if shipped is not None:
        if shipped not in COEFFICIENT_FILES:
            raise ValueError(f"shipped coefficient set must be one of {sorted(COEFFICIENT_FILES)}, got {shipped!r}")
        fname = COEFFICIENT_FILES[shipped]
        text = resources.files("titanflux").joinpath("data", fname).read_text(encoding="utf-8")
        origin = f"titanflux/data/{fname}"
    elif path is not None:
        text = Path(path).read_text(encoding="utf-8")
        origin = str(path)
    else:
        raise ValueError("read_coefficient_file needs a path or a shipped set name")
    meta: dict = {}
    body = []
    for line in text.splitlines():
        if line.startswith("#"):
            key, sep, value = line.lstrip("# ").partition(":")
            if sep:
                meta.setdefault(key.strip(), value.strip())
        elif line.strip():
            body.append(line)
    rows = {r["name"].strip(): r for r in csv.DictReader(body)}
    out: dict = dict(meta)
    for key in ("mu", "a", "b"):
        if key not in rows:
            raise ValueError(f"{origin}: no row for coefficient {key!r}")
        try:
            out[key] = float(rows[key]["value"])
            out[f"{key}_se"] = float(rows[key]["standard_error"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{origin}: coefficient {key!r} has a missing or non-numeric value") from exc
        if not math.isfinite(out[key]):
            raise ValueError(f"{origin}: coefficient {key!r} is not finite")
    out["name"] = meta.get("name", Path(origin).stem)
    out["provisional"] = meta.get("provisional", "true").strip().lower() in ("true", "1", "yes")
    out["source"] = f"{origin}: {meta.get('source', '')} Reproduce: {meta.get('reproduce', '?')}"
    return out


def coefficient_values(name: str) -> dict:
    """Values of a named set: ``"provisional"`` or a shipped fit (:data:`COEFFICIENT_FILES`)."""
    if name == "provisional":
        return dict(PROVISIONAL)
    if name in COEFFICIENT_FILES:
        return read_coefficient_file(shipped=name)
    raise ValueError(f"splash coefficient set must be one of {sorted(['provisional', *COEFFICIENT_FILES])}, got {name!r}")
