"""Compiled (numba) kernels of the bonded-particle DEM (supplement S2; docs/physics.md, "DEM of granular splash").

Everything that runs once per time step lives here: the cell-list neighbour search, the contact and bond
forces with their energy accounting, and the velocity-Verlet integrator. The Python side
(:mod:`titanflux.dem.engine`) checks every input before any of these functions runs, so the kernels
themselves do no argument checking; they report run-time failures (a non-finite state, energy that grows,
a full neighbour list) through integer status codes.

Conventions
-----------
- SI units. ``x`` positions [m], ``v`` velocities [m/s], ``w`` angular velocities [rad/s].
- The box is periodic in x (``0 <= x < Lx``) and y (``0 <= y < Ly``); a frictional floor lies at z = 0; the
  top is open.
- Pair (i, j) with unit normal ``n = (x_j - x_i)/|x_j - x_i|`` (minimum image). ``vc`` is the velocity of
  j's surface relative to i's surface at the contact point; the tangential history ``xi`` is the
  displacement of j relative to i accumulated in the tangent plane (incremental spring, Cundall & Strack
  1979). Forces are computed on j and applied with the opposite sign to i.
- Normal force magnitude ``Fn`` is positive in compression (repulsive). A contact bond (Potyondy & Cundall
  2004) is a pair of linear springs with reference length ``r0`` (the distance when it was made) that also
  act in tension: normal spring force ``kn (r0 - r)``, shear spring ``-ks xi`` without a Coulomb cap.

This module is long because the force loop, the cell lists and the integrator share compiled helpers that
numba inlines best from one module; each function is short.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: fast-math flags: FMA contraction, reciprocal and approximate functions, no signed zeros; NaN and
#: infinity semantics are kept (the finiteness checks rely on them), and so is the order of additions
#: (results do not depend on the compiler's reassociation). Same build, same machine: bit-identical runs.
_FM = {"nsz", "arcp", "contract", "afn"}

#: status codes returned by :func:`run_steps`
STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_ENERGY_GROWTH = 2
STATUS_NEIGHBOUR_FULL = 3

#: bond break rules (codes used by the kernel; names in :data:`titanflux.dem.params.BREAK_RULES`)
RULE_INDEPENDENT = 0
RULE_LINEAR_SUM = 1

#: what a compressed pair keeps of a bond that has just broken (names in titanflux.dem.params.AFTER_BREAK)
AFTER_BREAK_KEEP = 0
AFTER_BREAK_RESET = 1

#: bond states
BOND_INTACT = 0
BOND_BROKEN_TENSION = 1
BOND_BROKEN_SHEAR = 2

#: indices of the energy accumulator array ``acc`` (all [J] except the counters)
ACC_ELASTIC = 0  # elastic energy stored in contact and bond springs now
ACC_DISSIPATED = 1  # cumulative: dashpots, Coulomb slip, global (preparation) damping
ACC_BOND = 2  # cumulative: elastic energy released by broken bonds
ACC_KINETIC = 3  # kinetic energy now (translation + rotation), active grains
ACC_POTENTIAL = 4  # gravitational potential energy now, m g z of active grains
ACC_BREAK_T = 5  # number of bonds broken in tension (cumulative)
ACC_BREAK_S = 6  # number of bonds broken in shear (cumulative)
ACC_REBUILDS = 7  # number of neighbour-list builds (cumulative)
N_ACC = 8


@njit(cache=True, nogil=True, fastmath=_FM)
def _min_image(d, L):
    if d > 0.5 * L:
        return d - L
    if d < -0.5 * L:
        return d + L
    return d


@njit(cache=True, nogil=True, fastmath=_FM)
def pair_diameter(ri, rj):
    """Contact diameter of a pair, the harmonic mean 2 d_i d_j/(d_i + d_j) = 4 r_i r_j/(r_i + r_j) [m]."""
    return 4.0 * ri * rj / (ri + rj)


@njit(cache=True, nogil=True, inline="always", fastmath=_FM)
def _bin_cells(x, rad, active, Lx, Ly, zcell, skin):
    """Cell list of the active grains: cells at least ``2 r_max + skin`` wide; grains above the top layer
    go into it. Returns ``(head, nxt, cx, cy, cz, ncx, ncy, ncz)`` (linked lists per cell)."""
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        if active[i] and rad[i] > rmax:
            rmax = rad[i]
    cut = 2.0 * rmax + skin
    ncx = max(1, int(Lx / cut))
    ncy = max(1, int(Ly / cut))
    ncz = max(1, int(zcell / cut))
    csx = Lx / ncx
    csy = Ly / ncy
    csz = zcell / ncz
    head = -np.ones(ncx * ncy * ncz, dtype=np.int64)
    nxt = -np.ones(n, dtype=np.int64)
    cx = np.zeros(n, dtype=np.int64)
    cy = np.zeros(n, dtype=np.int64)
    cz = np.zeros(n, dtype=np.int64)
    for i in range(n):
        if not active[i]:
            continue
        a = min(ncx - 1, max(0, int(x[i, 0] / csx)))
        b = min(ncy - 1, max(0, int(x[i, 1] / csy)))
        c = min(ncz - 1, max(0, int(x[i, 2] / csz)))
        cx[i] = a
        cy[i] = b
        cz[i] = c
        cell = (c * ncy + b) * ncx + a
        nxt[i] = head[cell]
        head[cell] = i
    return head, nxt, cx, cy, cz, ncx, ncy, ncz


@njit(cache=True, nogil=True, inline="always")
def _push(cand, ncand, j):
    """Append ``j`` to the growable candidate buffer; returns the (possibly new) buffer."""
    if ncand == cand.shape[0]:
        bigger = np.empty(2 * ncand, dtype=np.int64)
        bigger[:ncand] = cand
        cand = bigger
    cand[ncand] = j
    return cand


@njit(cache=True, nogil=True, inline="always", fastmath=_FM)
def _candidates(i, x, rad, active, Lx, Ly, skin, head, nxt, cx, cy, cz, ncx, ncy, ncz, bp_start, bp_other, cand,
                offx, offy):
    """Partners ``j > i`` of grain ``i`` closer than ``r_i + r_j + skin`` in the adjacent cells, plus its
    bonded partners whatever their distance, sorted (the list does not depend on the traversal order).
    ``offx``, ``offy`` are work space of 3 integers each. Returns ``(sorted candidates, buffer)``."""
    # distinct neighbour cell offsets along each axis (fewer than 3 cells: no duplicates)
    nox = min(3, ncx)
    noy = min(3, ncy)
    for q in range(nox):
        offx[q] = (cx[i] + q - 1) % ncx if ncx >= 3 else q
    for q in range(noy):
        offy[q] = (cy[i] + q - 1) % ncy if ncy >= 3 else q
    ncand = 0
    for c in range(max(0, cz[i] - 1), min(ncz, cz[i] + 2)):
        for qb in range(noy):
            for qa in range(nox):
                j = head[(c * ncy + offy[qb]) * ncx + offx[qa]]
                while j >= 0:
                    if j > i:
                        dx = _min_image(x[j, 0] - x[i, 0], Lx)
                        dy = _min_image(x[j, 1] - x[i, 1], Ly)
                        dz = x[j, 2] - x[i, 2]
                        lim = rad[i] + rad[j] + skin
                        if dx * dx + dy * dy + dz * dz < lim * lim:
                            cand = _push(cand, ncand, j)
                            ncand += 1
                    j = nxt[j]
    for q in range(bp_start[i], bp_start[i + 1]):
        j = bp_other[q]
        if j > i and active[j]:
            found = False
            for s in range(ncand):
                if cand[s] == j:
                    found = True
                    break
            if not found:
                cand = _push(cand, ncand, j)
                ncand += 1
    return np.sort(cand[:ncand]), cand


@njit(cache=True, nogil=True, inline="always", fastmath=_FM)
def _write_entry(m, i, j, rad, mass, E, zeta_n, zeta_t, kstar, bp_start, bp_other, bp_id, old_start, old_j,
                 old_hist, nb_j, nb_hist, nb_bond, nb_kn, nb_gn, nb_gt):
    """Neighbour entry ``m`` = pair (i, j): its bond id, constants and the tangential history it had."""
    nb_j[m] = j
    bid = -1
    for q in range(bp_start[i], bp_start[i + 1]):
        if bp_other[q] == j:
            bid = bp_id[q]
            break
    nb_bond[m] = bid
    kn = 0.25 * math.pi * E * pair_diameter(rad[i], rad[j])
    meff = mass[i] * mass[j] / (mass[i] + mass[j])
    nb_kn[m] = kn
    nb_gn[m] = 2.0 * zeta_n * math.sqrt(meff * kn)
    nb_gt[m] = 2.0 * zeta_t * math.sqrt(meff * kn / kstar)
    nb_hist[m, 0] = 0.0
    nb_hist[m, 1] = 0.0
    nb_hist[m, 2] = 0.0
    for q in range(old_start[i], old_start[i + 1]):
        if old_j[q] == j:
            nb_hist[m, 0] = old_hist[q, 0]
            nb_hist[m, 1] = old_hist[q, 1]
            nb_hist[m, 2] = old_hist[q, 2]
            break


@njit(cache=True, nogil=True, fastmath=_FM)
def build_neighbours(x, rad, mass, active, Lx, Ly, zcell, skin, E, zeta_n, zeta_t, kstar,
                     bp_start, bp_other, bp_id,
                     old_start, old_j, old_hist,
                     nb_start, nb_j, nb_hist, nb_bond, nb_kn, nb_gn, nb_gt):
    """Half neighbour list (j > i) from a cell list; transfers tangential histories from the old list.

    Cells are at least ``2 r_max + skin`` wide, so every pair closer than ``r_i + r_j + skin`` lies in
    adjacent cells. Grains above the top cell layer are binned into it (clamping only adds candidates).
    Per-entry constants: ``kn = pi E d_c/4`` (the bond law of supplement S1 with the pair diameter
    ``d_c``, :func:`pair_diameter`), dashpots ``g = 2 zeta sqrt(m_eff k)``.

    Returns
    -------
    int
        Number of entries written, or ``-needed`` if ``nb_j`` is too small.
    """
    n = x.shape[0]
    head, nxt, cx, cy, cz, ncx, ncy, ncz = _bin_cells(x, rad, active, Lx, Ly, zcell, skin)
    cap = nb_j.shape[0]
    m = 0
    need = 0
    cand = np.empty(64, dtype=np.int64)
    offx = np.empty(3, dtype=np.int64)
    offy = np.empty(3, dtype=np.int64)
    for i in range(n):
        nb_start[i] = m
        if not active[i]:
            continue
        cs, cand = _candidates(i, x, rad, active, Lx, Ly, skin, head, nxt, cx, cy, cz, ncx, ncy, ncz,
                               bp_start, bp_other, cand, offx, offy)
        for s in range(cs.shape[0]):
            if m >= cap:
                need += 1
                continue
            _write_entry(m, i, cs[s], rad, mass, E, zeta_n, zeta_t, kstar, bp_start, bp_other, bp_id,
                         old_start, old_j, old_hist, nb_j, nb_hist, nb_bond, nb_kn, nb_gn, nb_gt)
            m += 1
    nb_start[n] = m
    if need > 0:
        return -(m + need)
    return m


@njit(cache=True, nogil=True, inline="always", fastmath=_FM)
def _tangent_update(H, k, nx, ny, nz, vtx, vty, vtz, dt):
    """Rotate history row ``H[k]`` onto the current tangent plane (keeping its length) and add ``vt dt``."""
    h0 = H[k, 0]
    h1 = H[k, 1]
    h2 = H[k, 2]
    hn = h0 * nx + h1 * ny + h2 * nz
    old = h0 * h0 + h1 * h1 + h2 * h2
    if hn * hn > 1e-16 * old:
        h0 -= hn * nx
        h1 -= hn * ny
        h2 -= hn * nz
        new = h0 * h0 + h1 * h1 + h2 * h2
        if new > 0.0:
            sc = math.sqrt(old / new)
            h0 *= sc
            h1 *= sc
            h2 *= sc
    H[k, 0] = h0 + vtx * dt
    H[k, 1] = h1 + vty * dt
    H[k, 2] = h2 + vtz * dt


@njit(cache=True, nogil=True, inline="always", fastmath=_FM)
def _apply_pair(f, tq, i, j, ri, rj, nx, ny, nz, Fn, Ftx, Fty, Ftz):
    """Add the pair force (on j: Fn n + Ft; on i: the opposite) and the torques of Ft."""
    fx = Fn * nx + Ftx
    fy = Fn * ny + Fty
    fz = Fn * nz + Ftz
    f[j, 0] += fx
    f[j, 1] += fy
    f[j, 2] += fz
    f[i, 0] -= fx
    f[i, 1] -= fy
    f[i, 2] -= fz
    # torque on i: (ri n) x (-Ft); on j: (-rj n) x Ft
    cxv = ny * Ftz - nz * Fty
    cyv = nz * Ftx - nx * Ftz
    czv = nx * Fty - ny * Ftx
    tq[i, 0] -= ri * cxv
    tq[i, 1] -= ri * cyv
    tq[i, 2] -= ri * czv
    tq[j, 0] -= rj * cxv
    tq[j, 1] -= rj * cyv
    tq[j, 2] -= rj * czv


@njit(cache=True, nogil=True, inline="always", fastmath=_FM)
def _twist_dashpot(tq, w, i, j, nx, ny, nz, gtw, dt):
    """Optional bond twist dashpot on the relative spin about the axis (LAMMPS bpm/rotational's gamma_t = 2 gtw);
    adds its torques and returns the energy it dissipates this step [J]."""
    dwn = (w[j, 0] - w[i, 0]) * nx + (w[j, 1] - w[i, 1]) * ny + (w[j, 2] - w[i, 2]) * nz
    T = gtw * dwn
    tq[i, 0] += T * nx
    tq[i, 1] += T * ny
    tq[i, 2] += T * nz
    tq[j, 0] -= T * nx
    tq[j, 1] -= T * ny
    tq[j, 2] -= T * nz
    return gtw * dwn * dwn * dt


@njit(cache=True, nogil=True, fastmath=_FM)
def compute_forces(x, v, w, f, tq, rad, mass, inertia, active, Lx, Ly, g, mu, kstar, E, zeta_n, zeta_t,
                   nb_start, nb_j, nb_hist, nb_bond, nb_kn, nb_gn, nb_gt,
                   b_r0, b_F, b_hist, b_state, b_kn, b_gn, b_gt, b_gtw, b_step, rule, after_break,
                   wall_hist, damp_global, dt, step, ncont, acc):
    """Contact, bond, floor and gravity forces at the current state, with the energy accounting.

    One function, longer than the 80-line rule: split into helpers (contact, bond, floor) it ran 2-3 times
    slower (numba's inlined helpers and tuple returns cost the loop its optimisations; measured 2026-12-16).

    Writes ``f``, ``tq`` and ``ncont`` (contacts plus intact bonds of each grain), sets
    ``acc[ACC_ELASTIC]`` to the elastic energy now and adds this step's dissipation and bond releases.
    """
    n = x.shape[0]
    for i in range(n):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
        f[i, 2] = -mass[i] * g
        tq[i, 0] = 0.0
        tq[i, 1] = 0.0
        tq[i, 2] = 0.0
        ncont[i] = 0
    elastic = 0.0
    diss = 0.0
    released = 0.0
    for i in range(n):
        if not active[i]:
            continue
        ri = rad[i]
        for k in range(nb_start[i], nb_start[i + 1]):
            j = nb_j[k]
            if not active[j]:
                continue
            rj = rad[j]
            dx = _min_image(x[j, 0] - x[i, 0], Lx)
            dy = _min_image(x[j, 1] - x[i, 1], Ly)
            dz = x[j, 2] - x[i, 2]
            r2 = dx * dx + dy * dy + dz * dz
            bid = nb_bond[k]
            bonded = bid >= 0 and b_state[bid] == BOND_INTACT
            rsum = ri + rj
            if not bonded and r2 >= rsum * rsum:
                if nb_hist[k, 0] != 0.0 or nb_hist[k, 1] != 0.0 or nb_hist[k, 2] != 0.0:
                    # the contact has opened: the energy left in its tangential spring is lost
                    diss += 0.5 * nb_kn[k] / kstar * (nb_hist[k, 0] ** 2 + nb_hist[k, 1] ** 2 + nb_hist[k, 2] ** 2)
                    nb_hist[k, 0] = 0.0
                    nb_hist[k, 1] = 0.0
                    nb_hist[k, 2] = 0.0
                continue
            r = math.sqrt(r2)
            nx = dx / r
            ny = dy / r
            nz = dz / r
            # velocity of j's surface relative to i's surface at the contact point
            sx = ri * w[i, 0] + rj * w[j, 0]
            sy = ri * w[i, 1] + rj * w[j, 1]
            sz = ri * w[i, 2] + rj * w[j, 2]
            vcx = v[j, 0] - v[i, 0] - (sy * nz - sz * ny)
            vcy = v[j, 1] - v[i, 1] - (sz * nx - sx * nz)
            vcz = v[j, 2] - v[i, 2] - (sx * ny - sy * nx)
            vn = vcx * nx + vcy * ny + vcz * nz
            vtx = vcx - vn * nx
            vty = vcy - vn * ny
            vtz = vcz - vn * nz
            vt2 = vtx * vtx + vty * vty + vtz * vtz
            ncont[i] += 1
            ncont[j] += 1
            if bonded:
                kn = b_kn[bid]
                ks = kn / kstar
                gn = b_gn[bid]
                gt = b_gt[bid]
                _tangent_update(b_hist, bid, nx, ny, nz, vtx, vty, vtz, dt)
                h0 = b_hist[bid, 0]
                h1 = b_hist[bid, 1]
                h2 = b_hist[bid, 2]
                stretch = r - b_r0[bid]
                tension = kn * stretch  # > 0 in tension
                hs = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
                shear = ks * hs
                Fmax = b_F[bid]
                broken = BOND_INTACT
                if rule == RULE_INDEPENDENT:
                    if tension > Fmax or shear > Fmax:
                        broken = BOND_BROKEN_TENSION if tension / Fmax >= shear / Fmax else BOND_BROKEN_SHEAR
                else:
                    if tension / Fmax + shear / Fmax >= 1.0:
                        broken = BOND_BROKEN_TENSION if tension >= shear else BOND_BROKEN_SHEAR
                if broken == BOND_INTACT:
                    Fn = -tension - gn * vn
                    Ftx = -ks * h0 - gt * vtx
                    Fty = -ks * h1 - gt * vty
                    Ftz = -ks * h2 - gt * vtz
                    elastic += 0.5 * kn * stretch * stretch + 0.5 * ks * hs * hs
                    diss += (gn * vn * vn + gt * vt2) * dt
                    _apply_pair(f, tq, i, j, ri, rj, nx, ny, nz, Fn, Ftx, Fty, Ftz)
                    if b_gtw[bid] > 0.0:
                        diss += _twist_dashpot(tq, w, i, j, nx, ny, nz, b_gtw[bid], dt)
                    continue
                # the bond breaks now: its stored energy is released; a compressed pair goes on as a contact
                b_state[bid] = broken
                b_step[bid] = step
                if broken == BOND_BROKEN_TENSION:
                    acc[ACC_BREAK_T] += 1.0
                else:
                    acc[ACC_BREAK_S] += 1.0
                e_bond = 0.5 * kn * stretch * stretch + 0.5 * ks * hs * hs
                if r < rsum:
                    # PFC contact-bond rule: a compressed pair keeps its shear force up to the Coulomb limit
                    # (AFTER_BREAK_KEEP); AFTER_BREAK_RESET starts the contact without history (LAMMPS)
                    ov = rsum - r
                    cap = mu * nb_kn[k] * ov
                    scale = 1.0 if shear <= cap else cap / shear
                    if after_break == AFTER_BREAK_RESET:
                        scale = 0.0
                    nb_hist[k, 0] = h0 * scale
                    nb_hist[k, 1] = h1 * scale
                    nb_hist[k, 2] = h2 * scale
                    # released = bond energy minus what the contact springs now store
                    e_bond -= 0.5 * nb_kn[k] * (ov * ov + hs * hs * scale * scale / kstar)
                else:
                    nb_hist[k, 0] = 0.0
                    nb_hist[k, 1] = 0.0
                    nb_hist[k, 2] = 0.0
                    ncont[i] -= 1
                    ncont[j] -= 1
                released += e_bond
                if r >= rsum:
                    continue
                # the history already holds this step's displacement: apply the contact force directly
                kn = nb_kn[k]
                ks = kn / kstar
                ov = rsum - r
                Fn = kn * ov - nb_gn[k] * vn
                h0 = nb_hist[k, 0]
                h1 = nb_hist[k, 1]
                h2 = nb_hist[k, 2]
                Ftx = -ks * h0 - nb_gt[k] * vtx
                Fty = -ks * h1 - nb_gt[k] * vty
                Ftz = -ks * h2 - nb_gt[k] * vtz
                elastic += 0.5 * kn * ov * ov + 0.5 * ks * (h0 * h0 + h1 * h1 + h2 * h2)
                diss += (nb_gn[k] * vn * vn + nb_gt[k] * vt2) * dt
                _apply_pair(f, tq, i, j, ri, rj, nx, ny, nz, Fn, Ftx, Fty, Ftz)
                continue
            # ordinary frictional contact (linear spring-dashpot, incremental tangential spring, Coulomb cap)
            kn = nb_kn[k]
            ks = kn / kstar
            gn = nb_gn[k]
            gt = nb_gt[k]
            ov = rsum - r
            Fn = kn * ov - gn * vn
            _tangent_update(nb_hist, k, nx, ny, nz, vtx, vty, vtz, dt)
            h0 = nb_hist[k, 0]
            h1 = nb_hist[k, 1]
            h2 = nb_hist[k, 2]
            Ftx = -ks * h0 - gt * vtx
            Fty = -ks * h1 - gt * vty
            Ftz = -ks * h2 - gt * vtz
            Ft2 = Ftx * Ftx + Fty * Fty + Ftz * Ftz
            cap = mu * abs(Fn)
            htr2 = h0 * h0 + h1 * h1 + h2 * h2
            if Ft2 > cap * cap:
                sc = cap / math.sqrt(Ft2)
                Ftx *= sc
                Fty *= sc
                Ftz *= sc
                # slip: the spring is reset so that spring + dashpot = the Coulomb force (as LAMMPS does);
                # the dissipated energy is the trapezoidal work of the spring force over the slip s,
                # 0.5 ks (h_old + h_new) . s, which is exact for steady sliding and zero for mu = 0
                ox = h0 - vtx * dt
                oy = h1 - vty * dt
                oz = h2 - vtz * dt
                n0 = -(Ftx + gt * vtx) / ks
                n1 = -(Fty + gt * vty) / ks
                n2 = -(Ftz + gt * vtz) / ks
                diss += 0.5 * ks * ((ox + n0) * (h0 - n0) + (oy + n1) * (h1 - n1) + (oz + n2) * (h2 - n2))
                h0 = n0
                h1 = n1
                h2 = n2
                nb_hist[k, 0] = h0
                nb_hist[k, 1] = h1
                nb_hist[k, 2] = h2
                htr2 = h0 * h0 + h1 * h1 + h2 * h2
            diss += (gn * vn * vn + gt * vt2) * dt
            elastic += 0.5 * kn * ov * ov + 0.5 * ks * htr2
            _apply_pair(f, tq, i, j, ri, rj, nx, ny, nz, Fn, Ftx, Fty, Ftz)
    # floor at z = 0: a contact with an immovable half-space, stiffness of the grain's own diameter
    for i in range(n):
        if not active[i]:
            continue
        ri = rad[i]
        ov = ri - x[i, 2]
        if ov <= 0.0:
            if wall_hist[i, 0] != 0.0 or wall_hist[i, 1] != 0.0:
                diss += 0.25 * math.pi * E * ri / kstar * (wall_hist[i, 0] ** 2 + wall_hist[i, 1] ** 2)
            wall_hist[i, 0] = 0.0
            wall_hist[i, 1] = 0.0
            wall_hist[i, 2] = 0.0
            continue
        ncont[i] += 1
        kn = 0.5 * math.pi * E * ri
        ks = kn / kstar
        gn = 2.0 * zeta_n * math.sqrt(mass[i] * kn)
        gt = 2.0 * zeta_t * math.sqrt(mass[i] * ks)
        # surface velocity of the grain at its lowest point: v + w x (-r z)
        vcx = v[i, 0] - ri * w[i, 1]
        vcy = v[i, 1] + ri * w[i, 0]
        vn = v[i, 2]
        _tangent_update(wall_hist, i, 0.0, 0.0, 1.0, vcx, vcy, 0.0, dt)
        Fn = kn * ov - gn * vn
        h0 = wall_hist[i, 0]
        h1 = wall_hist[i, 1]
        Ftx = -ks * h0 - gt * vcx
        Fty = -ks * h1 - gt * vcy
        Ft2 = Ftx * Ftx + Fty * Fty
        cap = mu * abs(Fn)
        htr2 = h0 * h0 + h1 * h1
        if Ft2 > cap * cap:
            sc = cap / math.sqrt(Ft2)
            Ftx *= sc
            Fty *= sc
            ox = h0 - vcx * dt
            oy = h1 - vcy * dt
            n0 = -(Ftx + gt * vcx) / ks
            n1 = -(Fty + gt * vcy) / ks
            diss += 0.5 * ks * ((ox + n0) * (h0 - n0) + (oy + n1) * (h1 - n1))
            h0 = n0
            h1 = n1
            wall_hist[i, 0] = h0
            wall_hist[i, 1] = h1
            htr2 = h0 * h0 + h1 * h1
        diss += (gn * vn * vn + gt * (vcx * vcx + vcy * vcy)) * dt
        elastic += 0.5 * kn * ov * ov + 0.5 * ks * htr2
        f[i, 0] += Ftx
        f[i, 1] += Fty
        f[i, 2] += Fn
        # torque of the floor's tangential force at (-r z): (-r z) x Ft
        tq[i, 0] += ri * Fty
        tq[i, 1] -= ri * Ftx
    if damp_global > 0.0:
        for i in range(n):
            if not active[i]:
                continue
            c = damp_global * mass[i]
            ci = damp_global * inertia[i]
            for a in range(3):
                f[i, a] -= c * v[i, a]
                tq[i, a] -= ci * w[i, a]
                diss += (c * v[i, a] * v[i, a] + ci * w[i, a] * w[i, a]) * dt
    acc[ACC_ELASTIC] = elastic
    acc[ACC_DISSIPATED] += diss
    acc[ACC_BOND] += released


@njit(cache=True, nogil=True, fastmath=_FM)
def _kick(v, w, f, tq, mass, inertia, active, fixed, half_dt):
    n = v.shape[0]
    for i in range(n):
        if not active[i] or fixed[i]:
            continue
        a = half_dt / mass[i]
        b = half_dt / inertia[i]
        for c in range(3):
            v[i, c] += a * f[i, c]
            w[i, c] += b * tq[i, c]


@njit(cache=True, nogil=True, fastmath=_FM)
def kinetic_potential_energy(x, v, w, mass, inertia, active, g):
    ke = 0.0
    pe = 0.0
    for i in range(x.shape[0]):
        if not active[i]:
            continue
        ke += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        ke += 0.5 * inertia[i] * (w[i, 0] ** 2 + w[i, 1] ** 2 + w[i, 2] ** 2)
        pe += mass[i] * g * x[i, 2]
    return ke, pe


@njit(cache=True, nogil=True, fastmath=_FM)
def _worst_grain(x, v, mass, active):
    """Index of the active grain with a non-finite state, else of the largest kinetic energy."""
    best = -1
    top = -1.0
    for i in range(x.shape[0]):
        if not active[i]:
            continue
        s = 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        if not (math.isfinite(s) and math.isfinite(x[i, 0] + x[i, 1] + x[i, 2])):
            return i
        if s > top:
            top = s
            best = i
    return best


@njit(cache=True, nogil=True, fastmath=_FM)
def _drift(x, v, active, dt, Lx, Ly, sign, x_ref):
    """Positions += sign dt v (periodic wrap); returns the largest squared displacement since ``x_ref``."""
    m = 0.0
    for i in range(x.shape[0]):
        if not active[i]:
            continue
        for c in range(3):
            x[i, c] += sign * dt * v[i, c]
        if x[i, 0] >= Lx:
            x[i, 0] -= Lx
        elif x[i, 0] < 0.0:
            x[i, 0] += Lx
        if x[i, 1] >= Ly:
            x[i, 1] -= Ly
        elif x[i, 1] < 0.0:
            x[i, 1] += Ly
        dx = _min_image(x[i, 0] - x_ref[i, 0], Lx)
        dy = _min_image(x[i, 1] - x_ref[i, 1], Ly)
        dz = x[i, 2] - x_ref[i, 2]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 > m:
            m = d2
    return m


@njit(cache=True, nogil=True, fastmath=_FM)
def _kick_energies(x, v, w, f, tq, mass, inertia, active, fixed, half_dt, g, ncont, ncont_prev, v_lift,
                   lift_step, step):
    """Second half kick fused with the kinetic and potential energy and the lift-off record."""
    ke = 0.0
    pe = 0.0
    for i in range(x.shape[0]):
        if not active[i]:
            ncont_prev[i] = 0
            continue
        if not fixed[i]:
            a = half_dt / mass[i]
            b = half_dt / inertia[i]
            for c in range(3):
                v[i, c] += a * f[i, c]
                w[i, c] += b * tq[i, c]
        ke += 0.5 * mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        ke += 0.5 * inertia[i] * (w[i, 0] ** 2 + w[i, 1] ** 2 + w[i, 2] ** 2)
        pe += mass[i] * g * x[i, 2]
        if ncont[i] == 0 and ncont_prev[i] > 0:
            v_lift[i, 0] = v[i, 0]
            v_lift[i, 1] = v[i, 1]
            v_lift[i, 2] = v[i, 2]
            lift_step[i] = step
        ncont_prev[i] = ncont[i]
    return ke, pe


@njit(cache=True, nogil=True, fastmath=_FM)
def run_steps(nsteps, step0, dt, x, v, w, f, tq, rad, mass, inertia, active, fixed,
              Lx, Ly, zcell, skin, g, mu, kstar, E, zeta_n, zeta_t,
              x_ref, bp_start, bp_other, bp_id,
              nb_start, nb_j, nb_hist, nb_bond, nb_kn, nb_gn, nb_gt,
              old_start, old_j, old_hist,
              b_r0, b_F, b_hist, b_state, b_kn, b_gn, b_gt, b_gtw, b_step, rule, after_break,
              wall_hist, damp_global, ncont, ncont_prev, v_lift, lift_step,
              acc, e_ref, e_tol, check_every, status):
    """Advance ``nsteps`` velocity-Verlet steps (Verlet 1967; supplement eq. S10).

    Half kick with the forces of the previous step, drift, neighbour rebuild when a grain has moved more
    than ``skin/2`` since the last build, forces (dashpots see the half-step velocities, as in LAMMPS),
    second half kick, then the energy bookkeeping in ``acc`` and the lift-off record (``v_lift`` and
    ``lift_step`` are set when a grain loses its last contact or bond). Every ``check_every`` steps the
    total energy ``KE + PE + elastic + dissipated + bond`` is compared with ``e_ref``: more than
    ``e_tol`` above it stops the run with ``STATUS_ENERGY_GROWTH``; a non-finite value with
    ``STATUS_NONFINITE``. ``status`` receives (code, step, grain).

    Returns
    -------
    int
        Number of steps completed (less than ``nsteps`` when a status other than OK is set).
    """
    half = 0.5 * dt
    lim2 = (0.5 * skin) ** 2
    n = x.shape[0]
    for s in range(nsteps):
        step = step0 + s + 1
        _kick(v, w, f, tq, mass, inertia, active, fixed, half)
        if _drift(x, v, active, dt, Lx, Ly, 1.0, x_ref) > lim2:
            for i in range(n + 1):
                old_start[i] = nb_start[i]
            mold = nb_start[n]
            for q in range(mold):
                old_j[q] = nb_j[q]
                old_hist[q, 0] = nb_hist[q, 0]
                old_hist[q, 1] = nb_hist[q, 1]
                old_hist[q, 2] = nb_hist[q, 2]
            got = build_neighbours(x, rad, mass, active, Lx, Ly, zcell, skin, E, zeta_n, zeta_t, kstar,
                                   bp_start, bp_other, bp_id, old_start, old_j, old_hist,
                                   nb_start, nb_j, nb_hist, nb_bond, nb_kn, nb_gn, nb_gt)
            if got < 0:
                # undo this step's drift and kick, restore the list: the caller enlarges it and goes on
                _drift(x, v, active, dt, Lx, Ly, -1.0, x_ref)
                _kick(v, w, f, tq, mass, inertia, active, fixed, -half)
                status[0] = STATUS_NEIGHBOUR_FULL
                status[1] = step
                status[2] = -got
                return s
            for i in range(n):
                x_ref[i, 0] = x[i, 0]
                x_ref[i, 1] = x[i, 1]
                x_ref[i, 2] = x[i, 2]
            acc[ACC_REBUILDS] += 1.0
        compute_forces(x, v, w, f, tq, rad, mass, inertia, active, Lx, Ly, g, mu, kstar, E, zeta_n, zeta_t,
                       nb_start, nb_j, nb_hist, nb_bond, nb_kn, nb_gn, nb_gt,
                       b_r0, b_F, b_hist, b_state, b_kn, b_gn, b_gt, b_gtw, b_step, rule, after_break,
                       wall_hist, damp_global, dt, step, ncont, acc)
        ke, pe = _kick_energies(x, v, w, f, tq, mass, inertia, active, fixed, half, g, ncont, ncont_prev,
                                v_lift, lift_step, step)
        acc[ACC_KINETIC] = ke
        acc[ACC_POTENTIAL] = pe
        if (s + 1) % check_every == 0 or s == nsteps - 1:
            total = ke + pe + acc[ACC_ELASTIC] + acc[ACC_DISSIPATED] + acc[ACC_BOND]
            if not math.isfinite(total):
                status[0] = STATUS_NONFINITE
                status[1] = step
                status[2] = _worst_grain(x, v, mass, active)
                return s + 1
            if total - e_ref > e_tol:
                status[0] = STATUS_ENERGY_GROWTH
                status[1] = step
                status[2] = _worst_grain(x, v, mass, active)
                return s + 1
    return nsteps
