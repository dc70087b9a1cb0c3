"""Joint trajectories: quintic polynomials through via points (docs/design.md, section 3).

Each segment joins two knots ``(t, q, qd, qdd)`` with a quintic per joint, so a chain of
segments is continuous in position, velocity and acceleration (C2). A throw is three
segments::

    start (rest) --> wind-up (rest, the back-swing's extreme) --> release (q_r, qd_r)
                 --> follow-through (rest, inside the joint limits)

Arrays: ``q`` has shape ``(2,)`` (rad), ``qd`` rad/s, ``qdd`` rad/s^2, times in s.
"""

from __future__ import annotations

import bisect
import dataclasses
import functools

import numpy as np
import numpy.typing as npt


@dataclasses.dataclass(frozen=True)
class Knot:
    """A via point: time (s), joint angles (rad), speeds (rad/s), accelerations (rad/s^2)."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def quintic_coefficients(
    duration: float | npt.ArrayLike,
    q0: npt.ArrayLike,
    qd0: npt.ArrayLike,
    qdd0: npt.ArrayLike,
    q1: npt.ArrayLike,
    qd1: npt.ArrayLike,
    qdd1: npt.ArrayLike,
) -> np.ndarray:
    """Coefficients ``c`` (shape ``(6, n)``, or ``(6,)`` for scalar ends) of
    ``q(s) = sum_k c_k s^k``, ``s in [0, T]``, that meet position, velocity and acceleration at
    both ends (the standard quintic of Craig, ch. 7).

    Several segments at once: ``duration`` an array that broadcasts against the ends (``(S, 1)``
    durations against ``(S, n)`` ends gives ``(6, S, n)``), each segment's coefficients the
    same to the bit as its own call's (the powers of ``T`` are taken per segment, as for one)."""
    T3: float | np.ndarray
    T4: float | np.ndarray
    T5: float | np.ndarray
    if np.ndim(duration) == 0:
        T: float | np.ndarray = float(np.asarray(duration))
        T3, T4, T5 = (T**k for k in (3, 4, 5))
    else:
        T = np.asarray(duration, dtype=float)
        T3, T4, T5 = (
            np.array([t**k for t in T.ravel().tolist()]).reshape(T.shape) for k in (3, 4, 5)
        )
    q0, qd0, qdd0, q1, qd1, qdd1 = (
        np.asarray(v, dtype=float) for v in (q0, qd0, qdd0, q1, qd1, qdd1)
    )
    c0, c1, c2 = q0, qd0, qdd0 / 2.0
    h = q1 - q0 - qd0 * T - qdd0 * T * T / 2.0
    dv = qd1 - qd0 - qdd0 * T
    da = qdd1 - qdd0
    c3 = (20.0 * h - 8.0 * dv * T + da * T * T) / (2.0 * T3)
    c4 = (-30.0 * h + 14.0 * dv * T - 2.0 * da * T * T) / (2.0 * T4)
    c5 = (12.0 * h - 6.0 * dv * T + da * T * T) / (2.0 * T5)
    return np.stack(np.broadcast_arrays(c0, c1, c2, c3, c4, c5))


class PiecewiseQuintic:
    """A C2 joint trajectory through knots; holds the last knot after the end.

    Args:
        knots: at least two, with strictly increasing times.

    Raises:
        ValueError: if the times do not increase or a knot is not finite.
    """

    def __init__(self, knots: list[Knot]):
        if len(knots) < 2:
            raise ValueError(f"a trajectory needs >= 2 knots, got {len(knots)}")
        for a, b in zip(knots, knots[1:], strict=False):
            if not b.t > a.t:
                raise ValueError(f"knot times must increase: {a.t} then {b.t}")
        for k in knots:
            if not np.isfinite(
                np.concatenate([np.ravel(v) for v in (k.q, k.qd, k.qdd, k.t)])
            ).all():
                raise ValueError(
                    f"knot at t = {k.t} is not finite: q={k.q}, qd={k.qd}, qdd={k.qdd}"
                )
        self.knots = list(knots)
        self._times = np.array([k.t for k in knots])
        # Every segment's quintic at once: (6, segments, joints), then segment first.
        q, qd, qdd = (np.array([getattr(k, f) for k in knots]) for f in ("q", "qd", "qdd"))
        coeffs = quintic_coefficients(
            np.diff(self._times)[:, None], q[:-1], qd[:-1], qdd[:-1], q[1:], qd[1:], qdd[1:]
        )
        self._coeff_array = np.ascontiguousarray(np.moveaxis(coeffs, 0, 1))  # (segments, 6, joints)

    @functools.cached_property
    def _coeff_lists(self) -> list[list[tuple[float, ...]]]:
        """Per segment, per joint: the six coefficients as floats (:meth:`evaluate`'s)."""
        return [[tuple(map(float, c[:, j])) for j in range(c.shape[1])] for c in self._coeff_array]

    @functools.cached_property
    def _time_list(self) -> list[float]:
        return [float(t) for t in self._times]

    @property
    def start_time(self) -> float:
        return float(self._times[0])

    @property
    def end_time(self) -> float:
        return float(self._times[-1])

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired ``(q, qd, qdd)`` at time ``t``; before the start and after the end the first
        and last knots hold."""
        q, qd, qdd = self.evaluate(t)
        return np.array(q), np.array(qd), np.array(qdd)

    def evaluate(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`__call__` with plain-float lists: the per-control-step fast path."""
        times = self._time_list
        if t <= times[0]:
            k = self.knots[0]
            return list(k.q), list(k.qd), list(k.qdd)
        if t >= times[-1]:
            k = self.knots[-1]
            return list(k.q), list(k.qd), list(k.qdd)
        i = bisect.bisect_right(times, t) - 1
        s = t - times[i]
        q, qd, qdd = [], [], []
        for c0, c1, c2, c3, c4, c5 in self._coeff_lists[i]:
            q.append(c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5)))))
            qd.append(c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5))))
            qdd.append(2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5)))
        return q, qd, qdd

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` at each time, each of shape ``(len(times), 2)``: :meth:`evaluate` for
        an array of times at once, with the same operations in the same order."""
        t = np.asarray(times, dtype=float)
        knots = self._times
        seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(self._coeff_array) - 1)
        c = self._coeff_array[seg]  # (n, 6, 2)
        s = (t - knots[seg])[:, None]
        c0, c1, c2, c3, c4, c5 = (c[:, i] for i in range(6))
        q = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        qd = c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
        qdd = 2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
        first, last = self.knots[0], self.knots[-1]
        for mask, knot in ((t <= knots[0], first), (t >= knots[-1], last)):
            q[mask], qd[mask], qdd[mask] = knot.q, knot.qd, knot.qdd
        return q, qd, qdd
