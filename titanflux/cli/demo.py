"""``titanflux demo``: the main job on the embedded defaults, end to end.

Synthetic TAM-like Titan year -> eta_q and vector mass flux -> Titan-year climatology -> drift roses, a Titan map
and the u* histograms of Figure S5. Each step is the same code path as its own sub-command (``synth``,
``flux``, ``climatology``, ``plot``), run in order. Every output is written under a temporary name and renamed
when complete, so an interrupted demo resumes where it stopped: a step whose output already exists is skipped
(``--force`` redoes everything).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

_DESCRIPTION = """\
Run the whole titanflux pipeline on the embedded defaults: a seeded synthetic TAM-like Titan year on the
64 x 32 TAM grid (titanflux synth), the intermittent saltation flux of Comola et al. (2022) with the
supplement's Titan thresholds u*it = 0.03 m/s and u*ft = 0.12 m/s (titanflux flux), the Titan-year
climatology with 16-sector drift totals and drift potentials (titanflux climatology), and the figures:
drift roses, a Titan map of the yearly transport (Figure S7 style) and the u* histograms of Figure S5
(titanflux plot). Outputs go to OUTDIR; a step whose output exists is skipped, so an interrupted demo
resumes."""

_EPILOG = """\
outputs (in OUTDIR):
  tam_like_year.nc        synthetic GCM fields (u_star, b_star, z_pbl, u_ref, v_ref)
  flux.nc                 eta_q, mass_flux, mass_flux_east/north, u_star, invalid_flag
  climatology.nc          yearly transport, sector totals, DP/RDP/RDD, transport statistics
  rose_equatorial.png     drift rose of the equatorial band 30S-30N
  rose_antisaturnian.png  drift rose at the anti-Saturnian point (0 N, 180 E)
  roses.png               grid of drift roses
  map_yearly_flux.png     Titan map of the yearly flux (Figure S7 style)
  figure_s5.png           u* histograms with the thresholds (Figure S5)

example:
  titanflux demo -o titanflux_demo --interval 1h     hourly output (slower, ~5 GB of input)"""


def register(subparsers) -> None:
    """Add the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo",
        help="main job on the embedded defaults: synthetic Titan year -> fluxes -> netCDF, roses, map",
        description=_DESCRIPTION,
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--outdir", default="titanflux_demo", metavar="OUTDIR",
                   help="output folder (default ./titanflux_demo)")  # fmt: skip
    p.add_argument("--interval", default="1d", metavar="INTERVAL",
                   help="output interval of the synthetic year: 10min, 1h, 1d, titan-day or seconds (default 1d)")
    p.add_argument("--years", type=float, default=1.0, help="Titan years to simulate (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the synthetic fields (default 0)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask scheduler for the flux step: 'local[:N]' or a distributed address")
    p.add_argument("--force", action="store_true", help="redo every step even if its output exists")
    p.add_argument("--pdf", action="store_true", help="also write PDF versions of the figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def _steps(args: argparse.Namespace, out: Path) -> list[tuple[str, Path, list[str]]]:
    """The pipeline as (label, output, argv of the sub-command) in execution order."""
    gcm, flux, clim = out / "tam_like_year.nc", out / "flux.nc", out / "climatology.nc"
    quiet = ["--quiet"] if args.quiet else []
    pdf = ["--pdf"] if args.pdf else []
    synth = ["synth", "-o", str(gcm), "--interval", args.interval, "--years", str(args.years),
             "--seed", str(args.seed), *quiet]  # fmt: skip
    flux_argv = ["flux", str(gcm), "-o", str(flux), *(["--scheduler", args.scheduler] if args.scheduler else [])]
    flux_argv += quiet
    clim_argv = ["climatology", str(flux), "-o", str(clim), "--point", "0", "180", *([] if args.quiet else ["--progress"])]
    return [
        ("synthetic TAM-like Titan year", gcm, synth),
        ("intermittent saltation flux", flux, flux_argv),
        ("Titan-year climatology", clim, clim_argv),
        ("drift rose, equatorial band", out / "rose_equatorial.png",
         ["plot", "rose", str(clim), "-o", str(out / "rose_equatorial.png"), *pdf]),
        ("drift rose, anti-Saturnian point", out / "rose_antisaturnian.png",
         ["plot", "rose", str(clim), "--point", "0", "180", "-o", str(out / "rose_antisaturnian.png"), *pdf]),
        ("grid of drift roses", out / "roses.png", ["plot", "roses", str(clim), "-o", str(out / "roses.png"), *pdf]),
        ("Titan map of the yearly flux", out / "map_yearly_flux.png",
         ["plot", "map", str(clim), "-o", str(out / "map_yearly_flux.png"), "--rose-at", "0", "180", *pdf]),
        ("u* histograms (Figure S5)", out / "figure_s5.png",
         ["plot", "ustar-hist", str(flux), "-o", str(out / "figure_s5.png"), *pdf]),
    ]  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Run ``titanflux demo``."""
    from titanflux.cli import main  # noqa: PLC0415 - the sub-commands, exactly as a user runs them

    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    steps = _steps(args, out)
    t_start = time.perf_counter()
    for k, (label, target, argv) in enumerate(steps, 1):
        head = f"[{k}/{len(steps)}] {label}"
        if target.exists() and not args.force:
            print(f"{head}: {target} exists, skipped (use --force to redo)")
            continue
        print(f"{head}: titanflux {' '.join(argv)}", flush=True)
        t0 = time.perf_counter()
        status = main(argv)
        if status:
            print(f"{head}: failed with exit code {status}")
            return status
        print(f"{head}: done in {time.perf_counter() - t0:.1f} s -> {target}")
    print(f"demo finished in {time.perf_counter() - t_start:.1f} s; outputs in {out}/")
    return 0
