"""Schemes: which pieces a run combines.

``paper()`` is the seed paper's choice (Feng & Sun 2018, after Müller et al.
2003): density by poly6 summation, linear equation of state, spiky pressure
gradient with ``(p_i + p_j)/2``, viscosity-kernel Laplacian, fixed boundary
particles with eq. (11) pressure, leap-frog.  The paper gives neither ``k``,
``mu`` nor ``h``; we take ``k = rho0 c0^2`` with ``c0 = 10 U_max``, the
physical ``mu = 1e-3 Pa s`` and ``rc = 2 dx``.  One addition is unavoidable:
negative pressures are clipped to zero (``pressure_floor = 0``), as Müller-type
solvers do.  Summation density is deficient near a free surface (a surface
particle misses about a third of its neighbours), and with a stiff
``k = rho0 c0^2`` the literal ``p = k (rho - rho0)`` gives surface pressures of
order -1e8 Pa: the literal scheme blows up at its first step (tested).

``stable()`` is the combination the measurements in ``docs/sph.md`` favour:
Wendland C2, continuity density with delta-SPH (hydrostatically corrected),
Tait equation of state, Monaghan pressure gradient, artificial viscosity,
eq. (11) walls with the Adami hydrostatic term.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from sph import equations as eq
from sph import kernels as kn
from sph import walls as wl

SUMMATION = 0
CONTINUITY = 1


@dataclass(frozen=True)
class Scheme:
    name: str = "custom"
    kernel_density: int = kn.POLY6     # summation density kernel
    kernel: int = kn.SPIKY             # gradient kernel (pressure, continuity, viscosity)
    density: int = SUMMATION
    eos: int = eq.LINEAR
    pressure_gradient: int = eq.PG_MEAN
    laminar: int = eq.LAM_MULLER
    mu: float = 1.0e-3                 # dynamic viscosity, Pa s
    alpha: float = 0.0                 # artificial viscosity
    delta: float = 0.0                 # delta-SPH coefficient (0 = off)
    wall: int = wl.EQ11
    rc_over_dx: float = 2.0            # kernel support radius / particle spacing
    cfl: float = 0.25                  # dt <= cfl * h / (c0 + |v|max), h = rc/2
    force_factor: float = 0.25         # dt <= f * sqrt(h / |a|max)
    visc_factor: float = 0.125         # dt <= f * h^2 / nu
    c0_factor: float = 10.0            # c0 = c0_factor * expected U_max
    pressure_floor: float | None = 0.0 # p = max(p, floor); None = no floor

    def with_(self, **kw) -> "Scheme":
        for key in ("kernel", "kernel_density"):
            if key in kw:
                kw[key] = kn.kernel_id(kw[key])
        if "wall" in kw:
            kw["wall"] = wl.wall_id(kw["wall"])
        return replace(self, **kw)

    def validate(self) -> None:
        for name in ("cfl", "force_factor", "visc_factor", "c0_factor", "rc_over_dx"):
            v = getattr(self, name)
            if not (v == v) or v <= 0 or v == float("inf"):
                raise ValueError(f"scheme parameter {name} must be positive and finite, got {v}")
        for name in ("mu", "alpha", "delta"):
            v = getattr(self, name)
            if not (v == v) or v < 0 or v == float("inf"):
                raise ValueError(f"scheme parameter {name} must be >= 0 and finite, got {v}")
        if self.rc_over_dx < 1.0:
            raise ValueError(f"rc_over_dx = {self.rc_over_dx}: the kernel must reach the nearest neighbours")


def paper_literal() -> Scheme:
    """The seed's scheme exactly as printed (poly6 density, spiky gradient,
    no clipping): unstable in every run we made (docs/sph.md)."""
    return Scheme(name="paper_literal", pressure_floor=None)


def paper() -> Scheme:
    """The seed's scheme with the two changes without which it does not run:
    negative pressure clipped to 0, and the density summed with the spiky
    kernel (the pressure-gradient kernel) instead of poly6.  With poly6 density
    and spiky gradient every dam break we ran blew up near the floor between
    t = 0.1 and 0.16 s, at cfl 0.1 and 0.05, with eq. (11) or Adami walls, with
    mu up to 1 Pa s and with alpha = 0.02; with one kernel for both it runs.
    cfl = 0.1: at 0.25 the summation scheme grows x10 per step."""
    return Scheme(name="paper", kernel_density=kn.SPIKY, cfl=0.1)


def stable() -> Scheme:
    """cfl = 0.4, the top of the range usual in WCSPH codes: in ``benchmarks/sph_time_step.py``
    the dam break, both hydrostatic tanks and the roadway dip run identically (front and
    pressure errors within 0.1 %) from cfl 0.1 to 1.3 and go unstable at 1.6, so 0.4 keeps
    a factor of 4 on the first unstable value; 0.25 cost 1.6x the steps for nothing."""
    return Scheme(name="stable", kernel_density=kn.WENDLAND_C2, kernel=kn.WENDLAND_C2,
                  density=CONTINUITY, eos=eq.TAIT, pressure_gradient=eq.PG_MONAGHAN,
                  laminar=eq.LAM_NONE, mu=1.0e-3, alpha=0.02, delta=0.1,
                  wall=wl.EQ11_ADAMI, rc_over_dx=3.0, pressure_floor=None, cfl=0.4)


def get(name: str) -> Scheme:
    try:
        return {"paper": paper, "stable": stable, "paper_literal": paper_literal}[name]()
    except KeyError:
        raise ValueError(f"unknown scheme {name!r}; choose 'paper', 'stable' or 'paper_literal'") from None
