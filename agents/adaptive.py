"""The classical adaptive baseline of a match: correct the next throw's release speed and
release time from the misses so far, through the analytic sensitivity of the landing to them.

Model. A robot the analytic model gets wrong throws every throw of a match with the same
errors: it loses speed (friction, damping, a sagging battery) and lets go late (the bus delay,
the gripper's latency). Throw ``k`` was corrected by the speed change ``sigma_k`` (the speed
scale less 1) and the release-time shift ``tau_k`` (s), and landed ``e_k`` (m, along x) from
its target. Linearised about its plan, the correction ``c* = (sigma*, tau*)`` that would have
landed it on target satisfies

    y_k = S_k sigma_k + T_k tau_k - e_k = S_k sigma* + T_k tau*

with the sensitivities of the landing from the projectile maths at throw ``k``'s planned
release: ``S_k = d x / d sigma`` (the release velocity scaled) and ``T_k = d x / d t`` (the
release moved along the planned swing: the hand's position and velocity a little later). The
landing of a release at ``p`` with velocity ``v`` is where the drag-free flight comes down
through the target's height: ``x = p_x + v_x T`` with ``T`` the descending root of
``z = p_z + v_z T - g T^2 / 2``. Both are evaluated once per plan and never updated from data:
a fixed-Jacobian Newton step with the signed error fed back along the throw. Ploeger and Peters
("Task-Error Residual Learning for Real-Robot Five-Ball Juggling", arXiv:2606.16978, 2026)
compared residual learners for repeated throws and found this simplest combination of
directional error feedback and an analytic prior the most reliable.

Over the throws so far, the regularised least-squares (maximum a posteriori) estimate is

    c* = (A^T A + sigma_e^2 P^-1)^-1 A^T y,    A = [S_k, T_k] per row,   P = diag(s_v^2, s_t^2)

with a per-throw scatter ``sigma_e`` of 5 mm (gripper jitter, torque noise) and prior spreads
``s_v`` = 3 % of speed and ``s_t`` = 5 ms: after one throw it splits the miss between speed
and timing by the priors; each throw to another target (other ratios ``S_k / T_k``) tells them
apart, and more throws average the scatter. The next throw is corrected by ``c*``: action
``(sigma* / max_speed_change, 0, tau* / max_time_change)``, clipped to the box (the env rounds
the time shift to control steps; the estimate uses the shift as applied).

It acts on :class:`agents.match.ThrowArmMatchEnv` observations and has SB3's ``predict``.

The arc hold. A flat arc and a steep one can land alike, so the landing offsets above cannot
tell a robot whose arm lags its plan, and lets go on a flatter arc than the model's, from one
that does not; on the basket the flat arc meets the near rim (``docs/results/basket-rim-outs.md``).
After throw ``k`` the robot knows the direction its hand's velocity left in, ``theta_k`` (rad
above the horizontal; a real arm's joint encoders and kinematics give it, here it is the
simulator's hand velocity at the release), and the plan predicts ``phi_k + w_k s_k`` for it
(``phi_k`` the planned release angle, ``s_k`` the release shift as applied,
:func:`applied_shift`, s; ``w_k`` the planned hand velocity's turn rate just after the release,
:func:`turn_rate`, rad/s). Their difference is the arc's lag, ``lag_k = theta_k - phi_k - w_k
s_k`` (:func:`release_arc`; negative: flatter than the model's). With ``base="arc_hold"`` a match
delays each later throw's release by :func:`arc_hold_delay`, ``-mean(lag) / mean(w)`` s when the
mean lag is negative (the control steps the plan says turn the hand that far up) and 0 otherwise
(a steeper release than planned scores; the rule's one setting, read off the tuning matches),
on top of the classical update's action.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.match import (
    CONTEXT_NAMES,
    HISTORY_NAMES,
    OFFSET_SCALE,
    RELEASE_NAMES,
    RELEASE_SCALES,
    ThrowArmMatchEnv,
)
from baselines.arm_params import ArmParams
from baselines.kinematics import forward_kinematics, jacobian
from baselines.planning import ThrowPlan, ThrowPlanner, physics_of, release_shift
from throw_env import ballistics, validation
from throw_env.errors import ConfigError

#: Scatter of a throw's landing that no correction removes, m; the prior spreads of the
#: speed change (fraction) and of the timing (s).
SCATTER = 0.005
PRIOR_SPEED = 0.03
PRIOR_TIME = 0.005


def landing_x(position: np.ndarray, velocity: np.ndarray, height: float, g: float) -> float:
    """Where a drag-free ball released at ``position`` with ``velocity`` (``(x, z)``, m and
    m/s) comes down through ``height``: ``p_x + v_x T``, NaN if it never gets that high."""
    state = (float(position[0]), float(position[1]), float(velocity[0]), float(velocity[1]))
    crossing = ballistics.free_flight_crossing(state, height, g)
    return math.nan if crossing is None else crossing[0]


def sensitivities(
    planner: ThrowPlanner, plan: ThrowPlan, height: float, ds: float = 1e-4, dt: float = 5e-4
) -> tuple[float, float]:
    """``(S, T)``: the landing's change per unit speed change (m) and per second of later
    release (m/s) at ``plan``'s release (central differences of :func:`landing_x`)."""
    g = planner.params.g
    p, v = plan.release_position, plan.release_velocity
    speed = (landing_x(p, v * (1 + ds), height, g) - landing_x(p, v * (1 - ds), height, g)) / (
        2 * ds
    )

    def at(t: float) -> float:
        q, qd, _ = plan.trajectory.sample(np.array([t]))
        hand = planner.shoulder + forward_kinematics(planner.params, q[0])
        return landing_x(hand, jacobian(planner.params, q[0]) @ qd[0], height, g)

    timing = (at(plan.release_time + dt) - at(plan.release_time - dt)) / (2 * dt)
    return speed, timing


@dataclasses.dataclass(frozen=True)
class PastThrow:
    """One past throw of a match as the classical update reads it: its target (m), the
    sensitivities ``s`` (m) and ``t`` (m/s) of its landing there (:func:`sensitivities`), its
    speed change ``sigma`` and release shift ``tau`` (s) as applied, its landing offset
    along x (m, landing minus target), and, from a match with ``release_state``, its release
    errors ``(e, l, a)`` (fraction, s, rad: :func:`agents.match.release_errors`)."""

    target_x: float
    target_z: float
    s: float
    t: float
    sigma: float
    tau: float
    offset: float
    release: tuple[float, float, float] | None = None


class NewtonAdaptivePolicy:
    """Throw-to-throw correction of the release speed and time by a fixed-Jacobian Newton
    (regularised least-squares) update (module docstring).

    Args:
        env: a :class:`agents.match.ThrowArmMatchEnv` (or a wrapper of one): its layout,
            correction bounds and the analytic planner of its throw env are read.
        scatter: m; prior_speed: fraction; prior_time: s (module docstring).

    Raises:
        ConfigError: for an ``env`` that is not a ThrowArmMatch-v0 env (or not an env at all).
        ValueError: for a ``scatter``, ``prior_speed`` or ``prior_time`` that is not a finite
            number > 0; from a call, for an observation that is not the match's (its length)
            or has a NaN or infinite entry.
    """

    def __init__(
        self,
        env: Any,
        scatter: float = SCATTER,
        prior_speed: float = PRIOR_SPEED,
        prior_time: float = PRIOR_TIME,
        _as_base: bool = False,
    ) -> None:
        match = getattr(env, "unwrapped", None)
        if not isinstance(match, ThrowArmMatchEnv):
            raise ConfigError(
                f"env = {env!r} is not a ThrowArmMatch-v0 env: NewtonAdaptivePolicy reads a "
                "match's layout (gym.make('ThrowArmMatch-v0') or a wrapper of one)"
            )
        if match.base != "static" and not _as_base:
            raise ConfigError(
                f"the match env's base is {match.base!r}: its actions are residuals over this "
                "policy's already (a zero action throws as NewtonAdaptivePolicy does); use it "
                "on a match with base='static'"
            )
        for name, value in (
            ("scatter", scatter),
            ("prior_speed", prior_speed),
            ("prior_time", prior_time),
        ):
            validation.positive(name, value)
        self.history = match.history
        residual = match.residual
        self.max_speed_change = float(residual.max_speed_change)
        self.max_time_change = float(residual.max_time_change)
        self.control_dt = float(physics_of(residual).control_dt)
        self.regularisation = np.diag([(scatter / prior_speed) ** 2, (scatter / prior_time) ** 2])
        self.planner: ThrowPlanner = residual.base_policy.planner
        self.home = physics_of(residual).home_q.copy()
        self._n_context = len(CONTEXT_NAMES)
        self._n_entry = len(HISTORY_NAMES)
        self._index = {name: i for i, name in enumerate(HISTORY_NAMES)}
        #: Where past throw ``j``'s release entries start (None: the match has none).
        self._release_start = (
            match.names.index(f"past0/{RELEASE_NAMES[0]}")
            if match.release_state and self.history
            else None
        )
        #: Entries of one observation: the context, then ``history`` past throws (then, with
        #: the match's ``release_state``, their release entries, which this policy ignores).
        self.observation_size = int(match.match_size)

    @functools.lru_cache(maxsize=4096)  # noqa: B019  (a policy lives as long as its cache)
    def sensitivity(self, target_x: float, target_z: float) -> tuple[float, float]:
        """``(S, T)`` for a target (:func:`sensitivities`) at the plan from the home pose (the
        start pose's noise moves it negligibly)."""
        plan = self.planner.plan(np.array([target_x, target_z]), self.home)
        return sensitivities(self.planner, plan, target_z)

    def _check_observation(self, obs: Any) -> np.ndarray:
        """One match observation: ``observation_size`` finite numbers."""
        a = np.asarray(obs, dtype=float)
        if a.shape != (self.observation_size,):
            raise ValueError(
                f"observation has shape {a.shape}: NewtonAdaptivePolicy reads its match's "
                f"observation, shape ({self.observation_size},) (the context "
                f"{list(CONTEXT_NAMES)}, then {self.history} past throws of "
                f"{len(HISTORY_NAMES)} entries, then their release entries if the match has "
                "release_state)"
            )
        if not np.all(np.isfinite(a)):
            bad = [int(k) for k in np.nonzero(~np.isfinite(a))[0]]
            raise ValueError(
                f"observation has non-finite entries at {bad} ({a[bad].tolist()}): every entry "
                "of a match observation must be a finite number"
            )
        return a

    def estimate(self, obs: np.ndarray) -> np.ndarray:
        """``c* = (speed change, release-time shift s)`` from the history in one observation.

        Raises:
            ValueError: for an observation of the wrong length or with a non-finite entry.
        """
        rows, ys = [], []
        for throw in self.landed_throws(obs):
            rows.append((throw.s, throw.t))
            ys.append(throw.s * throw.sigma + throw.t * throw.tau - throw.offset)
        if not rows:
            return np.zeros(2)
        a, y = np.array(rows), np.array(ys)
        return np.linalg.solve(a.T @ a + self.regularisation, a.T @ y)

    def landed_throws(self, obs: np.ndarray) -> list[PastThrow]:
        """The match's past throws in one observation that came down through their target's
        height, last first, each with its sensitivities and its correction as applied.

        Raises:
            ValueError: for an observation of the wrong length or with a non-finite entry.
        """
        obs = self._check_observation(obs)
        out = []
        i = self._index
        for j in range(self.history):
            start = self._n_context + j * self._n_entry
            entry = obs[start : start + self._n_entry]
            if entry[i["landed"]] < 0.5:
                continue  # not thrown yet, or it never came down through the target's height
            target_x, target_z = float(entry[i["target_x"]]), float(entry[i["target_z"]])
            s, t = self.sensitivity(target_x, target_z)
            release = None
            if self._release_start is not None:
                at = self._release_start + j * len(RELEASE_NAMES)
                e, late, a = obs[at : at + len(RELEASE_NAMES)] / np.array(RELEASE_SCALES)
                release = (float(e), float(late), float(a))
            out.append(
                PastThrow(
                    target_x=target_x,
                    target_z=target_z,
                    s=s,
                    t=t,
                    sigma=float(entry[i["speed"]]) * self.max_speed_change,
                    # the shift as applied, in whole control steps
                    tau=release_shift(
                        float(entry[i["time"]]) * self.max_time_change, self.control_dt
                    ),
                    offset=float(entry[i["offset_x_cm"]]) / OFFSET_SCALE,
                    release=release,
                )
            )
        return out

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action ``(3,)`` for one match observation (:meth:`estimate`'s errors)."""
        sigma, tau = self.estimate(obs)
        return np.array(
            [
                np.clip(sigma / self.max_speed_change, -1.0, 1.0),
                0.0,
                np.clip(tau / self.max_time_change, -1.0, 1.0),
            ],
            dtype=np.float32,
        )

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """SB3's signature: one observation or a batch of them."""
        obs = np.asarray(observation, dtype=float)
        if obs.ndim == 1:
            return self(obs), None
        if obs.ndim != 2:
            raise ValueError(
                f"observation has shape {obs.shape}: expected ({self.observation_size},) or "
                f"(n_envs, {self.observation_size})"
            )
        return np.stack([self(row) for row in obs]), None


# --- The arc hold (module docstring) --------------------------------------------------------


def hand_angle(velocity: Any) -> float:
    """The direction of an ``(x, z)`` velocity, rad above the horizontal."""
    return math.atan2(float(velocity[1]), float(velocity[0]))


def applied_shift(plan: ThrowPlan) -> float:
    """The release-time shift a plan was thrown with, s: its release time less its swing's
    release knot (whole control steps: the planner rounds a correction's ``time_offset``)."""
    return plan.release_time - plan.trajectory.knots[-2].t


def turn_rate(plan: ThrowPlan, params: ArmParams, dt: float) -> float:
    """How fast the planned hand velocity turns up after the planned release, rad/s: the change
    of its direction ``atan2(v_z, v_x)`` (``v = J(q) qd``, m/s) from the swing's release knot
    to one control step ``dt`` (s) later, over ``dt`` (a delayed release comes in whole control
    steps). One-sided: the rate a later release meets."""
    t = plan.trajectory.knots[-2].t
    angles = []
    for when in (t, t + dt):
        q, qd, _ = plan.trajectory.evaluate(when)
        angles.append(hand_angle(jacobian(params, np.asarray(q)) @ np.asarray(qd)))
    return (angles[1] - angles[0]) / dt


def release_arc(
    plan: ThrowPlan, hand_velocity: Any, params: ArmParams, dt: float
) -> tuple[float, float]:
    """``(lag, w)`` of a throw made by ``plan``: the arc's lag, rad (``hand_velocity`` at the
    release, ``(x, z)`` m/s, against the plan's prediction, module docstring), and the plan's
    :func:`turn_rate` ``w``, rad/s (``params``: the planner's arm; ``dt``: the control period,
    s)."""
    rate = turn_rate(plan, params, dt)
    predicted = plan.release_angle + rate * applied_shift(plan)
    return hand_angle(hand_velocity) - predicted, rate


def arc_hold_delay(arcs: Sequence[tuple[float, float]]) -> float:
    """The arc hold's release delay, s (>= 0), from the ``(lag, w)`` of a match's throws so far
    (:func:`release_arc`): ``-mean(lag) / mean(w)`` when the mean lag is negative and the mean
    turn rate positive (a hand that does not turn up cannot be helped by waiting), else 0."""
    if not arcs:
        return 0.0
    lag = float(np.mean([a[0] for a in arcs]))
    rate = float(np.mean([a[1] for a in arcs]))
    return -lag / rate if lag < 0.0 and rate > 0.0 else 0.0
