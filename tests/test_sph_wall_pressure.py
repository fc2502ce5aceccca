"""Walls push and never pull (``sph.walls``): a wall particle takes no tension from the
fluid beside it (the fluid pressures it interpolates are floored at zero), so fluid in
tension does not draw particles into the walls."""
import numpy as np
import pytest

from sph.particles import BOUNDARY, FLUID
from test_sph_wall_friction import slab_on_floor


def test_a_wall_beside_fluid_in_tension_gets_no_negative_pressure():
    sim = slab_on_floor(3, 3, (0.0, 0.0, 0.0), None)
    pa = sim.particles
    fl = pa.kind == FLUID
    # stretch the slab by 1 %: the Tait pressure is then about -3.9e5 Pa
    pa.rho[fl] *= 0.99
    sim.particles = pa
    sim.evaluate()
    pa = sim.particles
    assert pa.p[pa.kind == FLUID].max() < -1e5
    walls = pa.kind == BOUNDARY
    # what the floor still gets is the Adami term's weight of the water above it within rc
    # (0.3 m): the top wall layer sees fluid at most 0.25 m above it, rho0 g 0.25 = 2.5e3 Pa.
    # (The term also carries the pressure on past the water's surface, negative above it,
    # as at rest: flooring the wall's pressure itself instead, tried, set the 3D resting
    # tank moving, its kinetic energy 12 x higher at its peak.)
    assert pa.p[walls].min() >= 0.0
    assert pa.p[walls].max() < 3e3


def test_a_heavy_inrush_at_a_dead_end_stays_inside_its_roadway():
    """4 m^3/s entering a 3.6 m roadway through a face 1.25 m high: the column falls onto
    the floor and the pile at the dead end churns.  With walls that could pull (pressure
    interpolated from fluid in tension) particles went through the floor from 2.5 s and
    the run stopped at 5.4 s; the floor holds them.  3 s covers the first leaks."""
    from coupling import detail
    from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway
    from mines.pieces import build_piece
    from sph import schemes

    m = Mine(name="heavy_inrush")
    m.nodes = [Node("IN", 0, 0, 0.0), Node("END", 8, 0, -0.16, "outlet", outlet="free")]
    m.roadways = [Roadway("H", "IN", "END", CrossSection("rectangle", 3.6, 3.0), manning_n=0.03)]
    m.inrushes = [Inrush("IN", Hydrograph("constant", rate=4.0))]
    pc = build_piece(m, "IN", stub_lengths={"H": 8.0})
    scheme = schemes.get("stable")
    lay = detail.layout(pc, 0.25, scheme)
    sim = detail.build_simulation(lay, scheme)
    sim.run(3.0)
    pa = sim.particles
    fl = pa.kind == FLUID
    z_floor, _ = detail.floor_heights(lay.shapes, pa.pos[fl])
    # no particle past the first wall layer, half a spacing behind the wall's surface (the
    # first fluid row sits dx/2 in front of it; a splash may reach into that gap, a particle
    # that had leaked is a layer or more, 0.25 m, behind it): not the floor ...
    assert z_floor.min() > -0.125
    # ... nor a side wall, 1.8 m from the axis
    _, across, _ = lay.shapes[0].local(pa.pos[fl])
    assert np.abs(across).max() < 1.8 + 0.125
