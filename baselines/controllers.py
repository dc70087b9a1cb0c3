"""Nonlinear (feedback-linearization) tracking controllers, in their standard forms.

The poster's two formulas are garbled in print; these are the forms meant (docs/design.md,
section 2):

* **Joint space** (computed torque; Spong, Hutchinson & Vidyasagar, *Robot Modeling and
  Control*, section 8.3; Craig, *Introduction to Robotics*, section 10.6), ``e = q_d - q``::

      tau = M(q) (qdd_d + Kv edot + Kp e) + C(q, qd) qd + G(q)

* **Cartesian** (operational space; Khatib, IEEE J. Robotics and Automation 3(1), 1987),
  ``e = x_d - x`` for the hand position ``x``::

      tau = J^T Lambda (xdd_d + Kv edot + Kp e - Jdot qd) + C(q, qd) qd + G(q),
      Lambda = (J M^-1 J^T)^-1,

  which for this square, invertible ``J`` is ``M J^-1 (xdd_d + Kv edot + Kp e - Jdot qd) + C qd + G``.

  Given the servo's torque-speed limit, it hands over to the joint law whenever its own
  torque is beyond what the servo can deliver (:meth:`CartesianFeedbackLinearization.torque`).

With the exact model both give the linear error dynamics ``edd + Kv ed + Kp e = 0``. The
default gains put both poles at ``-omega`` with ``omega = 40 rad/s`` (``Kp = omega^2``,
``Kv = 2 omega``): fast against a ~0.4 s throw, slow enough for a 4 ms control period with one
step of delay. Angles rad, positions m, torques N m. Plain floats inside: each call costs a few
microseconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from baselines.arm_params import ArmParams
from baselines.dynamics import inverse_dynamics_terms
from baselines.kinematics import hand_terms
from throw_env.servo import torque_bounds

#: Joint or hand quantities per joint: a ``(2,)`` array or a pair of floats.
Vector = np.ndarray | Sequence[float]

DEFAULT_OMEGA = 40.0  # (rad/s) closed-loop bandwidth of the default gains
DEFAULT_KP = DEFAULT_OMEGA**2  # (1/s^2)
DEFAULT_KV = 2.0 * DEFAULT_OMEGA  # (1/s)
#: The servo's limit as a controller knows it: ``(stall torque 1, stall torque 2, no-load speed
#: 1, no-load speed 2)``, N m and rad/s (:func:`throw_env.servo.torque_bounds`).
ServoLimits = tuple[float, float, float, float]
#: The Cartesian controller's hand-over to joint space near the straight-arm singularity: at
#: ``|sin q2|`` of 0.10 and above it is fully Cartesian, at 0.05 and below fully joint-space,
#: and in between it blends the two commanded accelerations linearly, so the torque has no jump.
CARTESIAN_BLEND = (0.05, 0.10)


class _FeedbackLinearization:
    """The model, the gains and the control law both controllers share: a commanded joint
    acceleration ``a`` (each subclass's :meth:`acceleration`), then ``tau = M a + C qd + G``.

    Args:
        params: the model the controller believes (with the ball as payload while it is held).
        kp: position gain, 1/s^2.
        kv: velocity gain, 1/s.

    Raises:
        ValueError: if a gain is negative or not finite.
    """

    name = ""

    def __init__(self, params: ArmParams, kp: float = DEFAULT_KP, kv: float = DEFAULT_KV):
        for name, value in (("kp", kp), ("kv", kv)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: gains must be finite and >= 0")
        self.params = params
        self.kp = float(kp)
        self.kv = float(kv)

    def __call__(
        self, q: Vector, qd: Vector, q_d: Vector, qd_d: Vector, qdd_d: Vector
    ) -> np.ndarray:
        """Torque ``(2,)`` N m to track the planned ``(q_d, qd_d, qdd_d)`` (rad, rad/s, rad/s^2)
        from the state ``(q, qd)``."""
        return np.array(
            self.torque(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]), q_d, qd_d, qdd_d)
        )

    def torque(
        self, q1: float, q2: float, w1: float, w2: float, q_d: Vector, qd_d: Vector, qdd_d: Vector
    ) -> tuple[float, float]:
        """:meth:`__call__` on plain floats (the per-step fast path): ``(tau1, tau2)``, N m."""
        a1, a2 = self.acceleration(q1, q2, w1, w2, q_d, qd_d, qdd_d)
        return inverse_dynamics_terms(self.params, q1, q2, w1, w2, a1, a2)

    def acceleration(
        self, q1: float, q2: float, w1: float, w2: float, q_d: Vector, qd_d: Vector, qdd_d: Vector
    ) -> tuple[float, float]:
        """The commanded joint acceleration, rad/s^2."""
        raise NotImplementedError


class JointFeedbackLinearization(_FeedbackLinearization):
    """Computed-torque control in joint space (the same gains on both joints)::

        a = qdd_d + Kv (qd_d - qd) + Kp (q_d - q)

    Args:
        params: the model the controller believes (with the ball as payload while it is held).
        kp: position gain, 1/s^2.
        kv: velocity gain, 1/s.
    """

    name = "joint"

    def acceleration(
        self, q1: float, q2: float, w1: float, w2: float, q_d: Vector, qd_d: Vector, qdd_d: Vector
    ) -> tuple[float, float]:
        a1 = qdd_d[0] + self.kv * (qd_d[0] - w1) + self.kp * (q_d[0] - q1)
        a2 = qdd_d[1] + self.kv * (qd_d[1] - w2) + self.kp * (q_d[1] - q2)
        return a1, a2


class CartesianFeedbackLinearization(_FeedbackLinearization):
    """Operational-space (Cartesian) feedback linearization of the hand position::

        u = xdd_d + Kv (xd_d - xd) + Kp (x_d - x) - Jdot qd,   a = J^-1 u

    The reference is given in joint space (the plan) and mapped to the hand:
    ``x_d = FK(q_d)``, ``xd_d = J(q_d) qd_d``, ``xdd_d = J(q_d) qdd_d + Jdot(q_d, qd_d) qd_d``.
    Near the straight-arm singularity (``J`` nearly singular) it hands over to the joint law
    smoothly: :meth:`cartesian_weight` is the share of the Cartesian acceleration.

    With ``servo`` limits it also hands over where its torque would leave the servo's
    torque-speed limit (:meth:`torque`). That is where the law fails: when the tracking error
    is not small against the distance to the straight arm (a heavy elbow rotor lagging the
    plan), the hand error is no longer a first-order measure of the joint error, and ``J^-1``
    of the centripetal mismatch ``Jdot(q_d, qd_d) qd_d - Jdot(q, qd) qd`` and of
    ``(J(q_d) - J(q)) (qdd_d + Kv qd_d)`` asks for torques many times the servo's; clipped joint
    by joint, that command drives the shoulder backwards and loses the swing.

    Args:
        params: the model the controller believes.
        kp: position gain, 1/s^2, both axes.
        kv: velocity gain, 1/s, both axes.
        servo: the servo's limit (:data:`ServoLimits`); None: the plain law, no servo hand-over.
    """

    name = "cartesian"

    def __init__(
        self,
        params: ArmParams,
        kp: float = DEFAULT_KP,
        kv: float = DEFAULT_KV,
        servo: ServoLimits | None = None,
    ):
        super().__init__(params, kp, kv)
        self._fallback = JointFeedbackLinearization(params, kp, kv)
        self.servo = servo
        #: The Cartesian share of the last :meth:`torque` call after the servo hand-over: 1 when
        #: the Cartesian torque fits the servo (or there is no ``servo``), else below 1.
        self.servo_share = 1.0

    @staticmethod
    def cartesian_weight(q2: float) -> float:
        """The Cartesian law's share of the commanded acceleration at elbow angle ``q2``: 1 above
        ``|sin q2| = 0.10``, 0 below 0.05, linear between (:data:`CARTESIAN_BLEND`)."""
        low, high = CARTESIAN_BLEND
        return min(1.0, max(0.0, (abs(math.sin(q2)) - low) / (high - low)))

    def torque(
        self, q1: float, q2: float, w1: float, w2: float, q_d: Vector, qd_d: Vector, qdd_d: Vector
    ) -> tuple[float, float]:
        """``(tau1, tau2)``, N m: ``tau_C = M a + C qd + G`` of :meth:`acceleration`, or, where
        ``tau_C`` is outside the servo's limit ``[low(qd), high(qd)]`` (at the joint speeds,
        :func:`throw_env.servo.torque_bounds`), its blend with the joint law's torque ``tau_J``
        with the largest Cartesian share that fits::

            tau = tau_J + s (tau_C - tau_J),   s = max {s in [0, 1] : low <= tau <= high}

        (``s = 0``, the joint law, if no share fits; the caller clips it). The share is
        :attr:`servo_share`."""
        tau_c = super().torque(q1, q2, w1, w2, q_d, qd_d, qdd_d)
        self.servo_share = 1.0
        if self.servo is None:
            return tau_c
        s1, s2, n1, n2 = self.servo
        bounds = (torque_bounds(w1, s1, n1), torque_bounds(w2, s2, n2))
        if all(low <= t <= high for t, (low, high) in zip(tau_c, bounds, strict=True)):
            return tau_c
        a1, a2 = self._fallback.acceleration(q1, q2, w1, w2, q_d, qd_d, qdd_d)
        tau_j = inverse_dynamics_terms(self.params, q1, q2, w1, w2, a1, a2)
        # Each joint's limit holds on an interval of shares; the largest share in all of them.
        least, most = 0.0, 1.0
        for c, j, (low, high) in zip(tau_c, tau_j, bounds, strict=True):
            d = c - j
            if d == 0.0:
                if not low <= j <= high:
                    least, most = 1.0, 0.0
                continue
            s_low, s_high = sorted(((low - j) / d, (high - j) / d))
            least, most = max(least, s_low), min(most, s_high)
        share = most if least <= most else 0.0
        self.servo_share = share
        return tau_j[0] + share * (tau_c[0] - tau_j[0]), tau_j[1] + share * (tau_c[1] - tau_j[1])

    def acceleration(
        self, q1: float, q2: float, w1: float, w2: float, q_d: Vector, qd_d: Vector, qdd_d: Vector
    ) -> tuple[float, float]:
        weight = self.cartesian_weight(q2)
        if weight == 0.0:
            return self._fallback.acceleration(q1, q2, w1, w2, q_d, qd_d, qdd_d)
        c1, c2 = self._cartesian(q1, q2, w1, w2, q_d, qd_d, qdd_d)
        if weight == 1.0:
            return c1, c2
        j1, j2 = self._fallback.acceleration(q1, q2, w1, w2, q_d, qd_d, qdd_d)
        return weight * c1 + (1.0 - weight) * j1, weight * c2 + (1.0 - weight) * j2

    def _cartesian(
        self, q1: float, q2: float, w1: float, w2: float, q_d: Vector, qd_d: Vector, qdd_d: Vector
    ) -> tuple[float, float]:
        p = self.params
        x, xd, jac, jdot_qd = hand_terms(p, q1, q2, w1, w2)
        x_d, xd_d, jac_d, jdot_qd_d = hand_terms(p, q_d[0], q_d[1], qd_d[0], qd_d[1])
        xdd_d = (
            jac_d[0] * qdd_d[0] + jac_d[1] * qdd_d[1] + jdot_qd_d[0],
            jac_d[2] * qdd_d[0] + jac_d[3] * qdd_d[1] + jdot_qd_d[1],
        )
        ux = xdd_d[0] + self.kv * (xd_d[0] - xd[0]) + self.kp * (x_d[0] - x[0]) - jdot_qd[0]
        uz = xdd_d[1] + self.kv * (xd_d[1] - xd[1]) + self.kp * (x_d[1] - x[1]) - jdot_qd[1]
        j11, j12, j21, j22 = jac
        det = j11 * j22 - j12 * j21
        return (j22 * ux - j12 * uz) / det, (-j21 * ux + j11 * uz) / det
