"""Ego vehicle models: the DSTP (3 DOF) and the full 10-DOF model, with one interface.

    from overtake_env.vehicle import load_vehicle, simulate
    params = load_vehicle("compact_ev")
    traj = simulate("dstp", params, controls, dt=0.01, initial_speed=25.0)
"""

from overtake_env.vehicle.models import MODELS, VehicleModel, get_model, register_model
from overtake_env.vehicle.params import P, VehicleParams, derive_dstp_tyre, load_vehicle
from overtake_env.vehicle.simulate import Trajectory, simulate

__all__ = ["MODELS", "P", "Trajectory", "VehicleModel", "VehicleParams", "derive_dstp_tyre",
           "get_model", "load_vehicle", "register_model", "simulate"]
