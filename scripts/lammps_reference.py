"""Reference comparison of the titanflux DEM with LAMMPS (GRANULAR + BPM) on the same bed and impacts.

Both engines start from the same state -- a relaxed bed (positions, radii, bonds) exported to LAMMPS with
:func:`titanflux.dem.lammps_export.lammps_setup`, and the same impactor -- run the same model (linear
spring-dashpot contacts, incremental tangential spring with Coulomb cap, contact bonds broken by the
``linear_sum`` rule = LAMMPS ``bpm/rotational`` with zero bending/twisting stiffness, ``smooth no``) for
the same time with the same time step, and are analysed by the same snapshot rule:

  a grain is splashed if its centre rises one mean diameter above the surface during the run, or is at
  the end above half a diameter, rising, on a ballistic path that will reach one diameter;
  its splash speed is sqrt(v^2 + 2 g (z - z_s)) at the first snapshot where it is half a diameter up
  and rising (ballistic back-extrapolation to the surface); the impactor "rebounds" by the same rule.

Splash statistics (mean number splashed, mean splash speed, rebound fraction, restitution and angle, bonds
broken in tension and in shear) are compared with their standard errors over >= 30 impacts, with Welch t and
Mann-Whitney U p-values. LAMMPS does not say why a bond broke: its split is sampled (see :func:`run_lammps`).
Results and the model differences between the engines: docs/physics.md section 12.7.

Needs the optional LAMMPS Python package (``pip install lammps``; Debian ``mpich`` for libmpi.so.12 and the
venv's ``lib`` on LD_LIBRARY_PATH, see docs/physics.md, DEM section). Run::

    LD_LIBRARY_PATH=$PWD/.venv/lib OMP_NUM_THREADS=1 .venv/bin/python scripts/lammps_reference.py --impacts 30 \
        --t-end 0.010 --save /tmp/lmp_ref_30.json

It prints the comparison table; ``--quick`` runs 3 impacts on a tiny bed (used by the opt-in test).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
import time

import numpy as np

from titanflux.dem import DEMParameters, make_bed
from titanflux.dem.engine import System
from titanflux.dem.lammps_export import lammps_setup
from titanflux.dem.splash import bond_strengths, impact_position
from titanflux.environment import Titan

__all__ = ["lammps_available", "initial_state", "run_lammps", "run_titanflux", "analyse", "compare", "twist_check"]


def lammps_available() -> tuple[bool, str]:
    """(True, version) if the LAMMPS Python module loads with GRANULAR and BPM, else (False, reason)."""
    try:
        from lammps import lammps  # noqa: PLC0415
    except Exception as exc:  # ImportError, or OSError when libmpi is missing
        return False, f"LAMMPS Python package not importable ({type(exc).__name__}: {exc})"
    try:
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        ok = lmp.has_style("bond", "bpm/rotational") and lmp.has_style("pair", "granular")
        ver = lmp.version()
        lmp.close()
    except Exception as exc:  # noqa: BLE001
        return False, f"LAMMPS does not start ({type(exc).__name__}: {exc}); is libmpi.so.12 on LD_LIBRARY_PATH?"
    if not ok:
        return False, "this LAMMPS build lacks the GRANULAR or BPM package"
    return True, str(ver)


def initial_state(bed, v_i, alpha_i, seed, F_phi):
    """Positions, radii, velocities and bonds of the bed plus an impactor aimed at a seeded random point."""
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    aim = (float(rng.uniform(0, bed.box[0])), float(rng.uniform(0, bed.box[1])), bed.z_surface)
    r_i = 0.5 * bed.d_mean
    p = impact_position(bed.x, bed.rad, bed.box, aim, r_i, alpha_i)
    x = np.vstack([bed.x, p])
    rad = np.append(bed.rad, r_i)
    v = np.zeros_like(x)
    v[-1] = v_i * np.array([math.cos(alpha_i), 0.0, -math.sin(alpha_i)])
    strength = bond_strengths(bed, F_phi)
    return x, rad, v, (bed.bonds_i, bed.bonds_j), strength


def run_lammps(bed, state, params, dt, t_end, every, bond_every=20):
    """Run LAMMPS; returns snapshots (times, x, v) and the bonds broken (in tension, in shear).

    LAMMPS reports no break mode, so each bond's elastic tension ``T = K_r (r - r0)`` and the magnitude
    ``S`` of its force across the bond axis are sampled every ``bond_every`` steps
    (``compute bond/local dist b1 b5 b6 b7``); a bond that has gone is counted "in tension" if ``T >= S``
    at the break, extrapolated linearly from its last two samples to where ``T/F + S/F = 1`` (the DEM's
    rule; a sampled estimate, checked against ``bond_every = 1`` in docs/physics.md section 12).
    """
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY  # noqa: PLC0415

    x, rad, v, bonds, strength = state
    env = bed.env
    setup = lammps_setup(x, rad, bed.rho_p, bed.box, E=env.E, g=env.g, params=params, dt=dt, v=v, bonds=bonds,
                         bond_strength=strength, z_top=bed.z_surface + 8 * bed.d_mean)
    kn_of_type = {int(c.split()[1]): float(c.split()[2]) for c in setup.commands if c.startswith("bond_coeff")}
    fc_of_type = {int(c.split()[1]): float(c.split()[6]) for c in setup.commands if c.startswith("bond_coeff")}
    kn_bond = np.array([kn_of_type[t] for t in setup.bond_type]) if setup.bond_type.size else np.zeros(0)
    fc_bond = np.array([fc_of_type[t] for t in setup.bond_type]) if setup.bond_type.size else np.zeros(0)
    key = {(int(min(a, b)) + 1, int(max(a, b)) + 1): k for k, (a, b) in enumerate(zip(*bonds))}
    last_t = np.zeros(len(key))
    last_s = np.zeros(len(key))
    prev_t = np.zeros(len(key))
    prev_s = np.zeros(len(key))
    with tempfile.TemporaryDirectory() as tmp:
        lmp = _start_lammps(setup, setup.data, tmp)
        lmp.command("compute bl all bond/local dist b1 b5 b6 b7")
        lmp.command("compute bp all property/local batom1 batom2")
        lmp.command("thermo 1000000")
        lmp.command("run 0")

        def sample_bonds():
            ids = lmp.numpy.extract_compute("bp", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
            vals = lmp.numpy.extract_compute("bl", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
            if ids is None or vals is None or len(ids) == 0:
                return set()
            ids = np.asarray(ids, dtype=int).reshape(-1, 2)
            vals = np.asarray(vals, dtype=float).reshape(-1, 5)
            if ids.shape[0] != vals.shape[0]:
                raise RuntimeError("LAMMPS bond/local and property/local disagree on the bond count")
            idx = np.array([key[(min(a, b), max(a, b))] for a, b in ids])
            r, r0, fvec = vals[:, 0], vals[:, 1], vals[:, 2:5]
            xx, _ = _lammps_state(lmp)
            dvec = xx[ids[:, 1] - 1] - xx[ids[:, 0] - 1]
            for ax, L in ((0, bed.box[0]), (1, bed.box[1])):
                dvec[:, ax] -= L * np.round(dvec[:, ax] / L)
            rhat = dvec / np.linalg.norm(dvec, axis=1)[:, None]
            sel = idx
            tens = kn_bond[sel] * (r - r0)  # elastic radial force, tension positive
            fperp = fvec - (fvec * rhat).sum(axis=1)[:, None] * rhat
            shear = np.sqrt((fperp ** 2).sum(axis=1))  # force across the axis (shear spring + sliding damper)
            prev_t[sel] = last_t[sel]
            prev_s[sel] = last_s[sel]
            last_t[sel] = tens
            last_s[sel] = shear
            return set(idx.tolist())

        alive0 = sample_bonds()
        state_fn = lambda: _lammps_state(lmp)  # noqa: E731
        alive = [alive0]

        def advance(n):
            done = 0
            while done < n:
                k = min(bond_every, n - done)
                lmp.command(f"run {k} pre no post no")
                done += k
                alive[0] = sample_bonds() if alive[0] else alive[0]

        snaps = _snapshots(advance, state_fn, dt, t_end, every)
        lmp.close()
    gone = np.array(sorted(alive0 - alive[0]), dtype=int)
    # extrapolate each gone bond's last two samples linearly to where T/F + S/F = 1 (at most 2 intervals on)
    tl, sl, fc = last_t[gone], last_s[gone], fc_bond[gone]
    dtn, dsn = tl - prev_t[gone], sl - prev_s[gone]
    rate = dtn + dsn
    lam = np.where(rate > 0, (fc - tl - sl) / np.where(rate > 0, rate, 1.0), 0.0)
    lam = np.clip(lam, 0.0, 2.0)
    n_t = int(np.sum(tl + lam * dtn >= sl + lam * dsn)) if gone.size else 0
    return snaps, (n_t, int(gone.size) - n_t)


def _start_lammps(setup, data, tmp, skip=()):
    """A LAMMPS instance with ``setup``'s header, the data file text ``data`` (written in the folder ``tmp``) and
    ``setup``'s commands, less those starting with a prefix in ``skip``."""
    from lammps import lammps  # noqa: PLC0415

    path = os.path.join(tmp, "bed.data")
    with open(path, "w") as fh:
        fh.write(data)
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    for c in setup.header:
        lmp.command(c)
    lmp.command(f"read_data {path} extra/special/per/atom 30 extra/bond/per/atom 0")
    for c in setup.commands:
        if not c.startswith(tuple(skip)):
            lmp.command(c)
    return lmp


def twist_check(twist_damping=0.0, n_steps=4000, every=500, verbose=True):
    """Two bonded grains, one spinning about the bond axis at 2000 rad/s, the other sliding slowly across it.

    The contact bond carries no moment, so the spin is free and the slow shear loads the bond smoothly. With
    ``twist_damping = 0`` LAMMPS's ``bpm/rotational`` (zero twisting stiffness) drifts from the DEM as the
    twist grows and blows up after about 0.6 rad of twist (measured here); with the twist dashpot in both
    engines they agree to 1e-6 d.
    Returns the largest relative difference of the pair separation over the run.
    """
    R, rho, E = 1e-4, 1000.0, 1e8
    params = DEMParameters(break_rule="linear_sum", twist_damping=float(twist_damping))
    box = (20 * R, 20 * R)
    x = np.array([[9 * R, 10 * R, 10 * R], [11 * R, 10 * R, 10 * R]])
    rad = np.array([R, R])
    v = np.zeros((2, 3))
    w = np.zeros((2, 3))
    w[0, 0] = 2000.0
    v[1, 1] = 0.003
    bonds = (np.array([0]), np.array([1]))
    strength = np.array([1e3])
    dt = System(x, rad, rho, box, E=E, g=0.0, params=params).dt
    dem = System(x, rad, rho, box, E=E, g=0.0, params=params, v=v, w=w, bonds=(bonds[0], bonds[1], strength), dt=dt,
                 zcell=20 * R)
    setup = lammps_setup(x, rad, rho, box, E=E, g=0.0, params=params, dt=dt, v=v, bonds=bonds,
                         bond_strength=strength, z_top=20 * R)
    lines = setup.data.split("\n")
    iv = lines.index("Velocities")
    for k in range(2):
        lines[iv + 2 + k] = f"{k + 1} " + " ".join(f"{c:.17g}" for c in (*v[k], *w[k]))
    worst = 0.0
    angle = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        lmp = _start_lammps(setup, "\n".join(lines), tmp, skip=("fix grav",))
        lmp.command("run 0")
        for k in range(every, n_steps + 1, every):
            w_before = dem.w[:, 0].copy()
            dem.run(every)
            angle += 0.5 * float((w_before[0] - w_before[1]) + (dem.w[0, 0] - dem.w[1, 0])) * every * dt
            lmp.command(f"run {every} pre no post no")
            xx, _ = _lammps_state(lmp)
            a, b = dem.x[1] - dem.x[0], xx[1] - xx[0]
            err = float(np.linalg.norm(a - b) / (2 * R))
            worst = max(worst, err)
            if verbose:
                print(f"step {k:6d}: relative twist {angle:6.2f} rad, separation DEM "
                      f"{np.round(a / (2 * R), 5).tolist()} LAMMPS {np.round(b / (2 * R), 5).tolist()} (x d)")
        lmp.close()
    return worst


def _lammps_state(lmp):
    """Positions and velocities of all atoms ordered by atom ID (= DEM index + 1)."""
    n = int(lmp.get_natoms())
    xx = np.ctypeslib.as_array(lmp.gather_atoms("x", 1, 3)).reshape(n, 3)
    vv = np.ctypeslib.as_array(lmp.gather_atoms("v", 1, 3)).reshape(n, 3)
    return xx, vv


def _snapshots(advance, state, dt, t_end, every):
    n_steps = int(round(t_end / dt))
    ts, xs, vs = [], [], []
    done = 0
    while done < n_steps:
        k = min(every, n_steps - done)
        advance(k)
        done += k
        xx, vv = state()
        ts.append(done * dt)
        xs.append(xx.copy())
        vs.append(vv.copy())
    return np.array(ts), np.array(xs), np.array(vs)


def run_titanflux(bed, state, params, dt, t_end, every):
    """Run the titanflux DEM with the same protocol (no removal of ejecta, zero initial histories)."""
    x, rad, v, bonds, strength = state
    env = bed.env
    sysm = System(x, rad, bed.rho_p, bed.box, E=env.E, g=env.g, params=params, v=v,
                  bonds=(bonds[0], bonds[1], strength) if bonds[0].size else None, dt=dt,
                  zcell=bed.z_surface + 4 * bed.d_mean)

    def advance(k):
        sysm.run(k)

    snaps = _snapshots(advance, lambda: (sysm.x, sysm.v), dt, t_end, every)
    return snaps, tuple(int(b) for b in sysm.bonds_broken)


def analyse(bed, snaps, g):
    """Splashed grains, their speeds and the rebound by the common snapshot rule (module docstring)."""
    t, xs, vs = snaps
    d = bed.d_mean
    zs = bed.z_surface
    z = xs[:, :, 2]
    vz = vs[:, :, 2]
    reached = (z >= zs + d).any(axis=0)
    apex_end = z[-1] + np.where(vz[-1] > 0, vz[-1] ** 2 / (2 * g), 0)
    late = (z[-1] >= zs + 0.5 * d) & (vz[-1] > 0) & (apex_end >= zs + d)
    splashed = reached | late
    up = (z >= zs + 0.5 * d) & (vz > 0)
    first = np.argmax(up, axis=0)
    speed = np.full(z.shape[1], np.nan)
    has = up.any(axis=0) & splashed
    k = first[has]
    idx = np.nonzero(has)[0]
    sp2 = (vs[k, idx] ** 2).sum(axis=1) + 2 * g * (z[k, idx] - zs)
    speed[idx] = np.sqrt(sp2)
    angle = np.full(z.shape[1], np.nan)
    vz0 = np.sqrt(np.maximum(vz[k, idx] ** 2 + 2 * g * (z[k, idx] - zs), 0.0))
    angle[idx] = np.degrees(np.arctan2(vz0, np.hypot(vs[k, idx, 0], vs[k, idx, 1])))
    n_bed = z.shape[1] - 1
    return {"n_splashed": int(splashed[:n_bed].sum()), "speeds": speed[:n_bed][splashed[:n_bed]],
            "rebound": bool(splashed[n_bed]), "rebound_speed": float(speed[n_bed]),
            "rebound_angle": float(angle[n_bed])}


def _mean_se(a):
    a = np.asarray(a, float)
    a = a[np.isfinite(a)]
    if a.size < 2:
        return (float(a.mean()) if a.size else math.nan), math.nan
    return float(a.mean()), float(a.std(ddof=1) / math.sqrt(a.size))


def _two_sample(a, b):
    """Welch t-test and Mann-Whitney U p-values (two-sided) of two samples; NaN where undefined."""
    from scipy import stats as st  # noqa: PLC0415

    a = np.asarray(a, float)
    b = np.asarray(b, float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size < 2 or b.size < 2 or (np.ptp(a) == 0 and np.ptp(b) == 0):
        return math.nan, math.nan
    pw = float(st.ttest_ind(a, b, equal_var=False).pvalue)
    pm = float(st.mannwhitneyu(a, b, alternative="two-sided").pvalue)
    return pw, pm


def compare(n_impacts=30, *, quick=False, v_i=1.0, alpha_deg=12.0, F_phi=2e-5, seed=11, t_end=None, verbose=True,
            twist_damping=1.0, free_twist=True, after_break="keep", d_std=None):
    """Run both engines on ``n_impacts`` impacts; returns the per-engine statistics and the table text.

    Both engines get the bond twist dashpot ``twist_damping`` (DEMParameters.twist_damping; LAMMPS's bond
    ``gamma_t``): with zero twisting stiffness and no twist damping, ``bpm/rotational`` builds spurious shear
    once a bonded grain has spun far about the bond axis (its rotation decomposition, Wang 2009, is exact
    only for small relative rotations) and breaks bonds the contact-bond model keeps (docs/physics.md 12.7).
    With ``free_twist`` the titanflux DEM also runs each impact without the dashpot (its default, free
    twist) so the effect of the dashpot on the DEM itself is measured in the same run (column 3).
    """
    env = Titan() if d_std is None else dataclasses.replace(Titan(), d_std=float(d_std) * Titan().d_mean)
    size, depth = ((6, 5), 5) if quick else ((14, 7), 8)
    bed = make_bed(env, size=size, depth=depth, seed=seed)
    params = DEMParameters(break_rule="linear_sum", twist_damping=float(twist_damping), after_break=after_break)
    params_free = DEMParameters(break_rule="linear_sum", after_break=after_break)
    t_end = (0.004 if quick else 0.012) if t_end is None else float(t_end)
    every = 200
    runs = [("lammps", run_lammps, params), ("titanflux", run_titanflux, params)]
    if free_twist and twist_damping > 0:
        runs.append(("titanflux_free", run_titanflux, params_free))
    rows = {name: [] for name, _, _ in runs}
    timing = {name: 0.0 for name, _, _ in runs}
    children = np.random.SeedSequence(seed).spawn(n_impacts)
    dt = None
    for k in range(n_impacts):
        state = initial_state(bed, v_i, math.radians(alpha_deg), int(children[k].generate_state(1)[0]), F_phi)
        if dt is None:
            dt = System(state[0], state[1], bed.rho_p, bed.box, E=env.E, g=env.g, params=params).dt
        for name, fn, prm in runs:
            t0 = time.process_time()
            snaps, broken = fn(bed, state, prm, dt, t_end, every)
            timing[name] += time.process_time() - t0
            res = analyse(bed, snaps, env.g)
            res["broken_t"], res["broken_s"] = broken
            rows[name].append(res)
        if verbose:
            a, b = rows["lammps"][-1], rows["titanflux"][-1]
            print(f"impact {k + 1}/{n_impacts}: N = {a['n_splashed']} (LAMMPS), {b['n_splashed']} (titanflux); "
                  f"bonds t/s {a['broken_t']}/{a['broken_s']} (LAMMPS), {b['broken_t']}/{b['broken_s']} "
                  f"(titanflux); CPU {timing['lammps']:.0f} s / {timing['titanflux']:.0f} s", flush=True)
    stats, samples = {}, {}
    for name, rr in rows.items():
        samples[name] = {
            "N_s": [r["n_splashed"] for r in rr],
            "v_s": np.concatenate([r["speeds"] for r in rr]),
            "P_r": [float(r["rebound"]) for r in rr],
            "e_r": [r["rebound_speed"] / v_i for r in rr if r["rebound"]],
            "th_r": [r["rebound_angle"] for r in rr if r["rebound"]],
            "b_t": [r["broken_t"] for r in rr],
            "b_s": [r["broken_s"] for r in rr],
            "b": [r["broken_t"] + r["broken_s"] for r in rr],
        }
        stats[name] = {key: _mean_se(val) for key, val in samples[name].items()}
    lines = [f"bed: {bed.describe()}",
             f"impacts: {n_impacts}, v_i = {v_i} m/s, alpha_i = {alpha_deg} deg, F_phi = {F_phi:g} N, break rule "
             f"linear_sum, dt = {dt:.3g} s, {t_end} s per impact, bond twist dashpot {twist_damping:g} in both engines"
             + ("; column 'free twist': the titanflux DEM without it (its default)" if "titanflux_free" in rows else ""),
             f"{'quantity':<34}{'LAMMPS':>20}{'titanflux':>20}{'diff/SE':>9}{'Welch p':>9}{'MWU p':>9}"
             + (f"{'free twist':>20}" if "titanflux_free" in rows else "")]
    labels = {"N_s": "splashed grains per impact", "v_s": "splash speed [m/s]", "P_r": "rebound fraction",
              "e_r": "rebound v_r/v_i", "th_r": "rebound angle [deg]", "b": "bonds broken per impact",
              "b_t": "  in tension (LAMMPS: sampled)", "b_s": "  in shear (LAMMPS: sampled)"}
    for key, lab in labels.items():
        (ma, sa), (mb, sb) = stats["lammps"][key], stats["titanflux"][key]
        z = (mb - ma) / math.hypot(sa, sb) if math.hypot(sa, sb) > 0 else math.nan
        pw, pm = _two_sample(samples["lammps"][key], samples["titanflux"][key])
        line = f"{lab:<34}{ma:>12.4g} +-{sa:<6.2g}{mb:>12.4g} +-{sb:<6.2g}{z:>9.2f}{pw:>9.3f}{pm:>9.3f}"
        if "titanflux_free" in rows:
            mc, sc = stats["titanflux_free"][key]
            line += f"{mc:>12.4g} +-{sc:<6.2g}"
        lines.append(line)
    lines.append(f"CPU time: LAMMPS {timing['lammps']:.1f} s, titanflux {timing['titanflux']:.1f} s "
                 f"(ratio {timing['lammps'] / max(timing['titanflux'], 1e-9):.2f})")
    return stats, "\n".join(lines), samples


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--impacts", type=int, default=30)
    ap.add_argument("--quick", action="store_true", help="tiny bed, short runs")
    ap.add_argument("--v", type=float, default=1.0)
    ap.add_argument("--alpha", type=float, default=12.0)
    ap.add_argument("--F-phi", dest="F_phi", type=float, default=2e-5)
    ap.add_argument("--t-end", dest="t_end", type=float, default=None, help="simulated time per impact [s]")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--twist-damping", dest="twist_damping", type=float, default=1.0,
                    help="bond twist dashpot in both engines (DEMParameters.twist_damping; 0: free twist, where "
                         "LAMMPS's bpm/rotational misbehaves)")
    ap.add_argument("--no-free-twist", dest="free_twist", action="store_false",
                    help="skip the third run (the titanflux DEM without the twist dashpot)")
    ap.add_argument("--after-break", dest="after_break", default="keep",
                    help="the DEM's after-break rule (DEMParameters.after_break: keep = PFC, reset = as LAMMPS)")
    ap.add_argument("--d-std", dest="d_std", type=float, default=None,
                    help="grain-size spread as a fraction of <d> (default: the Titan preset's; 0.01: near-monodisperse)")
    ap.add_argument("--twist-check", dest="twist_check", action="store_true",
                    help="only the two-grain free-twist check (with --twist-damping 0 and with the dashpot)")
    ap.add_argument("--save", default=None, help="write the per-impact samples of both engines as JSON")
    args = ap.parse_args(argv)
    ok, why = lammps_available()
    if not ok:
        print(f"LAMMPS comparison not run: {why}")
        return 1
    print(f"LAMMPS {why}")
    if args.twist_check:
        for tw in sorted({0.0, args.twist_damping}):
            print(f"two bonded grains, one spinning about the bond axis; twist dashpot {tw:g} in both engines:")
            print(f"  largest separation difference DEM - LAMMPS: {twist_check(tw):.3g} d")
        return 0
    _, table, samples = compare(args.impacts, quick=args.quick, v_i=args.v, alpha_deg=args.alpha, F_phi=args.F_phi,
                       seed=args.seed, t_end=args.t_end, twist_damping=args.twist_damping,
                       free_twist=args.free_twist, after_break=args.after_break, d_std=args.d_std)
    print(table)
    if args.save:
        import json  # noqa: PLC0415

        with open(args.save, "w") as fh:
            json.dump({e: {k: np.asarray(v, float).tolist() for k, v in d.items()} for e, d in samples.items()}, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
