"""What the network model hands to observers and writers: the mesh and report snapshots.

This is the contract between ``floodnet`` (which computes) and ``coupling.writers``
(which write NetCDF / CSV and never compute physics).

Report values are per *mine node* and per *mine roadway* (the UGRID mesh of the
mine), not per computational cell: a roadway's discharge and velocity are those at
its mid-length face, its depth the largest of its cells.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class NetworkMesh:
    """The mine as a 1D UGRID mesh: nodes and edges (roadways)."""

    node_id: list[str]
    node_x: np.ndarray            # m
    node_y: np.ndarray            # m
    node_z: np.ndarray            # floor elevation, m
    node_kind: list[str]
    edge_id: list[str]
    edge_nodes: np.ndarray        # (n_edges, 2) int, 0-based (from, to)
    edge_length: np.ndarray       # m
    edge_height: np.ndarray       # clear height of the roadway, m
    edge_full_area: np.ndarray    # m^2
    crs: str | None = None
    mine_name: str = ""
    #: coupled SPH patches' interfaces, one (patch node, roadway, role) each; None: none
    interfaces: list | None = None


@dataclass
class Snapshot:
    """The state at one report time."""

    time: float                   # s since the inrush began
    node_depth: np.ndarray        # m, water depth above the node floor
    node_level: np.ndarray        # m, water surface (piezometric) elevation
    edge_discharge: np.ndarray    # m^3/s, positive from -> to
    edge_velocity: np.ndarray     # m/s, positive from -> to
    edge_depth: np.ndarray        # m, deepest water in the roadway: its cells and its ends (kernels.end_water_depth)
    edge_filled: np.ndarray       # fraction of the roadway's cells full to the roof (0..1)
    flooded_volume: float         # m^3 of water in the mine
    inflow_volume: float          # m^3 that entered since t = 0
    outflow_volume: float         # m^3 that left (outlets, pumps to surface) since t = 0
    #: per interface of the mesh's patches: m^3/s from the patch into the network over the
    #: report interval that ends here (negative: into the patch); None without patches
    interface_discharge: np.ndarray | None = None
    #: per interface: 1 while its patch runs, 0 once the network has the node
    interface_online: np.ndarray | None = None


@dataclass
class Summary:
    """Derived per-node and per-edge hazard metrics at the end of a run (NaN = never)."""

    arrival_time: np.ndarray          # s, first node depth >= arrival_depth
    impassable_time: np.ndarray       # s, first depth >= depth threshold or depth*speed >= hazard threshold
    max_water_depth: np.ndarray       # m
    filled_time: np.ndarray           # s, per edge: first time the roadway is full to the roof somewhere
    max_discharge: np.ndarray         # m^3/s, per edge, largest |Q|
    impassable_depth_time: np.ndarray | None = None           # s, first depth >= depth threshold
    impassable_depth_velocity_time: np.ndarray | None = None  # s, first depth*speed >= its threshold
    arrival_depth: float = 0.05       # m
    impassable_depth: float = 0.5     # m
    impassable_depth_velocity: float = 0.6  # m^2/s
    mass_balance_error: float = 0.0   # m^3, inflow - outflow - storage change
    mass_balance_relative_error: float = 0.0
    extra: dict = field(default_factory=dict)
