"""SPH walls of rock resist as Manning's formula says: a straight roadway at uniform
flow runs at the normal depth of its Manning n (``sph.walls``, "Wall friction";
the full study over discharge, roughness and slope: benchmarks/sph_uniform_flow.py,
docs/sph.md)."""
import math

import numpy as np

from coupling import detail
from floodnet.geometry import normal_depth as floodnet_normal_depth
from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway
from mines.pieces import build_piece
from sph import schemes

SECTION = CrossSection("rectangle", 3.6, 3.0)


def normal_depth(q, n, slope):
    code, w, h, top = SECTION.params
    return floodnet_normal_depth(code, w, h, top, n, slope, q)


def test_a_rock_roadway_at_uniform_flow_runs_at_mannings_normal_depth():
    q, n, slope, length, dx = 1.0, 0.030, 0.02, 16.0, 0.25
    m = Mine(name="uniform")
    m.nodes = [Node("IN", 0, 0, 0.0), Node("END", length, 0, -slope * length, "outlet", outlet="free")]
    m.roadways = [Roadway("R", "IN", "END", SECTION, manning_n=n)]
    m.inrushes = [Inrush("IN", Hydrograph("constant", rate=q))]
    pc = build_piece(m, "IN", stub_lengths={"R": length})
    scheme = schemes.get("stable")
    lay = detail.layout(pc, dx, scheme)
    lay.start_fluid = np.zeros((0, 3))
    sim = detail.build_simulation(lay, scheme)
    probe = detail.ProbeSection("R", lay.shapes[0], lay.back[0] + 0.5 * length * math.hypot(1.0, slope),
                                pc.stubs[0].width, 1.0)
    means = detail.ProbeMeans([probe])
    sim.run(10.0)
    means.take()
    sim.run(14.0, observers=[means])
    depth, discharge = means.take()
    # the water has reached the probe's slab and runs through it at the inflow (it is still
    # filling the roadway beyond: 1.2 % short at 14 s)
    assert abs(discharge / q - 1) < 0.03
    # Manning's normal depth for this roadway is 0.190 m (three quarters of a particle).
    # The 50 m roadway of the benchmark settles 2.6-3.0 % under it; this short run reads 3.3 %
    # under.  8 %: that and a margin (the benchmark's other flows lie within 12 %), while
    # the log law alone (before the film terms) ran 22 % under (n read 0.020 for 0.030)
    assert abs(depth / normal_depth(q, n, slope) - 1) < 0.08
