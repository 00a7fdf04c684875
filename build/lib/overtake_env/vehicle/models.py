"""The registry of ego vehicle models, so that one can replace the other with no other change.

A model is a small object with the same interface for the DSTP and the full model: its state
names, an initial state, an in-place batched ``step`` over a control interval, and the signals
(speed, sideslip, accelerations, ...) read off a batch of states. The physics lives in the pure
compiled functions of each model's module; this class only names them.
"""

from __future__ import annotations

import numpy as np

from overtake_env.vehicle import dstp
from overtake_env.vehicle.base import PARALLEL_MIN_BATCH, VehicleModel, body_signals, lateral_accel
from overtake_env.vehicle.params import VehicleParams

__all__ = ["MODELS", "PARALLEL_MIN_BATCH", "VehicleModel", "body_signals", "get_model", "lateral_accel",
           "register_model"]

def _dstp_initial(params: VehicleParams, speed: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    x = np.zeros((len(speed), dstp.N_STATES))
    x[:, dstp.S.VX] = speed
    x[:, dstp.S.YAW] = yaw
    return x


def _dstp_signals(states: np.ndarray, deriv: np.ndarray, params: VehicleParams) -> dict[str, np.ndarray]:
    return body_signals(states, deriv, dstp.S.STEER, coupled=False)


MODELS: dict[str, VehicleModel] = {
    "dstp": VehicleModel(
        name="dstp",
        state_names=tuple(m.name.lower() for m in dstp.S),
        max_step=0.01,
        initial_state=_dstp_initial,
        step_fn=dstp.dstp_step,
        signals_fn=_dstp_signals,
        parallel_step_fn=dstp.dstp_step_parallel,
        repeat_fn=dstp.dstp_repeat,
    ),
}


def register_model(model: VehicleModel) -> None:
    """Add a model to the registry (the full model is added on its first :func:`get_model`)."""
    MODELS[model.name] = model


def get_model(name: str) -> VehicleModel:
    """The model called ``name``; raises ``ValueError`` listing the known names."""
    if name not in MODELS and name == "full":  # imported on first use
        from overtake_env.vehicle import full

        register_model(full.MODEL)
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"vehicle model {name!r} is not known; expected one of "
                         f"{', '.join(sorted(MODELS))}") from None
