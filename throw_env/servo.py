"""The servo's torque-speed limit, shared by the simulator and the controller's planner.

A DC servo under current control delivers up to its stall torque at rest; in the direction of
motion the torque it can add falls linearly to zero at its no-load speed (back-EMF eats the
supply voltage). Braking, against the motion, is limited by the stall torque. Pure NumPy.
"""

from __future__ import annotations

import numpy as np


def available_torque(
    qd: np.ndarray, stall_torque: np.ndarray, no_load_speed: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Torque limits ``(low, high)`` at joint speeds ``qd``, N m::

        tau_motoring(qd) = tau_stall * max(0, 1 - |qd| / qd_no_load)
        high = tau_motoring if qd > 0 else tau_stall
        low  = -tau_motoring if qd < 0 else -tau_stall

    Args:
        qd: joint speeds, rad/s, any shape broadcastable with the limits.
        stall_torque: stall torque per joint, N m.
        no_load_speed: no-load speed per joint, rad/s.
    """
    # The same formula as torque_bounds, in array form for the planner's batch check (15x
    # faster than vectorizing the scalar one); tests/test_env.py holds the two equal.
    qd = np.asarray(qd, dtype=float)
    motoring = stall_torque * np.clip(1.0 - np.abs(qd) / no_load_speed, 0.0, 1.0)
    high = np.where(qd > 0, motoring, stall_torque)
    low = -np.where(qd < 0, motoring, stall_torque)
    return low, high


def torque_bounds(qd: float, stall_torque: float, no_load_speed: float) -> tuple[float, float]:
    """The torque limits of one joint, with plain floats (the per-step fast path); the
    formula is :func:`available_torque`'s."""
    motoring = stall_torque * min(1.0, max(0.0, 1.0 - abs(qd) / no_load_speed))
    high = motoring if qd > 0 else stall_torque
    low = -motoring if qd < 0 else -stall_torque
    return low, high


def clip_torque(
    tau: tuple[float, float] | np.ndarray,
    qd: tuple[float, float] | np.ndarray,
    stall_torque: np.ndarray,
    no_load_speed: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """Two joint torques clipped to the torque-speed limit; also whether any was clipped."""
    out = np.empty(2)
    clipped = False
    for j in range(2):
        low, high = torque_bounds(float(qd[j]), float(stall_torque[j]), float(no_load_speed[j]))
        t = float(tau[j])
        out[j] = low if t < low else high if t > high else t
        clipped |= out[j] != t
    return out, clipped
