"""Threshold tables from the simulator: a resumable sweep over grain size and splash cohesion.

For each node (d, beta) of the grid: the impact threshold (:func:`~titanflux.saltation.impact_threshold`,
with its standard error), the package fluid threshold at d (:func:`titanflux.physics.thresholds.fluid_threshold`;
it does not depend on the splash cohesion beta, physics.md 10.1), and C from the S6 scalings
(:func:`~titanflux.saltation.scaling.flux_coefficient`), plus bit flags (:data:`TABLE_FLAGS`). Each finished
node is written atomically as a small JSON file in ``<output>.nodes/``, so an interrupted sweep resumes
where it stopped (a node file made with another configuration is refused). Nodes run through a scheduler
(:mod:`.schedulers`; dask LocalCluster by default) with a progress bar; each node has its own seed derived
from the sweep's seed and the node's indices, so the table does not depend on the scheduler.

A node whose u*it has no root or whose C fit failed keeps a finite value for the table (the nearest valid
node in d at the same beta) and carries the flag; nothing is silent. C is
not fitted at suspension-dominated nodes (flags 2 and 4): eq. 6 describes saltation, and there the S6
scalings do not hold (a trial at 50 um on Titan gave C = 25 with Q residuals of 100 %).
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from titanflux import __version__
from titanflux.core.atomic import atomic_output
from titanflux.environment import Environment
from titanflux.physics.splash import SplashCoefficients
from titanflux.physics.thresholds import TABLE_FLAGS, ThresholdTable, fluid_threshold
from titanflux.saltation.scaling import DEFAULT_U_RATIOS, flux_coefficient
from titanflux.saltation.schedulers import node_executor
from titanflux.saltation.settings import SaltationSettings
from titanflux.saltation.threshold import impact_threshold

__all__ = ["SweepConfig", "compute_node", "simulate_table", "node_seed", "TABLE_SETTINGS"]

FLAG_IT, FLAG_SUSP, FLAG_C, FLAG_NO_HYST = 1, 2, 4, 8
assert set(TABLE_FLAGS) == {FLAG_IT, FLAG_SUSP, FLAG_C, FLAG_NO_HYST}


#: Settings of the table sweeps: the defaults, except 512 slots for the steady states of the C fit (1024 for the
#: threshold evaluations). The error of C is dominated by the residuals of the S6 fit, not by the states'
#: noise: 1024 slots changed C by 0.1 (3 %), within its standard error of 0.4, at the Titan preset, for twice the time.
TABLE_SETTINGS = SaltationSettings(n_slots=512)


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """Everything that determines a node's numbers (its hash names the sweep's node files)."""

    env: Environment
    splash: str = "comola2022"
    profile: str = "s4"
    seed: int = 0
    rel_tol: float = 0.01
    u_ratios: tuple[float, ...] = DEFAULT_U_RATIOS
    settings: SaltationSettings = TABLE_SETTINGS

    def key(self) -> str:
        """Hash of the configuration (the node files of another configuration are refused)."""
        text = json.dumps(_jsonable(dataclasses.asdict(self)), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items() if k != "threads"}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float):
        return repr(x)
    return x


def node_seed(seed: int, i_d: int, i_b: int) -> int:
    """Seed of node (i_d, i_b): the first word of ``SeedSequence([seed, i_d, i_b])``."""
    return int(np.random.SeedSequence([seed, i_d, i_b]).generate_state(1)[0])


def compute_node(config: SweepConfig, d: float, beta: float, seed: int, threads: int | None = None) -> dict:
    """u*it (+- stderr), u*ft, C and flags of one node (module docstring)."""
    env = config.env.with_(beta_splash=float(beta))
    s = config.settings if threads is None else dataclasses.replace(config.settings, threads=threads)
    it = impact_threshold(env, d=d, splash=config.splash, profile=config.profile, seed=seed, rel_tol=config.rel_tol,
                          settings=s)
    u_ft = float(fluid_threshold(d, config.env))
    flag = 0
    if not it.converged:
        flag |= FLAG_IT
    if it.suspension_dominated:
        flag |= FLAG_SUSP
    C = C_se = math.nan
    c_v = c_L = math.nan
    res_q = []
    if math.isfinite(it.u_star_it) and it.u_star_it >= u_ft:
        flag |= FLAG_NO_HYST
    if math.isfinite(it.u_star_it) and not it.suspension_dominated:
        fc = flux_coefficient(env, it.u_star_it, d=d, u_ratios=config.u_ratios, splash=config.splash,
                              profile=config.profile, seed=seed + 1, settings=s)
        C, C_se, c_v, c_L = fc.C, fc.C_stderr, fc.c_v, fc.c_L
        res_q = [float(x) for x in fc.residual_Q]
        if not fc.converged:
            flag |= FLAG_C
    else:
        flag |= FLAG_C
    return {"d": float(d), "beta": float(beta), "u_star_it": it.u_star_it, "u_star_it_stderr": it.stderr,
            "u_star_ft": u_ft, "C": C, "C_stderr": C_se, "c_v": c_v, "c_L": c_L, "residual_Q": res_q, "flag": flag,
            "n_evaluations": it.n_evaluations, "roots": list(it.roots), "messages": list(it.messages),
            "suspension_fraction": it.suspension_fraction, "settling_velocity": it.settling_velocity}


def _node_path(folder: Path, d: float, beta: float) -> Path:
    return folder / f"node_d{d:.6e}_b{beta:.6e}.json"


def _write_node(path: Path, config_key: str, result: dict) -> None:
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps({"config": config_key, "result": result}, indent=1))


def _read_node(path: Path, config_key: str) -> dict:
    data = json.loads(path.read_text())
    if data.get("config") != config_key:
        raise ValueError(f"{path} was made with another sweep configuration; remove {path.parent} or choose "
                         "another output")
    return data["result"]


def simulate_table(config: SweepConfig, d_values, beta_values=None, *, out: str | os.PathLike,
                   scheduler: str | None = "local", progress: bool = True, name: str = "", command: str = "",
                   default_beta: float | None = None, notes: str = "") -> ThresholdTable:
    """Run (or resume) the sweep and write the table to ``out`` (``.nc`` or ``.csv``) atomically.

    Parameters
    ----------
    config : SweepConfig
    d_values : sequence of float
        Grain diameters [m], > 0.
    beta_values : sequence of float, optional
        Splash cohesion coefficients [N/m], >= 0; None: a table in d only at ``config.env.beta_splash``.
    out : path
        Table file; node files go to ``<out>.nodes/``.
    scheduler : str
        :data:`titanflux.saltation.schedulers.SCHEDULERS` name (``"local:N"``, ``"threads:N"``) or an address.
    progress : bool
        Show a tqdm progress bar.
    name, command, notes : str
        Provenance written into the table (``command``: the command that made it).
    default_beta : float, optional
        The preset's beta, marked in the table (used by lookups without beta).
    """
    d = np.asarray(sorted(float(x) for x in d_values), dtype=np.float64)
    if d.size == 0 or not np.all(np.isfinite(d)) or np.any(d <= 0) or np.any(np.diff(d) <= 0):
        raise ValueError(f"d values must be distinct finite diameters > 0 m, got {d_values!r}")
    has_beta = beta_values is not None
    b = np.asarray(sorted(float(x) for x in beta_values), dtype=np.float64) if has_beta else np.array([config.env.beta_splash])
    if not np.all(np.isfinite(b)) or np.any(b < 0) or np.any(np.diff(b) <= 0):
        raise ValueError(f"beta values must be distinct finite numbers >= 0 N/m, got {beta_values!r}")
    out = Path(out)
    if out.is_dir():
        raise ValueError(f"output {out} is a directory")
    if not out.parent.exists():
        raise FileNotFoundError(f"output folder does not exist: {out.parent}")
    folder = out.with_name(out.name + ".nodes")
    folder.mkdir(exist_ok=True)
    key = config.key()
    results: dict[tuple[int, int], dict] = {}
    todo = []
    for i, dd in enumerate(d):
        for j, bb in enumerate(b):
            p = _node_path(folder, dd, bb)
            if p.exists():
                results[(i, j)] = _read_node(p, key)
            else:
                todo.append((i, j))
    from tqdm import tqdm  # noqa: PLC0415

    bar = tqdm(total=d.size * b.size, initial=len(results), desc="threshold table", unit="node", disable=not progress)
    with node_executor(scheduler) as (ex, distributed):
        futures = {ex.submit(compute_node, config, float(d[i]), float(b[j]), node_seed(config.seed, i, j),
                             1 if distributed else None): (i, j) for i, j in todo}
        for fut in _as_completed(futures, distributed):
            i, j = futures[fut]
            res = fut.result()
            _write_node(_node_path(folder, d[i], b[j]), key, res)
            results[(i, j)] = res
            bar.update(1)
    bar.close()
    table = _assemble(config, d, b if has_beta else None, results, name=name, command=command,
                      default_beta=default_beta, notes=notes)
    from titanflux.tables import write_threshold_table  # noqa: PLC0415 - tables sits just above physics

    write_threshold_table(table, out)
    return table


def _as_completed(futures, distributed):
    if distributed:
        from distributed import as_completed  # noqa: PLC0415

        return as_completed(list(futures))
    from concurrent.futures import as_completed  # noqa: PLC0415

    return as_completed(list(futures))


def _fill(values: np.ndarray, ok: np.ndarray, log_d: np.ndarray) -> np.ndarray:
    """Replace entries where not ok by the nearest ok entry in log d along axis 0 (per column)."""
    out = values.copy()
    for j in range(values.shape[1]):
        good = np.flatnonzero(ok[:, j])
        if good.size == 0:
            continue
        for i in np.flatnonzero(~ok[:, j]):
            out[i, j] = values[good[np.argmin(np.abs(log_d[good] - log_d[i]))], j]
    return out


def _assemble(config, d, b, results, *, name, command, default_beta, notes) -> ThresholdTable:
    nb = 1 if b is None else b.size
    shape = (d.size, nb)

    def grid(k):
        return np.array([[results[(i, j)][k] for j in range(nb)] for i in range(d.size)], dtype=np.float64)

    it, se, ft, C, flag = grid("u_star_it"), grid("u_star_it_stderr"), grid("u_star_ft"), grid("C"), grid("flag")
    ok_it = np.isfinite(it) & (it > 0)
    ok_c = np.isfinite(C) & (C > 0)
    if not ok_it.any():
        raise ValueError("no node of the sweep has an impact threshold; nothing to tabulate")
    it = _fill(it, ok_it, np.log(d))
    se = np.where(np.isfinite(se), se, 0.0)
    C = _fill(C, ok_c, np.log(d)) if ok_c.any() else np.full(C.shape, math.nan)
    if not np.all(np.isfinite(C)):  # a beta column without any fitted C: the nearest fitted node of the table
        C = np.where(np.isfinite(C), C, float(np.median(C[np.isfinite(C)])))
    env = config.env
    coeffs: SplashCoefficients = config.settings.coeffs
    provisional = bool(coeffs.provisional)
    settings_json = json.dumps(_jsonable(dataclasses.asdict(config.settings)), sort_keys=True)
    source = (
        f"titanflux saltation simulator ({config.splash} splash, {config.profile} profile, "
        f"{config.settings.bed} bed) for the {env.name} preset; splash coefficients mu = {coeffs.mu:g}, "
        f"a = {coeffs.a:g}, b = {coeffs.b:g} ({'PROVISIONAL: ' if provisional else ''}{coeffs.source})"
    )
    table = ThresholdTable(
        d=d, beta=b, u_star_it=it.reshape(shape) if b is not None else it[:, 0],
        u_star_ft=ft if b is not None else ft[:, 0], C=C if b is not None else C[:, 0],
        u_star_it_stderr=se if b is not None else se[:, 0], flag=(flag if b is not None else flag[:, 0]).astype(int),
        source=source, provisional=provisional, command=command, name=name, planet=env.name,
        created=datetime.date.today().isoformat(), version=__version__, seed=str(config.seed),
        settings=settings_json, default_beta=default_beta,
        notes=(notes + ("\n" if notes else "") + f"rel_tol = {config.rel_tol}, u*/u*it of the C fit = "
               f"{list(config.u_ratios)}; flags: " + "; ".join(f"{k} = {v}" for k, v in TABLE_FLAGS.items())),
        column_origin={
            "d": "grid of the sweep",
            "beta": "grid of the sweep (splash cohesion, F_phi = beta d; physics.md 10.2)",
            "u_star_it": "titanflux.saltation.impact_threshold: root of <ln(created/lost)> = 0 in the unperturbed "
                         "profile, mean over independent seeds (flag 1: not converged; a node without root holds "
                         "the nearest valid node's value)",
            "u_star_it_stderr": "standard error of u_star_it over the seeds",
            "u_star_ft": f"titanflux.physics.thresholds.fluid_threshold with the {env.name} preset (Shao & Lu form, "
                         f"gamma = {env.gamma_shao_lu:.6g} N/m; independent of beta, physics.md 10.1)",
            "C": "titanflux.saltation.flux_coefficient: C = c_L/c_v from <Dv> = c_v u*it and "
                 "L = c_L u*it (u*it + u*)/g fitted to steady states (flag 4: fit incomplete or not converged; a "
                 "node without fit, e.g. suspension-dominated, holds the nearest fitted node's value at its beta)",
            "flag": "bit flags: " + "; ".join(f"{k} = {v}" for k, v in TABLE_FLAGS.items()),
        },
    )
    return table


#: Default sweep grids per planet preset: grain diameters [m] and splash cohesion [N/m] (None: d only, at the
#: preset's beta). Titan: 50 um - 2 mm and 0 - 50 mN/m around the preset (250 um, 20 mN/m); Earth: loose quartz
#: sand 60 um - 2 mm (the range of the Figure S4 wind-tunnel markers).
DEFAULT_GRIDS = {
    "titan": (tuple(x * 1e-6 for x in (50, 70, 100, 140, 200, 250, 300, 400, 500, 700, 1000, 1400, 2000)),
              (0.0, 0.005, 0.010, 0.020, 0.035, 0.050)),
    "earth": (tuple(x * 1e-6 for x in (60, 80, 100, 140, 200, 250, 320, 400, 475, 550, 650, 800, 1000, 1400, 2000)),
              None),
}
__all__.append("DEFAULT_GRIDS")
