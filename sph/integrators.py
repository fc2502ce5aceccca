"""Time integration.

The paper (eq. 3-4) describes the leap-frog scheme, but prints it with
typesetting errors (``u(t + t/2) = u(t - t/2) + a t``, ``r(t+t) = r(t) + u t(t + t/2)``).
The intended, standard staggered form is

    v^{n+1/2} = v^{n-1/2} + dt a^n,      x^{n+1} = x^n + dt v^{n+1/2},
    v^n = (v^{n+1/2} + v^{n-1/2}) / 2     (paper eq. 4, for output).

We implement it in its algebraically equivalent synchronised
kick-drift-kick form, which also stays second-order with a variable step.
The density of continuity schemes is a *drift* variable like the position,
advanced with the half-step velocity:

    v^{n+1/2} = v^n + dt/2 a^n
    rho^{n+1} = rho^n + dt (drho/dt)(x^n, v^{n+1/2}, rho^n)
    x^{n+1}   = x^n + dt v^{n+1/2}
    a^{n+1}   = F(x^{n+1}, rho^{n+1}, v^{n+1/2})
    v^{n+1}   = v^{n+1/2} + dt/2 a^{n+1}

Kicking the density together with the velocity instead (both from the same
old state) makes the acoustic pair (rho, v) a forward-Euler oscillator, which
grows at every step (we measured it blow a hydrostatic tank up within 0.2 s);
staggered as above it is a symplectic pair, stable for omega dt < 2.
Cost: one force pass per step, plus one lighter continuity pass for
continuity schemes.  Velocity-dependent forces (viscosity) see the half-step
velocity.  For summation-density schemes the density is a function of the
positions, computed in the force evaluation.
"""
from __future__ import annotations


class LeapFrog:
    """Kick-drift-kick leap-frog; ``Simulation`` owns the state and evaluation."""

    name = "leapfrog"
    evaluations_per_step = 1

    def step(self, sim, dt: float) -> None:
        be, pa = sim.backend, sim.state
        half = 0.5 * dt
        be.kick(pa.vel, pa.acc, pa.kind, half)
        if sim.continuity:
            sim.density_rate()
            be.kick_density(pa.rho, pa.drho, pa.kind, dt)
        be.drift(pa.pos, pa.vel, pa.kind, dt)
        sim.evaluate()
        pa = sim.state  # evaluate re-sorts the arrays
        be.kick(pa.vel, pa.acc, pa.kind, half)


INTEGRATORS = {"leapfrog": LeapFrog}


def get(name: str = "leapfrog"):
    try:
        return INTEGRATORS[name]()
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; available: {sorted(INTEGRATORS)}") from None
