"""The servo: its torque-speed limit, how the limit moves with the supply voltage, and the bus
between a command and the joints.

A DC servo under current (torque) control delivers up to its stall torque at rest; in the
direction of motion the torque it can add falls linearly to zero at its no-load speed (the
back-EMF eats the supply voltage). Braking, against the motion, is limited by the stall torque.
Both ends of the line scale with the supply voltage: :class:`ServoCurve` interpolates the
datasheet's points (the MJCF's ``servo_*`` numerics). The limit functions are pure NumPy and
shared by the simulator and the controller's planner.

:class:`ServoBus` is the simulator's actuator pipeline: what a command goes through before it
reaches the joints (a bus delay of whole control steps for the torques and the release alike,
Gaussian current-sensing noise, then the torque-speed limit). The analytic model does not know
it.
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

#: MJCF custom numerics of the servo (``arm.xml``).
VOLTAGE = "servo_voltage"
STALL_TORQUE = "servo_stall_torque"
NO_LOAD_SPEED = "servo_no_load_speed"
SUPPLY_VOLTAGE = "supply_voltage"
#: The servo's allowed input, V (ROBOTIS XW540-T140-R e-Manual: 10.0-14.8 V).
INPUT_VOLTAGE = (10.0, 14.8)


@dataclasses.dataclass(frozen=True)
class ServoCurve:
    """The datasheet's torque-speed points: at ``voltage[k]`` V the stall torque is
    ``stall_torque[k]`` N m and the no-load speed ``no_load_speed[k]`` rad/s.

    :meth:`at` interpolates linearly between points and extrapolates the end segments linearly
    (down to the servo's 10 V minimum input).
    """

    voltage: tuple[float, ...]
    stall_torque: tuple[float, ...]
    no_load_speed: tuple[float, ...]

    @classmethod
    def from_mjmodel(cls, model: Any) -> ServoCurve:
        """The curve of the MJCF's ``servo_voltage``, ``servo_stall_torque`` and
        ``servo_no_load_speed`` numerics."""

        def read(name: str) -> tuple[float, ...]:
            return tuple(float(v) for v in model.numeric(name).data)

        return cls(read(VOLTAGE), read(STALL_TORQUE), read(NO_LOAD_SPEED))

    def at(self, volts: float) -> tuple[float, float]:
        """``(stall torque N m, no-load speed rad/s)`` at a supply of ``volts``.

        Raises:
            ValueError: outside the servo's input range.
        """
        low, high = INPUT_VOLTAGE
        if not low - 1e-9 <= volts <= high + 1e-9:
            raise ValueError(
                f"supply voltage {volts:.3g} V is outside the servo's input range [{low}, {high}] V"
            )
        return _linear(volts, self.voltage, self.stall_torque), _linear(
            volts, self.voltage, self.no_load_speed
        )


def _linear(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    """Piecewise-linear ``y(x)`` through the points, extrapolating the end segments."""
    k = 0 if x <= xs[1] else len(xs) - 2 if x >= xs[-2] else int(np.searchsorted(xs, x)) - 1
    return ys[k] + (ys[k + 1] - ys[k]) * (x - xs[k]) / (xs[k + 1] - xs[k])


def nominal_limits(model: Any) -> tuple[float, float]:
    """``(stall torque N m, no-load speed rad/s)`` of a model's servos at its own
    ``supply_voltage`` (both joints carry the same servo)."""
    volts = float(model.numeric(SUPPLY_VOLTAGE).data[0])
    return ServoCurve.from_mjmodel(model).at(volts)


def available_torque(
    qd: np.ndarray, stall_torque: np.ndarray | float, no_load_speed: np.ndarray | float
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
    # faster than vectorizing the scalar one); a test holds the two equal.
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
    tau: Sequence[float] | np.ndarray,
    qd: Sequence[float] | np.ndarray,
    stall_torque: Sequence[float] | np.ndarray,
    no_load_speed: Sequence[float] | np.ndarray,
) -> tuple[np.ndarray, bool]:
    """Two joint torques clipped to the torque-speed limit; also whether any was clipped."""
    t1, t2, c = clip_torque_pair(
        float(tau[0]), float(tau[1]), float(qd[0]), float(qd[1]),
        float(stall_torque[0]), float(stall_torque[1]),
        float(no_load_speed[0]), float(no_load_speed[1]),
    )  # fmt: skip
    return np.array([t1, t2]), c


def clip_torque_pair(
    t1: float, t2: float, w1: float, w2: float, s1: float, s2: float, n1: float, n2: float
) -> tuple[float, float, bool]:
    """Two joints' torques ``t1, t2`` (N m) clipped to their torque-speed limits at speeds
    ``w1, w2`` (rad/s), with stall torques ``s1, s2`` and no-load speeds ``n1, n2``: the plain
    float fast path of :func:`clip_torque`. Returns ``(t1', t2', whether either was clipped)``."""
    low, high = torque_bounds(w1, s1, n1)
    c1 = low if t1 < low else high if t1 > high else t1
    low, high = torque_bounds(w2, s2, n2)
    c2 = low if t2 < low else high if t2 > high else t2
    return c1, c2, (c1 != t1) or (c2 != t2)


def clip_torques(
    tau: np.ndarray, qd: np.ndarray, stall_torque: np.ndarray, no_load_speed: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Many arms' joint torques clipped to their torque-speed limits at once: ``tau`` (N m) and
    ``qd`` (rad/s), ``(n, 2)``; ``stall_torque`` (N m) and ``no_load_speed`` (rad/s), ``(n, 2)``
    or one per joint, ``(2,)``.
    Returns the clipped torques ``(n, 2)`` and, per arm, whether either joint was clipped
    ``(n,)``: :func:`clip_torque_pair` row by row, to the bit (the same operations on arrays)."""
    low, high = available_torque(qd, stall_torque, no_load_speed)
    clipped = np.minimum(np.maximum(tau, low), high)
    return clipped, (clipped != tau).any(axis=1)


class ServoBus:
    """Delay, noise and the torque-speed limit between a command and the joints.

    Torque and release commands travel together: what the agent sends at control step ``k``
    arrives at step ``k + delay_steps``.

    Args:
        stall_torque: per joint, N m.
        no_load_speed: per joint, rad/s.

    Call :meth:`reset` at the start of every episode with that episode's perturbation.
    """

    def __init__(self, stall_torque: np.ndarray, no_load_speed: np.ndarray):
        self._set_limits(stall_torque, no_load_speed)
        self.delay_steps = 0
        self.torque_noise = 0.0
        self._queue: collections.deque[tuple[Sequence[float], bool]] = collections.deque(
            [], maxlen=1
        )
        self.saturated_steps = 0

    def reset(
        self,
        delay_steps: int,
        torque_noise: float,
        stall_torque: np.ndarray | None = None,
        no_load_speed: np.ndarray | None = None,
    ) -> None:
        """Empty the bus: ``delay_steps`` idle commands (zero torque, no release) in flight,
        noise std ``torque_noise`` (a fraction of the stall torque), and the torque-speed line
        of this episode's supply voltage if given."""
        self.delay_steps = int(delay_steps)
        self.torque_noise = float(torque_noise)
        self._set_limits(
            self.stall_torque if stall_torque is None else stall_torque,
            self.no_load_speed if no_load_speed is None else no_load_speed,
        )
        idle: tuple[Sequence[float], bool] = ((0.0, 0.0), False)
        self._queue = collections.deque([idle] * self.delay_steps, maxlen=self.delay_steps + 1)
        self.saturated_steps = 0

    def _set_limits(self, stall_torque: Any, no_load_speed: Any) -> None:
        self.stall_torque = np.asarray(stall_torque, dtype=float).copy()
        self.no_load_speed = np.asarray(no_load_speed, dtype=float).copy()
        s, n = self.stall_torque, self.no_load_speed
        self._limits = (float(s[0]), float(s[1]), float(n[0]), float(n[1]))

    def transmit(
        self,
        tau_command: Sequence[float],
        release: bool,
        qd: Sequence[float] | np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[tuple[float, float], bool]:
        """What the servos act on this control step for a new command: the torque the joints
        get (N m per joint: the command of ``delay_steps`` steps ago, plus noise, clipped to the
        torque-speed limit at the joint speeds ``qd``, rad/s) and whether that old command asked
        for the release. Counts a clipped step in ``saturated_steps``.

        The same as :meth:`delayed`, then :meth:`noisy`, then the limit
        (:func:`clip_torque_pair`); a vector env runs the first two per arm and the limit for
        all its arms at once (:func:`clip_torques`)."""
        tau, release_now = self.delayed(tau_command, release)
        t1, t2 = self.noisy(tau, rng)
        s1, s2, n1, n2 = self._limits
        c1, c2, clipped = clip_torque_pair(t1, t2, float(qd[0]), float(qd[1]), s1, s2, n1, n2)
        self.saturated_steps += clipped
        return (c1, c2), release_now

    def delayed(self, tau_command: Sequence[float], release: bool) -> tuple[Sequence[float], bool]:
        """Queue a new command; return the one that reaches the servos this control step (sent
        ``delay_steps`` steps ago: the torques, N m, and whether it asked for the release)."""
        if not self.delay_steps:
            return tau_command, bool(release)
        self._queue.append((tau_command, bool(release)))
        return self._queue[0]

    def noisy(self, tau: Sequence[float], rng: np.random.Generator) -> tuple[float, float]:
        """The torques ``tau`` (N m) plus this step's current-sensing noise: Gaussian, std
        ``torque_noise`` times the stall torque, drawn from ``rng`` (nothing is drawn when the
        noise is off)."""
        t1, t2 = float(tau[0]), float(tau[1])
        if self.torque_noise > 0:
            noise = rng.normal(0.0, self.torque_noise, 2) * self.stall_torque
            t1, t2 = t1 + float(noise[0]), t2 + float(noise[1])
        return t1, t2

    def brake(self, qd1: float, qd2: float, gain: float) -> tuple[float, float]:
        """A viscous brake ``-gain * qd`` (N m s/rad times rad/s) per joint, inside the
        torque-speed limit; it bypasses the bus (the servo's own position hold after release)."""
        s1, s2, n1, n2 = self._limits
        c1, c2, _ = clip_torque_pair(-gain * qd1, -gain * qd2, qd1, qd2, s1, s2, n1, n2)
        return c1, c2
