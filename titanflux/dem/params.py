"""Contact-model parameters of the DEM (supplement S2; docs/physics.md, "DEM of granular splash (S2)").

The stiffness comes from the bond law of supplement S1 (:func:`titanflux.physics.bonds.bond_stiffness`,
``k_n = pi E d/4``), with ``d`` the pair's harmonic-mean diameter; the bond strength from
:func:`titanflux.physics.bonds.bond_strength` (``F_phi = beta d``). Everything the supplement leaves open
(physics.md section 10.9: friction, damping, the break rule) is a named, documented parameter here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from types import MappingProxyType

from titanflux.dem import kernels

__all__ = [
    "DEMParameters",
    "BREAK_RULES",
    "AFTER_BREAK",
    "damping_ratio",
    "restitution_from_damping",
    "critical_time_step",
]

#: What a compressed pair keeps of a bond that has just broken (name -> kernel code; docs/physics.md 12.1).
AFTER_BREAK = MappingProxyType({
    "keep": kernels.AFTER_BREAK_KEEP,  # the new contact keeps the bond's shear displacement, Coulomb-capped (PFC)
    "reset": kernels.AFTER_BREAK_RESET,  # the new contact starts without tangential history (LAMMPS)
})

#: Bond break rules (name -> kernel code). "independent": the Potyondy & Cundall (2004) contact bond used by
#: PFC and by supplement S2, breaking when the tensile force or the shear force exceeds F_phi, each on its
#: own. "linear_sum": the criterion of LAMMPS ``bond_style bpm/rotational`` without bending and twisting
#: terms, B = F_r/F_phi + |F_s|/F_phi >= 1 with F_r the signed normal spring force (tension positive, so
#: compression delays a shear break), for comparison with LAMMPS (Clemmer et al. 2024).
BREAK_RULES = MappingProxyType({
    "independent": kernels.RULE_INDEPENDENT,
    "linear_sum": kernels.RULE_LINEAR_SUM,
})


def damping_ratio(e: float) -> float:
    """Damping ratio zeta of a linear spring-dashpot giving normal restitution ``e`` [STD].

    ``zeta = -ln e / sqrt(pi^2 + ln^2 e)``; the dashpot is ``gamma = 2 zeta sqrt(m_eff k)`` and the
    restitution of a free binary collision is then ``e = exp(-pi zeta/sqrt(1 - zeta^2))`` exactly
    (e.g. Schwager & Poeschel 2007; Chung & Ooi 2011 test 1).

    Parameters
    ----------
    e : float
        Restitution coefficient in (0, 1].
    """
    if not (isinstance(e, (int, float)) and 0.0 < e <= 1.0):
        raise ValueError(f"restitution must lie in (0, 1], got {e!r}")
    if e == 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le * le)


def restitution_from_damping(zeta: float) -> float:
    """Normal restitution exp(-pi zeta/sqrt(1 - zeta^2)) of a linear spring-dashpot contact [-] [STD]."""
    if not 0.0 <= zeta < 1.0:
        raise ValueError(f"zeta must lie in [0, 1), got {zeta!r}")
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))


def critical_time_step(m_min: float, k_max: float, zeta: float, kstar: float) -> float:
    """Stability limit of velocity Verlet for the stiffest, lightest contact [s] [STD].

    A damped linear oscillator integrated with velocity Verlet is stable for
    ``dt < (2/omega) (sqrt(1 + zeta^2) - zeta)``. The fastest mode is a pair of the two lightest grains
    (``m_eff = m_min/2``) on the stiffest spring; the tangential spring with rolling couples to an
    effective mass 2/7 of that, so ``omega = sqrt(k_max/m_eff) * max(1, sqrt(3.5/k*))``.

    Parameters
    ----------
    m_min : float
        Smallest grain mass [kg].
    k_max : float
        Largest normal stiffness [N/m].
    zeta : float
        Damping ratio [-].
    kstar : float
        k_n/k_s [-].
    """
    omega = math.sqrt(2.0 * k_max / m_min) * max(1.0, math.sqrt(3.5 / kstar))
    return 2.0 / omega * (math.sqrt(1.0 + zeta * zeta) - zeta)


@dataclass(frozen=True)
class DEMParameters:
    """Contact and integration parameters of the DEM (physics.md section 10.9).

    Attributes
    ----------
    restitution : float
        Normal restitution coefficient of a grain-grain collision, sets the normal dashpot
        (:func:`damping_ratio`). Default 0.9, a typical value for sand and glass grains colliding in air
        (Foerster et al. 1994; Gondret et al. 2002 give 0.9-0.97 for glass; natural sand 0.8-0.9)
        [RECON: S2 names dashpots but not their values].
    friction : float
        Coulomb friction coefficient of contacts (and of broken bonds). Default 0.5 (physics.md 10.9).
    kstar : float
        Stiffness ratio k* = k_n/k_s. Default 3 (supplement S2, Comola et al. 2019a) [V-seed].
    tangential_damping : float
        Damping ratio of the tangential dashpot relative to the normal one (zeta_t = this x zeta_n, on the
        tangential stiffness). Default 1.
    break_rule : str
        Key of :data:`BREAK_RULES`. Default "independent" (supplement S2).
    safety : float
        Time step as a fraction of :func:`critical_time_step`. Default 0.2 (about 9 steps per contact of the
        two smallest grains, 21 for mean grains; normal restitution within 2 % of its target).
    skin : float
        Verlet-list skin in units of the mean diameter. Default 0.1.
    energy_tolerance : float
        A run stops when the energy balance has grown by more than this fraction of the reference energy
        (the impact energy in a splash). Default 0.02.
    after_break : str
        Key of :data:`AFTER_BREAK`: what a compressed pair keeps when its bond breaks. Default "keep": the
        new frictional contact carries the bond's shear displacement, capped at Coulomb (Potyondy & Cundall
        2004, PFC's contact bond). "reset": it starts without tangential history, as in LAMMPS (12.7).
    twist_damping : float
        Dashpot on the relative spin of two bonded grains about the bond axis, in units of the bond's
        tangential dashpot times the squared pair radius (``gamma_tw = twist_damping gamma_t R^2``,
        ``R = r_i r_j/(r_i + r_j)``). Default 0: a contact bond (Potyondy & Cundall 2004; supplement S2)
        carries no moment, so twist is free and has no effect. Used for the LAMMPS reference comparison,
        where ``bpm/rotational`` with zero twisting stiffness builds spurious shear at large free twist
        (docs/physics.md section 12.7); LAMMPS's ``gamma_t`` is then ``2 gamma_tw``.
    """

    restitution: float = 0.9
    friction: float = 0.5
    kstar: float = 3.0
    tangential_damping: float = 1.0
    break_rule: str = "independent"
    safety: float = 0.2
    skin: float = 0.1
    energy_tolerance: float = 0.02
    twist_damping: float = 0.0
    after_break: str = "keep"

    def __post_init__(self) -> None:
        for name in ("restitution", "friction", "kstar", "tangential_damping", "safety", "skin",
                     "energy_tolerance", "twist_damping"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"DEMParameters.{name} must be a finite number, got {value!r}")
        if not 0.0 < self.restitution <= 1.0:
            raise ValueError(f"DEMParameters.restitution must lie in (0, 1], got {self.restitution!r}")
        if self.friction < 0.0:
            raise ValueError(f"DEMParameters.friction must be >= 0, got {self.friction!r}")
        if self.kstar <= 0.0:
            raise ValueError(f"DEMParameters.kstar must be > 0 (k_s = k_n/k*), got {self.kstar!r}")
        if self.tangential_damping < 0.0:
            raise ValueError(f"DEMParameters.tangential_damping must be >= 0, got {self.tangential_damping!r}")
        if self.break_rule not in BREAK_RULES:
            raise ValueError(f"DEMParameters.break_rule must be one of {sorted(BREAK_RULES)}, got {self.break_rule!r}")
        if not 0.0 < self.safety <= 1.0:
            raise ValueError(f"DEMParameters.safety must lie in (0, 1], got {self.safety!r}")
        if not 0.0 < self.skin <= 1.0:
            raise ValueError(f"DEMParameters.skin must lie in (0, 1] mean diameters, got {self.skin!r}")
        if self.after_break not in AFTER_BREAK:
            raise ValueError(f"DEMParameters.after_break must be one of {sorted(AFTER_BREAK)}, got {self.after_break!r}")
        if self.twist_damping < 0.0:
            raise ValueError(f"DEMParameters.twist_damping must be >= 0, got {self.twist_damping!r}")
        if not self.energy_tolerance > 0.0:
            raise ValueError(f"DEMParameters.energy_tolerance must be > 0, got {self.energy_tolerance!r}")

    @property
    def zeta_n(self) -> float:
        """Normal damping ratio from the restitution coefficient."""
        return damping_ratio(self.restitution)

    @property
    def zeta_t(self) -> float:
        """Tangential damping ratio."""
        return self.tangential_damping * self.zeta_n

    @property
    def after_break_code(self) -> int:
        """Kernel code of the after-break rule."""
        return AFTER_BREAK[self.after_break]

    @property
    def rule_code(self) -> int:
        """Kernel code of the break rule."""
        return BREAK_RULES[self.break_rule]

    def to_dict(self) -> dict:
        """Plain dict (for file provenance)."""
        return asdict(self)
