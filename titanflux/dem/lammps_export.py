"""Write a bed as a LAMMPS data file and input commands (GRANULAR + BPM), for the reference comparison.

Text only: this module never imports LAMMPS (an optional tool, used by ``scripts/lammps_reference.py``
and ``scripts/bench_dem.py``). The LAMMPS model that matches :mod:`titanflux.dem` is

- ``pair_style granular`` with ``hooke k_n e tangential linear_history k_t x_t mu damping
  coeff_restitution``: the same linear spring-dashpot contact, incremental tangential spring, Coulomb cap
  and history rescaling as :func:`titanflux.dem.kernels.compute_forces` (LAMMPS GranSubMod sources);
- ``bond_style bpm/rotational smooth no`` with zero bending/twisting stiffness: radial spring K_r (r - r0),
  shear spring K_s on the bond rotation (first-order equal to the contact-point shear displacement for equal
  radii), normal and sliding dampers, and the break criterion F_r/F_c + |F_s|/F_c >= 1 that the DEM's
  ``linear_sum`` rule reproduces (Clemmer et al. 2024); the DEM's optional twist dashpot
  (``DEMParameters.twist_damping``) becomes the bond's ``gamma_t``;
- ``fix wall/gran`` for the floor, ``fix nve/bpm/sphere`` (velocity Verlet with orientations).

LAMMPS takes stiffness per atom-type pair and bond coefficients per bond type, the DEM per pair, so grains
are binned by diameter (``n_atom_types`` quantile bins) and bonds by pair diameter (``n_bond_types``); each
bin uses its mean: stiffness differences of at most a few per cent.
"""

from __future__ import annotations

import math

import numpy as np

from titanflux.dem.params import DEMParameters

__all__ = ["LammpsSetup", "lammps_setup"]


class LammpsSetup:
    """A LAMMPS data file text and the input commands that run the same model as the DEM.

    Attributes
    ----------
    data : str
        Contents of the data file (``read_data``).
    commands : list of str
        Input commands after ``read_data`` (pair, bonds, wall, gravity, integrator, time step).
    header : list of str
        Commands before ``read_data``.
    atom_type : numpy.ndarray
        LAMMPS atom type of each grain (1-based); ``bond_type`` of each bond.
    """

    def __init__(self, data, header, commands, atom_type, bond_type):
        self.data = data
        self.header = header
        self.commands = commands
        self.atom_type = atom_type
        self.bond_type = bond_type


def _bins(values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Quantile bins (1-based labels) and the mean of each bin."""
    if values.size == 0:
        return np.zeros(0, dtype=int), np.zeros(0)
    n = max(1, min(n, np.unique(values).size))
    edges = np.quantile(values, np.linspace(0, 1, n + 1))
    lab = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, n - 1)
    means = np.array([values[lab == k].mean() if np.any(lab == k) else edges[k] for k in range(n)])
    return lab + 1, means


def lammps_setup(x, rad, rho_p, box, *, E, g, params: DEMParameters, dt, v=None, bonds=None,
                 bond_strength=None, z_top=None, n_atom_types=8, n_bond_types=16) -> LammpsSetup:
    """Data file and commands for grains ``x``, ``rad`` (SI units, LAMMPS ``units si``).

    Parameters
    ----------
    x, rad, rho_p, box, E, g, params, dt
        As for :class:`titanflux.dem.engine.System`.
    v : array_like, optional
        Initial velocities [m/s].
    bonds : (i, j) or None
        Bonded pairs (0-based); ``bond_strength`` their strengths F_phi [N].
    z_top : float, optional
        Height of the (open) box top [m]; default 4 x the highest grain.
    """
    x = np.asarray(x, dtype=float)
    rad = np.asarray(rad, dtype=float)
    n = rad.size
    v = np.zeros((n, 3)) if v is None else np.asarray(v, dtype=float)
    mass = rho_p * 4.0 / 3.0 * math.pi * rad**3
    atype, dbin = _bins(2.0 * rad, n_atom_types)
    dbin = np.asarray(dbin)
    nt = dbin.size
    zeta_n, zeta_t, kstar, mu, e = params.zeta_n, params.zeta_t, params.kstar, params.friction, params.restitution
    xt = (zeta_t / zeta_n) / math.sqrt(kstar) if zeta_n > 0 else 0.0
    Lx, Ly = box
    z_top = float(4.0 * x[:, 2].max()) if z_top is None else float(z_top)
    bi = np.zeros(0, dtype=int) if bonds is None else np.asarray(bonds[0], dtype=int)
    bj = np.zeros(0, dtype=int) if bonds is None else np.asarray(bonds[1], dtype=int)
    nbonds = bi.size
    if nbonds:
        dc = 4.0 * rad[bi] * rad[bj] / (rad[bi] + rad[bj])
        meff = mass[bi] * mass[bj] / (mass[bi] + mass[bj])
        rpair = 0.25 * dc  # r_i r_j/(r_i + r_j), exactly (power-of-two scaling)
        btype, _ = _bins(dc, n_bond_types)
        nbt = int(btype.max())
        strength = np.broadcast_to(np.asarray(bond_strength, dtype=float), (nbonds,))
    else:
        btype = np.zeros(0, dtype=int)
        nbt = 0
    lines = ["titanflux DEM bed for LAMMPS (units si)", "", f"{n} atoms", f"{nbonds} bonds", f"{nt} atom types"]
    if nbonds:
        lines.append(f"{nbt} bond types")
    lines += ["", f"0 {Lx:.17g} xlo xhi", f"0 {Ly:.17g} ylo yhi", f"0 {z_top:.17g} zlo zhi", "", "Atoms # bpm/sphere", ""]
    for i in range(n):
        lines.append(f"{i + 1} {i + 1} {atype[i]} {2.0 * rad[i]:.17g} {rho_p:.17g} {x[i, 0]:.17g} {x[i, 1]:.17g} {x[i, 2]:.17g}")
    lines += ["", "Velocities", ""]
    for i in range(n):
        lines.append(f"{i + 1} {v[i, 0]:.17g} {v[i, 1]:.17g} {v[i, 2]:.17g} 0 0 0")
    if nbonds:
        lines += ["", "Bonds", ""]
        for k in range(nbonds):
            lines.append(f"{k + 1} {btype[k]} {bi[k] + 1} {bj[k] + 1}")
    data = "\n".join(lines) + "\n"
    header = ["units si", "atom_style bpm/sphere", "dimension 3", "boundary p p fm", "newton on off",
              "comm_modify vel yes", "special_bonds lj 0.0 1.0 1.0 coul 1.0 1.0 1.0"]
    cmds = ["pair_style granular"]
    for a in range(nt):
        for b in range(a, nt):
            dcab = 2.0 * dbin[a] * dbin[b] / (dbin[a] + dbin[b])
            kn = 0.25 * math.pi * E * dcab
            cmds.append(f"pair_coeff {a + 1} {b + 1} hooke {kn:.17g} {e:.17g} tangential linear_history {kn / kstar:.17g} "
                        f"{xt:.17g} {mu:.17g} damping coeff_restitution")
    if nbonds:
        cmds.append("bond_style bpm/rotational smooth no")
        for t in range(1, nbt + 1):
            sel = btype == t
            kn = 0.25 * math.pi * E * float(dc[sel].mean())
            m = float(meff[sel].mean())
            F = float(strength[sel].mean())
            gn = 2.0 * zeta_n * math.sqrt(m * kn)
            gs = 2.0 * zeta_t * math.sqrt(m * kn / kstar)
            # twist dashpot: the DEM's gamma_tw = twist_damping gamma_t R^2 on (w_j - w_i).n; LAMMPS applies
            # 0.5 gamma_twist to the same difference, so gamma_twist = 2 gamma_tw
            gtw = 2.0 * params.twist_damping * gs * float(rpair[sel].mean()) ** 2
            cmds.append(f"bond_coeff {t} {kn:.17g} {kn / kstar:.17g} 0.0 0.0 {F:.17g} {F:.17g} 1.0 1.0 {gn:.17g} {gs:.17g} "
                        f"0.0 {gtw:.17g}")
    knw = 0.25 * math.pi * E * float(2.0 * rad.mean())
    cmds += [
        f"fix floor all wall/gran granular hooke {knw:.17g} {e:.17g} tangential linear_history {knw / kstar:.17g} {xt:.17g} {mu:.17g} "
        "damping coeff_restitution zplane 0.0 NULL",
        f"fix grav all gravity {g:.17g} vector 0 0 -1",
        "fix integ all nve/bpm/sphere",
        f"timestep {dt:.17g}",
        f"neighbor {params.skin * 2.0 * float(rad.mean()):.17g} bin",
        "neigh_modify delay 0 every 1 check yes",
    ]
    return LammpsSetup(data, header, cmds, atype, btype)
