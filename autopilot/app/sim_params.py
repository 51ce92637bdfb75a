"""Parameters the autopilot relays to the simulator, with PX4 SIH's names: the wind a ground
station sets in flight (QGroundControl's parameter editor, MAVProxy's ``param set``).

A change (a PARAM_SET the store accepted) goes to the simulator as the same PARAM_SET over the
simulator link, before the step's reply (``HilClient``), and the simulator applies it from its
next step (``sitl.hil_server``). They are relayed only when they change: at start the
simulator's own wind (``--wind``) holds, so a stored value is not replayed into a new run.
"""
from __future__ import annotations

from dataclasses import dataclass

from autopilot.parameters import declared, param

SIH = "SIH"  # QGroundControl's group, as PX4's simulator-in-hardware parameters


@dataclass(frozen=True)
class SimulatorWindConfig:
    """The wind (the air's velocity, m/s, north and east) the simulator blows when set."""
    wind_n_mps: float = param("SIH_WIND_N", 0.0, -50.0, 50.0, "m/s",
                              "wind north (the air's velocity; 5: air moving north, pushing the vehicle north), "
                              "relayed to the simulator when set: it replaces the steady wind's north part from "
                              "the next step; at start the simulator's --wind holds", group=SIH)
    wind_e_mps: float = param("SIH_WIND_E", 0.0, -50.0, 50.0, "m/s",
                              "wind east, relayed to the simulator when set (as SIH_WIND_N)", group=SIH)


SIM_PARAMS = frozenset(d.name for d in declared(SimulatorWindConfig))
