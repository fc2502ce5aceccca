"""The elastic energy the run log reports, ``e(rho) = int p / rho^2 drho``, is exact to
rounding however small the compression: a weakly compressible run sits at
``rho / rho0 - 1 ~ 1e-3``, where the closed forms cancel to a millionth of their terms."""
from decimal import Decimal, getcontext

import pytest

from sph import equations as eq

RHO0, C0 = 1000.0, 30.0


def elastic_energy_exact(eos, rho):
    """The closed forms in 60-digit decimal arithmetic (J/kg)."""
    getcontext().prec = 60
    rho0, c0, r = Decimal(RHO0), Decimal(C0), Decimal(rho)
    if eos == eq.LINEAR:
        return float(rho0 * c0 * c0 * ((r / rho0).ln() + rho0 / r - 1))
    g = Decimal(eq.TAIT_GAMMA)
    b = rho0 * c0 * c0 / g
    return float(b * ((r ** (g - 1) - rho0 ** (g - 1)) / ((g - 1) * rho0 ** g) + 1 / r - 1 / rho0))


@pytest.mark.parametrize("eos", [eq.LINEAR, eq.TAIT])
@pytest.mark.parametrize("d", [1e-9, -1e-9, 1e-6, -3e-5, 1e-3, -1e-3, 0.049, -0.049, 0.051, 0.2, -0.3, 0.5])
def test_elastic_energy_is_exact_to_rounding_near_rest_and_far_from_it(eos, d):
    rho = RHO0 * (1.0 + d)
    e = eq.elastic_energy(eos, rho, RHO0, C0, -1e300)
    # a few ulp: the series (linear, |d| < 0.05) and the expanded binomial (Tait) add
    # ~15 positive terms; measured at most 3.1e-15
    assert e == pytest.approx(elastic_energy_exact(eos, rho), rel=1e-14)


def test_a_clipped_equation_of_state_stores_no_energy_in_expansion():
    assert eq.elastic_energy(eq.LINEAR, 0.999 * RHO0, RHO0, C0, 0.0) == 0.0
    assert eq.elastic_energy(eq.LINEAR, 1.001 * RHO0, RHO0, C0, 0.0) > 0.0
