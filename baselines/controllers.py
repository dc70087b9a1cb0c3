"""Nonlinear (feedback-linearization) tracking controllers, in their standard forms.

The poster's two formulas are garbled in print; these are the forms meant (DESIGN.md section 2):

* **Joint space** (computed torque; Spong, Hutchinson & Vidyasagar, *Robot Modeling and
  Control*, section 8.3; Craig, *Introduction to Robotics*, section 10.6), ``e = q_d - q``::

      tau = M(q) (qdd_d + Kv edot + Kp e) + C(q, qd) qd + G(q)

* **Cartesian** (operational space; Khatib, IEEE J. Robotics and Automation 3(1), 1987),
  ``e = x_d - x`` for the hand position ``x``::

      tau = J^T Lambda (xdd_d + Kv edot + Kp e - Jdot qd) + C(q, qd) qd + G(q),
      Lambda = (J M^-1 J^T)^-1,

  which for this square, invertible ``J`` is ``M J^-1 (xdd_d + Kv edot + Kp e - Jdot qd) + C qd + G``.

With the exact model both give the linear error dynamics ``edd + Kv ed + Kp e = 0``. The
default gains put both poles at ``-omega`` with ``omega = 40 rad/s`` (``Kp = omega^2``,
``Kv = 2 omega``): fast against a ~0.4 s throw, slow enough for a 4 ms control period with one
step of delay. Angles rad, positions m, torques N m. Plain floats inside: each call costs a few
microseconds.
"""

from __future__ import annotations

import math

import numpy as np

from baselines.arm_params import ArmParams
from baselines.dynamics import inverse_dynamics_terms

DEFAULT_OMEGA = 40.0  # (rad/s) closed-loop bandwidth of the default gains
DEFAULT_KP = DEFAULT_OMEGA**2  # (1/s^2)
DEFAULT_KV = 2.0 * DEFAULT_OMEGA  # (1/s)
#: Below this |sin q2| the Cartesian controller falls back to joint space for the step.
CARTESIAN_MIN_SIN_ELBOW = 0.05


class _FeedbackLinearization:
    """The model and gains both controllers share.

    Args:
        params: the model the controller believes (with the ball as payload while it is held).
        kp: position gain, 1/s^2.
        kv: velocity gain, 1/s.

    Raises:
        ValueError: if a gain is negative or not finite.
    """

    def __init__(self, params: ArmParams, kp: float = DEFAULT_KP, kv: float = DEFAULT_KV):
        for name, value in (("kp", kp), ("kv", kv)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: gains must be finite and >= 0")
        self.params = params
        self.kp = float(kp)
        self.kv = float(kv)


class JointFeedbackLinearization(_FeedbackLinearization):
    """Computed-torque control in joint space (the same gains on both joints).

    Args:
        params: the model the controller believes (with the ball as payload while it is held).
        kp: position gain, 1/s^2.
        kv: velocity gain, 1/s.
    """

    name = "joint"

    def __call__(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        q_d: np.ndarray,
        qd_d: np.ndarray,
        qdd_d: np.ndarray,
    ) -> np.ndarray:
        """Torque ``(2,)`` N m to track ``(q_d, qd_d, qdd_d)`` from the state ``(q, qd)``."""
        q1, q2 = float(q[0]), float(q[1])
        w1, w2 = float(qd[0]), float(qd[1])
        a1 = qdd_d[0] + self.kv * (qd_d[0] - w1) + self.kp * (q_d[0] - q1)
        a2 = qdd_d[1] + self.kv * (qd_d[1] - w2) + self.kp * (q_d[1] - q2)
        return np.array(inverse_dynamics_terms(self.params, q1, q2, w1, w2, a1, a2))


class CartesianFeedbackLinearization(_FeedbackLinearization):
    """Operational-space (Cartesian) feedback linearization of the hand position.

    The reference is given in joint space (the plan) and mapped to the hand:
    ``x_d = FK(q_d)``, ``xd_d = J(q_d) qd_d``, ``xdd_d = J(q_d) qdd_d + Jdot(q_d, qd_d) qd_d``.

    Args:
        params: the model the controller believes.
        kp: position gain, 1/s^2, both axes.
        kv: velocity gain, 1/s, both axes.
    """

    name = "cartesian"

    def __init__(self, params: ArmParams, kp: float = DEFAULT_KP, kv: float = DEFAULT_KV):
        super().__init__(params, kp, kv)
        self._fallback = JointFeedbackLinearization(params, kp, kv)

    def __call__(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        q_d: np.ndarray,
        qd_d: np.ndarray,
        qdd_d: np.ndarray,
    ) -> np.ndarray:
        """Torque ``(2,)`` N m to track the hand reference implied by ``(q_d, qd_d, qdd_d)``."""
        p = self.params
        q1, q2 = float(q[0]), float(q[1])
        w1, w2 = float(qd[0]), float(qd[1])
        s2 = math.sin(q2)
        if abs(s2) < CARTESIAN_MIN_SIN_ELBOW:
            return self._fallback(q, qd, q_d, qd_d, qdd_d)
        x, xd, jac, jdot_qd = _hand_terms(p, q1, q2, w1, w2)
        x_d, xd_d, jac_d, jdot_qd_d = _hand_terms(p, q_d[0], q_d[1], qd_d[0], qd_d[1])
        xdd_d = (
            jac_d[0] * qdd_d[0] + jac_d[1] * qdd_d[1] + jdot_qd_d[0],
            jac_d[2] * qdd_d[0] + jac_d[3] * qdd_d[1] + jdot_qd_d[1],
        )
        ux = xdd_d[0] + self.kv * (xd_d[0] - xd[0]) + self.kp * (x_d[0] - x[0]) - jdot_qd[0]
        uz = xdd_d[1] + self.kv * (xd_d[1] - xd[1]) + self.kp * (x_d[1] - x[1]) - jdot_qd[1]
        # Joint accelerations a = J^-1 u, then tau = M a + C qd + G.
        j11, j12, j21, j22 = jac
        det = j11 * j22 - j12 * j21
        a1 = (j22 * ux - j12 * uz) / det
        a2 = (-j21 * ux + j11 * uz) / det
        return np.array(inverse_dynamics_terms(p, q1, q2, w1, w2, a1, a2))


def _hand_terms(
    p: ArmParams, q1: float, q2: float, w1: float, w2: float
) -> tuple[tuple[float, float], tuple[float, float], tuple[float, ...], tuple[float, float]]:
    """Hand position, velocity, Jacobian (row-major) and ``Jdot qd``, as plain floats."""
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
    w12 = w1 + w2
    x = (p.l1 * c1 + p.l2 * c12, p.l1 * s1 + p.l2 * s12)
    jac = (-p.l1 * s1 - p.l2 * s12, -p.l2 * s12, p.l1 * c1 + p.l2 * c12, p.l2 * c12)
    xd = (jac[0] * w1 + jac[1] * w2, jac[2] * w1 + jac[3] * w2)
    jdot_qd = (
        -p.l1 * c1 * w1 * w1 - p.l2 * c12 * w12 * w12,
        -p.l1 * s1 * w1 * w1 - p.l2 * s12 * w12 * w12,
    )
    return x, xd, jac, jdot_qd
