"""Benchmark of the GCM plugin: FluxComponent.step on the 64 x 32 TAM grid, from Python and through Fortran.

Prints, measured side by side in one run (timings on a shared machine are noisy; the ratios are the figures):

* ``step`` from Python [us] (median of repeated blocks) and its ratio to the bare kernel on the same arrays
  (:func:`titanflux.physics.intermittency.flux_kernel_flagged`, and the block function
  :func:`titanflux.physics.flux_block.flux_block` it wraps), all single-threaded as the plugin runs;
* ``titanflux_step`` through the Fortran binding [us] (a Fortran program built against the CFFI-embedded
  library, timing the same number of steps with ``system_clock``), when gfortran and cffi are present;
* what the plugin adds to a host process: import time and resident memory of ``import titanflux.plugin`` and
  of the first step (JIT cache load), over a bare ``import numpy``;
* where the step's time goes, in ns per grid point: the staged kernel (:mod:`titanflux.physics.eta_stages`),
  the second pass (:func:`titanflux.physics.flux_block.finish_points`), the accumulation
  (:func:`titanflux.physics.accumulate.accumulate_step`), the whole compiled call
  (:func:`titanflux.physics.step_kernel.step_points`) and the Python around it;
* a second, realistic case, labelled as such: 24 hourly steps of the synthetic TAM-like Titan fields
  (:func:`titanflux.synthetic.tam_like_dataset`, most points below the impact threshold: the share is printed),
  float64, stability given as 1/L (from b*).

Timings are the median of repeated blocks; the breakdown uses the minimum (the least disturbed block), so its
parts need not add up to the medians exactly.

Targets (issue 11): step <= 50 us from Python, <= 100 us through Fortran.

    python scripts/bench_plugin.py [--steps 2000] [--no-fortran]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NLAT, NLON = 32, 64

_FORTRAN_BENCH = """
program bench
   use, intrinsic :: iso_c_binding, only: c_int, c_double, c_int64_t
   use titanflux_plugin
   implicit none
   integer, parameter :: nlon = 64, nlat = 32
   integer :: k, i, j, nsteps
   integer(c_int) :: status
   integer(c_int64_t) :: t0, t1, rate
   real(c_double) :: lon(nlon), lat(nlat)
   real(c_double), dimension(nlon, nlat) :: u, il, zi, uw, vw, eta, fe, fn
   character(len=32) :: arg
   call get_command_argument(1, arg)
   read (arg, *) nsteps
   do i = 1, nlon
      lon(i) = (i - 0.5d0) * 360d0 / nlon
   end do
   do j = 1, nlat
      lat(j) = -90d0 + (j - 0.5d0) * 180d0 / nlat
   end do
   do j = 1, nlat
      do i = 1, nlon
         u(i, j) = 0.02d0 + 0.12d0 * modulo(0.618034d0 * (i + nlon * j), 1d0)
         il(i, j) = -0.01d0 + 0.02d0 * modulo(0.414214d0 * (i + nlon * j), 1d0)
         zi(i, j) = 300d0 + 2500d0 * modulo(0.732051d0 * (i + nlon * j), 1d0)
         uw(i, j) = cos(0.1d0 * (i + j))
         vw(i, j) = sin(0.1d0 * (i + j))
      end do
   end do
   call titanflux_init(nlon, nlat, lon, lat, '', status)
   if (status /= 0) stop 1
   do k = 1, 50
      call titanflux_step(u, il, zi, uw, vw, 600d0, eta, fe, fn, status)
   end do
   call system_clock(t0, rate)
   do k = 1, nsteps
      call titanflux_step(u, il, zi, uw, vw, 600d0, eta, fe, fn, status)
   end do
   call system_clock(t1)
   if (status /= 0) stop 2
   print '(f12.3)', 1d6 * real(t1 - t0, c_double) / real(rate, c_double) / nsteps
end program bench
"""

_HOST = """
import json, sys, time
def rss():  # resident memory now [KiB]
    return int(open("/proc/self/status").read().split("VmRSS:")[1].split()[0])
t0 = time.perf_counter(); import numpy as np; t1 = time.perf_counter()
r0 = rss()
res = {"numpy_import_s": t1 - t0}
if sys.argv[1] == "plugin":
    t2 = time.perf_counter(); import titanflux.plugin as P; t3 = time.perf_counter()
    r1 = rss()
    lat = -90 + (np.arange(32) + 0.5) * 180 / 32; lon = (np.arange(64) + 0.5) * 360 / 64
    c = P.FluxComponent(lat, lon); f = lambda v: np.full((32, 64), v)
    t4 = time.perf_counter()
    c.step({"u_star": f(0.1), "inv_L": f(-0.01), "z_i": f(1000.0), "u_wind": f(1.0), "v_wind": f(0.5)}, 600.0)
    t5 = time.perf_counter()
    r2 = rss()
    res.update(plugin_import_s=t3 - t2, first_step_s=t5 - t4, rss_numpy_kib=r0, rss_import_kib=r1, rss_step_kib=r2)
else:
    res.update(rss_numpy_kib=r0)
print(json.dumps(res))
"""


def _block_us(func, n: int, blocks: int) -> np.ndarray:
    """Time per call [us] in each of ``blocks`` blocks of ``n`` calls, after one warm-up call."""
    func()
    per = []
    for _ in range(blocks):
        t = time.perf_counter()
        for _ in range(n):
            func()
        per.append((time.perf_counter() - t) / n * 1e6)
    return np.asarray(per)


def _median_us(func, n: int, blocks: int = 7) -> float:
    return float(np.median(_block_us(func, n, blocks)))


def python_timings(n: int) -> dict[str, float]:
    import numba

    from titanflux.physics.flux_block import flux_block, plausible_bounds
    from titanflux.physics.intermittency import flux_kernel_flagged
    from titanflux.plugin import FluxComponent

    lat, lon = _grid()
    st = _fields()
    comp = FluxComponent(lat, lon)
    th = comp.thresholds
    p = dict(comp._params)
    prev = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        kernel = _median_us(lambda: flux_kernel_flagged(st["u_star"], st["inv_L"], st["z_i"], th.u_star_it,
                                                        th.u_star_ft, C=th.C, **p), n)  # fmt: skip
        block = _median_us(lambda: flux_block(st["u_star"], st["inv_L"], st["z_i"], st["u_wind"], st["v_wind"],
                                              th.u_star_it, th.u_star_ft, th.C, plausible=plausible_bounds(), **p), n)
        step = _median_us(lambda: comp.step(st, 600.0), n)
    finally:
        numba.set_num_threads(prev)
    step_default = _median_us(lambda: comp.step(st, 600.0), n)  # the component sets its own thread count
    return {"kernel_us": kernel, "block_us": block, "step_us": step, "step_component_threads_us": step_default}


def _min_us(func, n: int, blocks: int = 15) -> float:
    return float(np.min(_block_us(func, n, blocks)))


def breakdown(n: int) -> dict[str, float]:
    """Minimum time [us] of each compiled part of a step on the benchmark arrays, and of the whole step."""
    import numba

    from titanflux.physics.accumulate import accumulate_step
    from titanflux.physics.eta_stages import CHUNK, N_SCRATCH, eta_q_chunk
    from titanflux.physics.flux_block import finish_points
    from titanflux.physics.step_kernel import step_points, step_scratch
    from titanflux.plugin import FluxComponent

    @numba.njit(cache=False)
    def kernel(u, il, zi, it, ft, c0, qfac, eta, q, flag, scratch):  # the plugin's serial loop over chunks
        for lo in range(0, u.shape[0], CHUNK):
            hi = min(lo + CHUNK, u.shape[0])
            eta_q_chunk(u[lo:hi], il[lo:hi], zi[lo:hi], it[lo:hi], ft[lo:hi], c0, qfac, True, eta[lo:hi], q[lo:hi],
                        flag[lo:hi], scratch)  # fmt: skip

    st = _fields()
    comp = FluxComponent(*_grid())
    comp.step(st, 600.0)
    flat = {k: v.reshape(-1) for k, v in st.items()}
    npts = NLAT * NLON
    statics = comp._statics
    eta, q, qe, qn = (np.empty(npts) for _ in range(4))
    flag = np.empty(npts, dtype=np.uint8)
    scratch = np.empty((N_SCRATCH, CHUNK))
    kargs = (flat["u_star"], flat["inv_L"], flat["z_i"], statics[0], statics[1], comp._c0, comp._qfac, eta, q, flag,
             scratch)  # fmt: skip
    kernel(*kargs)
    e0, q0, f0 = eta.copy(), q.copy(), flag.copy()
    work = np.empty((2, npts))

    def finish():
        eta[:], q[:], flag[:] = e0, q0, f0
        finish_points(eta, q, flag, flat["u_star"], flat["z_i"], flat["u_wind"], flat["v_wind"], statics[2],
                      comp._bounds["wind"], qe, qn, work)  # fmt: skip

    copies = _min_us(lambda: (eta.__setitem__(slice(None), e0), q.__setitem__(slice(None), q0),
                              flag.__setitem__(slice(None), f0)), n)  # fmt: skip
    acc = np.zeros_like(comp._acc[0])
    awork = np.empty(3 * npts)
    outs = [np.empty((NLAT, NLON)) for _ in range(4)] + [np.empty((NLAT, NLON), dtype=np.uint8)]
    sargs = (st["u_star"], st["inv_L"], st["z_i"], st["z_i"], st["u_wind"], st["v_wind"], statics, comp._c0,
             comp._qfac, comp._bounds["wind"], comp._acc, 0, 600.0, 1.0, *comp._table, *outs, step_scratch(npts))
    return {
        "kernel_us": _min_us(lambda: kernel(*kargs), n),
        "finish_us": max(_min_us(finish, n) - copies, 0.0),
        "accumulate_us": _min_us(lambda: accumulate_step(acc, qe, qn, flat["u_star"], eta, 600.0, statics[0],
                                                         statics[1], 1.0, *comp._table, awork), n),  # fmt: skip
        "step_points_us": _min_us(lambda: step_points(*sargs), n),
        "step_us": _min_us(lambda: comp.step(st, 600.0), n),
        "above_impact": float(np.mean(flat["u_star"] > statics[0])),
    }


def realistic_timing(n: int) -> dict[str, float]:
    """FluxComponent.step on 24 hourly steps of the synthetic TAM-like Titan fields (median [us] per step)."""
    import warnings

    from titanflux.physics.flux_block import inv_l_from_b_star
    from titanflux.plugin import FluxComponent
    from titanflux.synthetic import tam_like_dataset

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = tam_like_dataset(nlon=NLON, nlat=NLAT, interval_s=3600.0, duration_s=24 * 3600.0, seed=3).load()
    comp = FluxComponent(ds["lat"].values, ds["lon"].values)
    steps = []
    for k in range(ds.sizes["time"]):
        u = ds["u_star"].values[k].astype(np.float64)
        steps.append({"u_star": u, "inv_L": inv_l_from_b_star(ds["b_star"].values[k].astype(np.float64), u, kappa=0.4),
                      "z_i": ds["z_pbl"].values[k].astype(np.float64), "u_wind": ds["u_ref"].values[k].astype(np.float64),
                      "v_wind": ds["v_ref"].values[k].astype(np.float64)})  # fmt: skip
    below = float(np.mean([np.mean(s["u_star"] < comp.thresholds.u_star_it) for s in steps]))
    it = iter(range(10**12))

    def one():
        comp.step(steps[next(it) % len(steps)], 600.0)

    return {"step_us": _median_us(one, n), "below_impact": below}


def _grid():
    return -90 + (np.arange(NLAT) + 0.5) * 180 / NLAT, (np.arange(NLON) + 0.5) * 360 / NLON


def _fields() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {"u_star": rng.gamma(4.0, 0.02, (NLAT, NLON)), "inv_L": rng.normal(0, 0.01, (NLAT, NLON)),
            "z_i": rng.uniform(300, 3000, (NLAT, NLON)), "u_wind": rng.normal(0, 1, (NLAT, NLON)),
            "v_wind": rng.normal(0, 1, (NLAT, NLON))}  # fmt: skip


def fortran_timing(n: int) -> float | None:
    import shutil

    if shutil.which("gfortran") is None:
        print("fortran: gfortran not found, skipped")
        return None
    from titanflux.plugin.build import build_fortran

    with tempfile.TemporaryDirectory() as tmp:
        res = build_fortran(tmp)
        src = Path(tmp) / "bench.f90"
        src.write_text(_FORTRAN_BENCH)
        exe = Path(tmp) / "bench"
        subprocess.run(["gfortran", "-O2", res.compile_flags, str(src), *res.link_flags.split(), "-o", str(exe)],
                       check=True)  # fmt: skip
        out = subprocess.run([str(exe), str(n)], capture_output=True, text=True, check=True)
        return float(out.stdout.split()[-1])


def host_costs() -> dict:
    bare = json.loads(subprocess.run([sys.executable, "-c", _HOST, "bare"], capture_output=True, text=True,
                                     check=True).stdout)  # fmt: skip
    plug = json.loads(subprocess.run([sys.executable, "-c", _HOST, "plugin"], capture_output=True, text=True,
                                     check=True).stdout)  # fmt: skip
    return {"bare": bare, "plugin": plug}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--no-fortran", action="store_true")
    a = ap.parse_args()
    py = python_timings(a.steps)
    print(f"grid {NLON} x {NLAT} = {NLON * NLAT} points, float64, 1 numba thread")
    print(f"bare kernel flux_kernel_flagged : {py['kernel_us']:9.1f} us")
    print(f"block function flux_block       : {py['block_us']:9.1f} us")
    print(f"FluxComponent.step (Python)     : {py['step_us']:9.1f} us   (target <= 50 us)")
    print(f"  ratio step / bare kernel      : {py['step_us'] / py['kernel_us']:9.2f}")
    print(f"  ratio step / block function   : {py['step_us'] / py['block_us']:9.2f}")
    if not a.no_fortran:
        f = fortran_timing(a.steps)
        if f is not None:
            print(f"titanflux_step (Fortran)        : {f:9.1f} us   (target <= 100 us)")
            print(f"  ratio Fortran / Python step   : {f / py['step_us']:9.2f}")
            print(f"  ratio Fortran / bare kernel   : {f / py['kernel_us']:9.2f}")
    b = breakdown(max(a.steps // 10, 20))
    per = 1e3 / (NLAT * NLON)
    print(f"where a step's time goes (minimum of blocks, ns per grid point; all points valid, "
          f"{100 * b['above_impact']:.0f} % above u*it):")
    print(f"  staged kernel eta_q + Q       : {b['kernel_us'] * per:9.1f} ns/pt  ({b['kernel_us']:.1f} us)")
    print(f"  second pass (direction, flags): {b['finish_us'] * per:9.1f} ns/pt  ({b['finish_us']:.1f} us)")
    print(f"  accumulation (one step)       : {b['accumulate_us'] * per:9.1f} ns/pt  ({b['accumulate_us']:.1f} us)")
    print(f"  compiled call step_points     : {b['step_points_us'] * per:9.1f} ns/pt  ({b['step_points_us']:.1f} us)")
    print(f"  Python around it (step - call): {(b['step_us'] - b['step_points_us']) * per:9.1f} ns/pt  "
          f"({b['step_us'] - b['step_points_us']:.1f} us; whole step {b['step_us']:.1f} us)")
    r = realistic_timing(a.steps)
    print(f"realistic case, synthetic TAM-like Titan fields ({100 * r['below_impact']:.0f} % of points below u*it):")
    print(f"  FluxComponent.step (Python)   : {r['step_us']:9.1f} us   (target <= 50 us)")
    print(f"  ratio realistic / test fields : {r['step_us'] / py['step_us']:9.2f}")
    h = host_costs()
    p = h["plugin"]
    print(f"import titanflux.plugin         : {p['plugin_import_s']:9.3f} s  (numpy alone {h['bare']['numpy_import_s']:.3f} s)")
    print(f"first step (JIT cache load)     : {p['first_step_s']:9.3f} s")
    print(f"memory added (RSS)              : import {(p['rss_import_kib'] - p['rss_numpy_kib']) / 1024:7.1f} MiB, "
          f"after first step {(p['rss_step_kib'] - p['rss_numpy_kib']) / 1024:7.1f} MiB over numpy alone")


if __name__ == "__main__":
    main()
