#!/usr/bin/env python
"""Redraw Figure S4 of the supplement: impact threshold u*it against grain diameter, Earth and Titan.

Simulated with :func:`titanflux.saltation.impact_threshold` (comola2022 splash): Earth loose quartz sand and
Titan organic grains (rho_p = 910 kg/m3, beta = 20 mN/m), each with the S4 smooth-to-rough profile ("with
viscous sublayer", circles) and the rough profile z0 = d/30 ("without", triangles), against the wind-tunnel
markers of ``titanflux/data/earth_impact_threshold_windtunnel.csv`` (Bagnold 1937; Chepil 1945, aggregates at
their quartz-equivalent diameter; Iversen & Rasmussen 1994; Li & McKenna Neuman 2012) and Bagnold's A = 0.082.

Prints the error figures: the relative difference of the S4 curve (interpolated in log-log) at each marker,
the target (within 10 %) applying to Bagnold's 0.24-1 mm points, Iversen & Rasmussen and Li & McKenna
Neuman; Chepil's aggregates (+-15 % about any smooth curve) and Bagnold's 0.08 mm point are shown, not
targeted; and the Titan u*it at the preset size against the supplement's 0.03 m/s.

Usage::

    python scripts/figure_s4.py -o figures            # figures/figure_s4.png (about 10-20 min of CPU)
    python scripts/figure_s4.py -o figures --quick    # fewer sizes and slots
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from titanflux.core.atomic import atomic_output  # noqa: E402
from titanflux.environment import Earth, Titan  # noqa: E402
from titanflux.saltation import SaltationSettings, impact_threshold  # noqa: E402
from titanflux.tables import earth_impact_threshold_measurements  # noqa: E402

EARTH_D_UM = (60, 80, 120, 170, 240, 320, 475, 650, 1000, 1500)
TITAN_D_UM = (70, 100, 150, 250, 400, 700, 1000, 2000)
TARGET = 0.10


def curve(env, d_um, profile, settings, seed):
    out = []
    for k, d in enumerate(d_um):
        r = impact_threshold(env, d=d * 1e-6, profile=profile, settings=settings, seed=seed + k, rel_tol=0.01)
        flag = " (suspension-dominated)" if r.suspension_dominated else ""
        print(f"   {env.name} {profile:5s} d = {d:6.0f} um: u*it = {r.u_star_it:.4f} +- {r.stderr:.4f} m/s"
              f"{'' if r.converged else ' (not converged)'}{flag}", flush=True)
        out.append((d * 1e-6, r.u_star_it, r.stderr, r.suspension_dominated))
    return np.array(out)


def at(c, d):
    return float(np.exp(np.interp(np.log(d), np.log(c[:, 0]), np.log(c[:, 1]))))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output", default=".", help="output folder")
    parser.add_argument("--quick", action="store_true", help="fewer sizes and slots")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    s = SaltationSettings()
    earth_d, titan_d = EARTH_D_UM, TITAN_D_UM
    if args.quick:
        s = dataclasses.replace(s, threshold_slots=512)
        earth_d, titan_d = (80, 240, 475, 1000), (100, 250, 700)
    earth, titan = Earth(), Titan().with_(rho_p=910.0, beta_splash=0.020)
    t0 = time.time()
    curves = {}
    for env, ds in ((earth, earth_d), (titan, titan_d)):
        for profile in ("s4", "rough"):
            curves[(env.name, profile)] = curve(env, ds, profile, s, args.seed)
    m = earth_impact_threshold_measurements()
    c = curves[("earth", "s4")]
    print("   Earth markers (S4 curve interpolated in log-log):")
    errs = []
    for src, d, dq, u in zip(m["source"], m["d"], m["d_quartz_equiv"], m["u_star_it"]):
        target = (src == "Bagnold1937" and 0.2e-3 <= d <= 1.01e-3) or src in ("IversenRasmussen1994", "LiMcKennaNeuman2012")
        dd = dq if src == "Chepil1945" else d
        if not (c[0, 0] <= dd <= c[-1, 0]):
            continue
        e = at(c, dd) / u - 1
        if target:
            errs.append(abs(e))
        print(f"     {src:22s} d = {dd * 1e3:6.3f} mm  measured {u:.3f}  simulated {at(c, dd):.3f}  {e:+6.1%}"
              f"{'  (target)' if target else ''}")
    print(f"   target points: largest |error| {max(errs):.1%}, mean {np.mean(errs):.1%} "
          f"({'within' if max(errs) <= TARGET else 'OUTSIDE'} the {TARGET:.0%} target)")
    ct = curves[("titan", "s4")]
    print(f"   Titan at the preset 250 um: u*it = {at(ct, 250e-6):.4f} m/s (supplement: ~0.03 m/s); "
          f"rough profile {at(curves[('titan', 'rough')], 250e-6):.4f} m/s")
    print(f"   Earth at 250 um: S4 {at(c, 250e-6):.4f}, rough {at(curves[('earth', 'rough')], 250e-6):.4f} m/s")

    fig, ax = plt.subplots(figsize=(9.0, 4.8))
    for (planet, profile), cc in curves.items():
        col = "tab:red" if planet == "earth" else "tab:blue"
        mk = "o" if profile == "s4" else "^"
        lab = f"{'Earth sand' if planet == 'earth' else 'Titan, 910 kg/m3, 20 mN/m'}, " + \
              ("with viscous sublayer (S4)" if profile == "s4" else "without (z0 = d/30)")
        ax.errorbar(cc[:, 0] * 1e3, cc[:, 1], yerr=cc[:, 2], color=col, marker=mk, ms=5, mfc="none" if mk == "^" else col,
                    lw=1, capsize=2, label=lab)
    labels = {"Bagnold1937": ("s", "Bagnold (1937)"), "Chepil1945": ("D", "Chepil (1945), quartz-equivalent d"),
              "IversenRasmussen1994": ("v", "Iversen & Rasmussen (1994)"),
              "LiMcKennaNeuman2012": ("P", "Li & McKenna Neuman (2012)")}
    for src, (mk, lab) in labels.items():
        sel = m["source"] == src
        dd = m["d_quartz_equiv"][sel] if src == "Chepil1945" else m["d"][sel]
        ax.plot(dd * 1e3, m["u_star_it"][sel], "k" + mk, ms=5, mfc="none" if src == "Chepil1945" else "k", ls="none",
                label=lab)
    dgrid = np.logspace(-2, math.log10(3), 50)
    ax.plot(dgrid, 0.082 * np.sqrt((2650 - 1.2) * 9.81 * dgrid * 1e-3 / 1.2), "k:", lw=1, label="Bagnold A = 0.082")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particle diameter d [mm]")
    ax.set_ylabel("impact threshold u*it [m/s]")
    coeffs = s.coeffs  # the splash coefficients the curves were simulated with (the package default)
    which = ("provisional splash coefficients" if coeffs.provisional
             else f"splash mu = {coeffs.mu:.3g}, a = {coeffs.a:.2g}, b = {coeffs.b:.3g}")
    ax.set_title(f"Figure S4 (titanflux saltation simulator, {which})", fontsize=9)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))  # outside: no marker hidden
    fig.tight_layout()
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / "figure_s4.png") as tmp:
        fig.savefig(tmp, dpi=150, format="png")
    print(f"wrote {out / 'figure_s4.png'} in {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
