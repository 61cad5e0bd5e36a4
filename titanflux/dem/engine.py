"""The DEM system: checked state arrays, time step, bonds and the run loop (supplement S2).

:class:`System` holds the grains, their bonds and contacts, checks every input before the compiled kernels
(:mod:`titanflux.dem.kernels`) see it, chooses the time step from the contact stiffness and the smallest
mass, and turns the kernels' status codes into clear Python errors. docs/physics.md, "DEM of granular
splash (S2)", describes the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from titanflux.dem import kernels
from titanflux.dem.params import DEMParameters, critical_time_step
from titanflux.physics.bonds import bond_stiffness

__all__ = ["System", "DEMRunError", "EnergyGrowthError", "NonFiniteStateError", "EnergyBudget", "pair_diameter"]


class DEMRunError(RuntimeError):
    """A DEM run that had to stop (the message names the step and the grain)."""


class EnergyGrowthError(DEMRunError):
    """The energy balance grew beyond the tolerance: the run is numerically unstable."""


class NonFiniteStateError(DEMRunError):
    """A position, velocity or energy became NaN or infinite."""


def pair_diameter(d_i, d_j):
    """Contact diameter of a pair, the harmonic mean 2 d_i d_j/(d_i + d_j) [m] (equal grains: d)."""
    d_i = np.asarray(d_i, dtype=np.float64)
    d_j = np.asarray(d_j, dtype=np.float64)
    return 2.0 * d_i * d_j / (d_i + d_j)


@dataclass(frozen=True)
class EnergyBudget:
    """Energy accounting of a run [J] (computed every step in compiled code).

    Attributes
    ----------
    kinetic : float
        Kinetic energy (translation and rotation) of the grains still simulated, plus that of grains
        removed in flight, at their removal.
    elastic : float
        Energy stored in contact and bond springs now.
    dissipated : float
        Cumulative energy dissipated by dashpots, Coulomb slip (and preparation damping).
    bond : float
        Cumulative elastic energy released by broken bonds.
    potential_change : float
        Change of gravitational potential energy since the start.
    input : float
        Reference energy the balance is measured against (the impactor's kinetic energy in a splash).
    balance_error : float
        Change of the total (kinetic + elastic + potential + dissipated + bond) since the start [J];
        zero for exact bookkeeping.
    """

    kinetic: float
    elastic: float
    dissipated: float
    bond: float
    potential_change: float
    input: float
    balance_error: float

    def as_dict(self) -> dict:
        """Plain dict of the fields."""
        return dict(self.__dict__)


def _float_array(name, value, shape=None) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def _positive(name, value) -> float:
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


class System:
    """Spheres in a box periodic in x and y with a floor at z = 0, with contact bonds (supplement S2).

    Parameters
    ----------
    x : array_like, shape (N, 3)
        Positions [m]; x in [0, Lx), y in [0, Ly), z >= 0.
    rad : array_like, shape (N,)
        Radii [m], > 0.
    rho_p : float
        Grain density [kg m-3].
    box : (float, float)
        Lx, Ly [m].
    E : float
        Effective modulus [Pa], > 0; stiffness ``k_n = pi E d_c/4`` (physics.bonds.bond_stiffness).
    g : float
        Gravity [m s-2], >= 0.
    params : DEMParameters
        Contact parameters.
    v, w : array_like, shape (N, 3), optional
        Velocities [m/s] and angular velocities [rad/s] (default 0).
    bonds : (i, j, strength) or None
        Bonded pairs (int arrays i, j) and their strengths F_phi [N] (>= 0); the reference length is the
        distance now; an optional 4th item gives the shear histories (B, 3) [m] and a 5th the reference
        lengths [m].
    contacts : (i, j, hist) or None
        Tangential spring histories [m] of existing contacts (from a relaxed bed).
    wall_hist : array_like, shape (N, 3), optional
        Floor contact histories [m].
    fixed : array_like of bool, optional
        Grains that move with their given velocity whatever the forces (boundary or test drivers).
    dt : float, optional
        Time step [s]; default ``params.safety`` x the critical step. A value above the critical step is
        an error.
    overlap_tolerance : float
        Largest initial overlap allowed, as a fraction of the smaller diameter of the pair (default 0.01).
    damp_global : float
        Background viscous damping rate [1/s] (bed preparation only; 0 in splash runs).
    """

    def __init__(self, x, rad, rho_p, box, *, E, g, params=DEMParameters(), v=None, w=None, bonds=None,
                 contacts=None, wall_hist=None, fixed=None, dt=None, overlap_tolerance=0.01,
                 damp_global=0.0, zcell=None):
        if not isinstance(params, DEMParameters):
            raise ValueError(f"params must be a DEMParameters, got {params!r}")
        self.params = params
        self.rad = _float_array("rad", rad)
        if self.rad.ndim != 1 or self.rad.size == 0:
            raise ValueError(f"rad must be a non-empty 1-D array, got shape {self.rad.shape}")
        if np.any(self.rad <= 0):
            raise ValueError(f"rad must be > 0, got a minimum of {self.rad.min()!r}")
        n = self.rad.size
        self.x = _float_array("x", x, (n, 3))
        self.v = np.zeros((n, 3)) if v is None else _float_array("v", v, (n, 3))
        self.w = np.zeros((n, 3)) if w is None else _float_array("w", w, (n, 3))
        self.rho_p = _positive("rho_p", rho_p)
        self.E = _positive("E", E)
        if not (isinstance(g, (int, float)) and math.isfinite(g) and g >= 0):
            raise ValueError(f"g must be a finite number >= 0, got {g!r}")
        self.g = float(g)
        Lx, Ly = box
        self.Lx = _positive("box Lx", Lx)
        self.Ly = _positive("box Ly", Ly)
        if not (isinstance(damp_global, (int, float)) and math.isfinite(damp_global) and damp_global >= 0):
            raise ValueError(f"damp_global must be a finite number >= 0, got {damp_global!r}")
        self.damp_global = float(damp_global)
        if np.any((self.x[:, 0] < 0) | (self.x[:, 0] >= self.Lx) | (self.x[:, 1] < 0) | (self.x[:, 1] >= self.Ly)):
            bad = int(np.nonzero((self.x[:, 0] < 0) | (self.x[:, 0] >= self.Lx) | (self.x[:, 1] < 0)
                                 | (self.x[:, 1] >= self.Ly))[0][0])
            raise ValueError(f"x: grain {bad} at {self.x[bad].tolist()} lies outside the box [0, {self.Lx}) x [0, {self.Ly})")
        if np.any(self.x[:, 2] < 0):
            bad = int(np.argmin(self.x[:, 2]))
            raise ValueError(f"x: grain {bad} lies below the floor (z = {self.x[bad, 2]!r} < 0)")
        self.mass = self.rho_p * (4.0 / 3.0) * math.pi * self.rad**3
        self.inertia = 0.4 * self.mass * self.rad**2
        self.active = np.ones(n, dtype=np.bool_)
        self.fixed = np.zeros(n, dtype=np.bool_) if fixed is None else np.asarray(fixed, dtype=np.bool_).copy()
        if self.fixed.shape != (n,):
            raise ValueError(f"fixed must have shape ({n},), got {self.fixed.shape}")
        self.zcell = float(zcell) if zcell is not None else float(max(self.x[:, 2].max() + 4 * self.rad.max(), 8 * self.rad.max()))
        self.skin = params.skin * 2.0 * float(self.rad.mean())
        self._check_overlaps(overlap_tolerance)
        self._set_bonds(bonds)
        self._set_time_step(dt)
        self.f = np.zeros((n, 3))
        self.tq = np.zeros((n, 3))
        self.wall_hist = np.zeros((n, 3)) if wall_hist is None else _float_array("wall_hist", wall_hist, (n, 3))
        self.ncont = np.zeros(n, dtype=np.int64)
        self.ncont_prev = np.zeros(n, dtype=np.int64)
        self.v_lift = np.full((n, 3), np.nan)
        self.lift_step = np.full(n, -1, dtype=np.int64)
        self.acc = np.zeros(kernels.N_ACC)
        self.step = 0
        self.escaped_energy = 0.0
        self.status = np.zeros(3, dtype=np.int64)
        self._allocate_neighbours(max(1024, 16 * n))
        self.rebuild()
        if contacts is not None:
            self._set_contact_histories(*contacts)
        self.compute_forces(initial=True)
        self.ncont_prev[:] = self.ncont
        self.e_start = self.total_energy()
        self.e_ref = self.e_start
        self.e_scale = None

    # ------------------------------------------------------------------ set-up
    def _check_overlaps(self, tol: float) -> None:
        from scipy.spatial import cKDTree  # noqa: PLC0415 (set-up only)

        box = np.array([self.Lx, self.Ly, max(self.x[:, 2].max(), 1.0) * 4 + 1.0])
        tree = cKDTree(self.x, boxsize=box)
        pairs = tree.query_pairs(2.0 * self.rad.max(), output_type="ndarray")
        if pairs.size == 0:
            return
        i, j = pairs[:, 0], pairs[:, 1]
        d = self.x[j] - self.x[i]
        d[:, 0] -= self.Lx * np.round(d[:, 0] / self.Lx)
        d[:, 1] -= self.Ly * np.round(d[:, 1] / self.Ly)
        r = np.sqrt((d * d).sum(axis=1))
        frac = (self.rad[i] + self.rad[j] - r) / (2.0 * np.minimum(self.rad[i], self.rad[j]))
        k = int(np.argmax(frac))
        if frac[k] > tol:
            raise ValueError(
                f"x: grains {int(i[k])} and {int(j[k])} overlap by {frac[k]:.3g} of the smaller diameter "
                f"(more than overlap_tolerance = {tol:g}); separate them before the run"
            )

    def _set_bonds(self, bonds) -> None:
        n = self.rad.size
        if bonds is None:
            bi = np.zeros(0, dtype=np.int64)
            bj = np.zeros(0, dtype=np.int64)
            strength = np.zeros(0)
            hist = np.zeros((0, 3))
            r0 = None
        else:
            bi = np.asarray(bonds[0], dtype=np.int64)
            bj = np.asarray(bonds[1], dtype=np.int64)
            strength = _float_array("bond strength", bonds[2])
            if strength.ndim == 0:
                strength = np.full(bi.shape, float(strength))
            hist = np.zeros((bi.size, 3)) if len(bonds) < 4 or bonds[3] is None else _float_array("bond history", bonds[3], (bi.size, 3))
            r0 = None if len(bonds) < 5 or bonds[4] is None else _float_array("bond r0", bonds[4], (bi.size,))
            if not (bi.shape == bj.shape == strength.shape and bi.ndim == 1):
                raise ValueError("bonds: i, j and strength must be 1-D arrays of one length")
            if bi.size and (bi.min() < 0 or bj.min() < 0 or bi.max() >= n or bj.max() >= n or np.any(bi == bj)):
                raise ValueError(f"bonds: grain indices must lie in [0, {n}) and differ")
            if np.any(strength < 0):
                raise ValueError(f"bond strength F_phi must be >= 0 N, got a minimum of {strength.min()!r}")
        lo, hi = np.minimum(bi, bj), np.maximum(bi, bj)
        self.b_i, self.b_j = lo, hi
        nb = lo.size
        d = self.x[hi] - self.x[lo]
        d[:, 0] -= self.Lx * np.round(d[:, 0] / self.Lx)
        d[:, 1] -= self.Ly * np.round(d[:, 1] / self.Ly)
        self.b_r0 = np.sqrt((d * d).sum(axis=1)) if r0 is None else r0
        dc = pair_diameter(2 * self.rad[lo], 2 * self.rad[hi])
        self.b_kn = np.asarray(bond_stiffness(dc, self.E), dtype=np.float64).reshape(nb) if nb else np.zeros(0)
        meff = self.mass[lo] * self.mass[hi] / (self.mass[lo] + self.mass[hi]) if nb else np.zeros(0)
        p = self.params
        self.b_gn = 2.0 * p.zeta_n * np.sqrt(meff * self.b_kn)
        self.b_gt = 2.0 * p.zeta_t * np.sqrt(meff * self.b_kn / p.kstar)
        r_pair = 0.25 * dc  # r_i r_j/(r_i + r_j), exactly (power-of-two scaling)
        self.b_gtw = p.twist_damping * self.b_gt * r_pair**2
        self.b_F = strength.astype(np.float64)
        self.b_hist = hist.copy()
        self.b_state = np.zeros(nb, dtype=np.int8)
        self.b_step = np.full(nb, -1, dtype=np.int64)
        # bonds of zero strength are broken from the start (a loose contact)
        self.b_state[self.b_F <= 0] = kernels.BOND_BROKEN_TENSION
        # per-grain bond adjacency (CSR)
        ends = np.concatenate([lo, hi])
        other = np.concatenate([hi, lo])
        ids = np.concatenate([np.arange(nb), np.arange(nb)])
        order = np.argsort(ends, kind="stable")
        self.bp_other = other[order].astype(np.int64)
        self.bp_id = ids[order].astype(np.int64)
        self.bp_start = np.zeros(n + 1, dtype=np.int64)
        np.add.at(self.bp_start, ends + 1, 1)
        self.bp_start = np.cumsum(self.bp_start)

    def _set_time_step(self, dt) -> None:
        p = self.params
        m_min = float(self.mass.min())
        k_max = float(bond_stiffness(2.0 * float(self.rad.max()), self.E))
        self.dt_critical = critical_time_step(m_min, k_max, p.zeta_n, p.kstar)
        if dt is None:
            self.dt = p.safety * self.dt_critical
            self.dt_safety = p.safety
        else:
            dt = _positive("dt", dt)
            if dt > self.dt_critical:
                raise ValueError(
                    f"dt = {dt:.4g} s exceeds the stability limit {self.dt_critical:.4g} s of the stiffest, lightest "
                    f"contact (k_n = {k_max:.4g} N/m, m_min = {m_min:.4g} kg)"
                )
            self.dt = dt
            self.dt_safety = dt / self.dt_critical

    def _allocate_neighbours(self, cap: int) -> None:
        n = self.rad.size
        self.nb_start = np.zeros(n + 1, dtype=np.int64)
        self.nb_j = np.zeros(cap, dtype=np.int64)
        self.nb_hist = np.zeros((cap, 3))
        self.nb_bond = np.full(cap, -1, dtype=np.int64)
        self.nb_kn = np.zeros(cap)
        self.nb_gn = np.zeros(cap)
        self.nb_gt = np.zeros(cap)
        self.old_start = np.zeros(n + 1, dtype=np.int64)
        self.old_j = np.zeros(cap, dtype=np.int64)
        self.old_hist = np.zeros((cap, 3))
        self.x_ref = self.x.copy()

    def _grow_neighbours(self, need: int) -> None:
        keep = (self.nb_start.copy(), self.nb_j.copy(), self.nb_hist.copy(), self.nb_bond.copy(),
                self.nb_kn.copy(), self.nb_gn.copy(), self.nb_gt.copy())
        xref = self.x_ref.copy()
        self._allocate_neighbours(int(1.5 * need) + 64)
        m = int(keep[0][-1])
        self.nb_start[:] = keep[0]
        for dst, src in zip((self.nb_j, self.nb_hist, self.nb_bond, self.nb_kn, self.nb_gn, self.nb_gt), keep[1:]):
            dst[:m] = src[:m]
        self.x_ref[:] = xref

    def rebuild(self) -> None:
        """Rebuild the neighbour list now (keeping the tangential histories)."""
        while True:
            n = self.rad.size
            self.old_start[:] = self.nb_start
            m = int(self.nb_start[n])
            self.old_j[:m] = self.nb_j[:m]
            self.old_hist[:m] = self.nb_hist[:m]
            p = self.params
            got = kernels.build_neighbours(
                self.x, self.rad, self.mass, self.active, self.Lx, self.Ly, self.zcell, self.skin, self.E,
                p.zeta_n, p.zeta_t, p.kstar, self.bp_start, self.bp_other, self.bp_id,
                self.old_start, self.old_j, self.old_hist,
                self.nb_start, self.nb_j, self.nb_hist, self.nb_bond, self.nb_kn, self.nb_gn, self.nb_gt)
            if got >= 0:
                self.x_ref[:] = self.x
                return
            old = (self.old_start.copy(), self.old_j.copy(), self.old_hist.copy())
            self._allocate_neighbours(int(1.5 * -got) + 64)
            self.nb_start[:] = old[0]
            mo = int(old[0][-1])
            self.nb_j[:mo] = old[1][:mo]
            self.nb_hist[:mo] = old[2][:mo]

    def _set_contact_histories(self, ci, cj, hist) -> None:
        ci = np.asarray(ci, dtype=np.int64)
        cj = np.asarray(cj, dtype=np.int64)
        hist = _float_array("contact history", hist, (ci.size, 3))
        lo, hi = np.minimum(ci, cj), np.maximum(ci, cj)
        for a, b, h in zip(lo, hi, hist):
            s, e = self.nb_start[a], self.nb_start[a + 1]
            hit = np.nonzero(self.nb_j[s:e] == b)[0]
            if hit.size:
                self.nb_hist[s + hit[0]] = h

    def compute_forces(self, initial: bool = False) -> None:
        """Evaluate the forces at the current state (``initial``: without advancing any history)."""
        p = self.params
        kernels.compute_forces(
            self.x, self.v, self.w, self.f, self.tq, self.rad, self.mass, self.inertia, self.active, self.Lx,
            self.Ly, self.g, p.friction, p.kstar, self.E, p.zeta_n, p.zeta_t,
            self.nb_start, self.nb_j, self.nb_hist, self.nb_bond, self.nb_kn, self.nb_gn, self.nb_gt,
            self.b_r0, self.b_F, self.b_hist, self.b_state, self.b_kn, self.b_gn, self.b_gt, self.b_gtw,
            self.b_step, p.rule_code, p.after_break_code, self.wall_hist, self.damp_global,
            0.0 if initial else self.dt, self.step, self.ncont, self.acc)
        ke, pe = kernels.kinetic_potential_energy(self.x, self.v, self.w, self.mass, self.inertia, self.active, self.g)
        self.acc[kernels.ACC_KINETIC] = ke
        self.acc[kernels.ACC_POTENTIAL] = pe

    # ------------------------------------------------------------------ running
    def total_energy(self) -> float:
        """KE + PE + elastic + dissipated + bond released + energy carried off by removed grains [J]."""
        a = self.acc
        return float(a[kernels.ACC_KINETIC] + a[kernels.ACC_POTENTIAL] + a[kernels.ACC_ELASTIC]
                     + a[kernels.ACC_DISSIPATED] + a[kernels.ACC_BOND] + self.escaped_energy)

    def set_energy_scale(self, scale: float | None) -> None:
        """Energy [J] the growth tolerance ``params.energy_tolerance`` refers to (None: no growth check)."""
        self.e_scale = scale

    def run(self, nsteps: int, *, check_every: int = 200) -> None:
        """Advance ``nsteps`` steps.

        Raises
        ------
        EnergyGrowthError
            The energy balance grew by more than ``params.energy_tolerance`` x the energy scale.
        NonFiniteStateError
            A NaN or infinite value appeared.
        """
        if not (isinstance(nsteps, (int, np.integer)) and nsteps >= 0):
            raise ValueError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        p = self.params
        e_tol = math.inf if self.e_scale is None else p.energy_tolerance * self.e_scale
        left = int(nsteps)
        while left > 0:
            self.status[:] = 0
            e_ref = self.e_ref - self.escaped_energy
            done = kernels.run_steps(
                left, self.step, self.dt, self.x, self.v, self.w, self.f, self.tq, self.rad, self.mass,
                self.inertia, self.active, self.fixed, self.Lx, self.Ly, self.zcell, self.skin, self.g,
                p.friction, p.kstar, self.E, p.zeta_n, p.zeta_t, self.x_ref, self.bp_start, self.bp_other,
                self.bp_id, self.nb_start, self.nb_j, self.nb_hist, self.nb_bond, self.nb_kn, self.nb_gn,
                self.nb_gt, self.old_start, self.old_j, self.old_hist, self.b_r0, self.b_F, self.b_hist,
                self.b_state, self.b_kn, self.b_gn, self.b_gt, self.b_gtw, self.b_step, p.rule_code,
                p.after_break_code, self.wall_hist, self.damp_global, self.ncont, self.ncont_prev, self.v_lift, self.lift_step, self.acc, e_ref,
                e_tol, int(check_every), self.status)
            self.step += int(done)
            left -= int(done)
            code = int(self.status[0])
            if code == kernels.STATUS_OK:
                continue
            if code == kernels.STATUS_NEIGHBOUR_FULL:
                self._grow_neighbours(int(self.status[2]))
                continue
            grain = int(self.status[2])
            where = f"at step {int(self.status[1])} (t = {int(self.status[1]) * self.dt:.4g} s), grain {grain}"
            if code == kernels.STATUS_NONFINITE:
                raise NonFiniteStateError(f"DEM state became non-finite {where}")
            raise EnergyGrowthError(
                f"DEM energy grew by {self.total_energy() - e_ref:.3g} J (> {e_tol:.3g} J) {where} "
                f"(speed {float(np.linalg.norm(self.v[grain])):.3g} m/s): the run is unstable; reduce dt "
                f"(now {self.dt:.3g} s, {self.dt_safety:.3g} of the critical step)"
            )

    def deactivate(self, idx) -> None:
        """Remove grains from the simulation (ejecta that left), booking the energy they carry off."""
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        if idx.size == 0:
            return
        m = self.mass[idx]
        ke = 0.5 * m * (self.v[idx] ** 2).sum(axis=1) + 0.5 * self.inertia[idx] * (self.w[idx] ** 2).sum(axis=1)
        pe = m * self.g * self.x[idx, 2]
        self.escaped_ke = getattr(self, "escaped_ke", 0.0) + float(ke.sum())
        self.escaped_energy += float(ke.sum() + pe.sum())
        self.active[idx] = False
        self.rebuild()
        self.compute_forces(initial=True)

    # ------------------------------------------------------------------ results
    @property
    def bonds_broken(self) -> tuple[int, int]:
        """(broken in tension, broken in shear) during this system's runs."""
        return int(self.acc[kernels.ACC_BREAK_T]), int(self.acc[kernels.ACC_BREAK_S])

    def energy_budget(self, input_energy: float, potential_start: float) -> EnergyBudget:
        """The energy accounting now (see :class:`EnergyBudget`)."""
        a = self.acc
        pe_now = float(a[kernels.ACC_POTENTIAL])
        pe_escaped = self.escaped_energy - getattr(self, "escaped_ke", 0.0)
        return EnergyBudget(
            kinetic=float(a[kernels.ACC_KINETIC]) + getattr(self, "escaped_ke", 0.0),
            elastic=float(a[kernels.ACC_ELASTIC]),
            dissipated=float(a[kernels.ACC_DISSIPATED]),
            bond=float(a[kernels.ACC_BOND]),
            potential_change=pe_now + pe_escaped - potential_start,
            input=float(input_energy),
            balance_error=self.total_energy() - self.e_start,
        )

    def contact_list(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(i, j, history) of the neighbour entries that are touching, unbonded contacts now."""
        n = self.rad.size
        ii = np.repeat(np.arange(n), np.diff(self.nb_start))
        m = int(self.nb_start[n])
        jj = self.nb_j[:m]
        hist = self.nb_hist[:m]
        d = self.x[jj] - self.x[ii]
        d[:, 0] -= self.Lx * np.round(d[:, 0] / self.Lx)
        d[:, 1] -= self.Ly * np.round(d[:, 1] / self.Ly)
        r = np.sqrt((d * d).sum(axis=1))
        bid = self.nb_bond[:m]
        intact = np.zeros(m, dtype=bool)
        has = bid >= 0
        intact[has] = self.b_state[bid[has]] == kernels.BOND_INTACT
        touch = (r < self.rad[ii] + self.rad[jj]) & ~intact
        return ii[touch], jj[touch], hist[touch].copy()
