#!/usr/bin/env python
"""How the threshold table moves the yearly numbers: the same GCM input through two tables, side by side.

Runs ``compute_flux`` + ``climatology`` on one GCM file (by default the demo's synthetic Titan year, made if
missing) with each table and prints, for the equatorial band (30S-30N) and the anti-Saturnian point (0N,
180E): the thresholds at the preset's grain size, the drift potential DP, the resultant drift potential RDP,
its direction RDD, RDP/DP, and the fractions of time below u*it, between the thresholds and above u*ft. The
closing note of the saltation issue quotes its output (the default changed from ``titan_paper`` to
``titan_simulated``).

Usage::

    python scripts/compare_threshold_tables.py                       # titan_paper vs the preset's default
    python scripts/compare_threshold_tables.py --input tam.nc --tables titan_paper titan_shao_lu
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from titanflux.climatology import climatology, open_flux, point_statistics
from titanflux.climatology.statistics import band_statistics
from titanflux.environment import Titan
from titanflux.fields import compute_flux, open_gcm, write_flux
from titanflux.synthetic import write_tam_like
from titanflux.tables import load_threshold_table

ROWS = (("drift_potential", "DP"), ("resultant_drift_potential", "RDP"), ("resultant_drift_direction", "RDD"),
        ("fraction_below_impact_threshold", "below u*it"), ("fraction_between_thresholds", "between"),
        ("fraction_above_fluid_threshold", "above u*ft"))


def _numbers(clim) -> dict:
    out = {}
    for label, st in (("band", band_statistics(clim, (-30.0, 30.0))), ("antisat", point_statistics(clim, 0.0, 180.0))):
        for var, short in ROWS:
            if var in st:
                out[(label, short)] = float(np.asarray(st[var].values).ravel()[0])
        if "resultant_drift_potential" in st and "drift_potential" in st:
            out[(label, "RDP/DP")] = out[(label, "RDP")] / out[(label, "DP")]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--input", help="GCM netCDF file (default: a synthetic daily Titan year, seed 0)")
    p.add_argument("--tables", nargs=2, default=("titan_paper", Titan().threshold_table), metavar="TABLE")
    args = p.parse_args(argv)
    env = Titan()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = Path(args.input) if args.input else tmp / "tam_like_year.nc"
        if not args.input:
            write_tam_like(src, interval_s=86400.0, n_years=1.0, seed=0, progress=False)
        results = {}
        for k, name in enumerate(args.tables):  # a name or a path
            table = load_threshold_table(name)
            v = table.lookup(env.d_mean, beta=env.beta_splash) if table.beta is not None else table.lookup(env.d_mean)
            ds = open_gcm(src)
            write_flux(compute_flux(ds, thresholds=table, env=env), tmp / f"flux_{k}.nc", progress=False)
            ds.close()
            with open_flux(tmp / f"flux_{k}.nc") as fx:
                clim = climatology(fx, dunes=False).load()
            results[name] = (v, _numbers(clim))
    a, b = args.tables
    print(f"thresholds at d = {env.d_mean * 1e6:.0f} um, beta = {env.beta_splash * 1e3:.0f} mN/m:")
    for name in args.tables:
        v = results[name][0]
        print(f"  {name:18s} u*it = {v.u_star_it:.4f}  u*ft = {v.u_star_ft:.4f} m/s  C = {v.C:.2f}")
    print(f"\n{'':28s}{a:>16s}{b:>16s}{'ratio':>10s}")
    for key in results[a][1]:
        x, y = results[a][1][key], results[b][1].get(key, np.nan)
        ratio = y / x if x and key[1] != "RDD" else np.nan
        print(f"  {key[0]:8s} {key[1]:18s}{x:16.4g}{y:16.4g}{ratio:10.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
