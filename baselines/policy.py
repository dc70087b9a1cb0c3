"""The analytic reference policy: plan a throw from the observed target, track it, release.

``AnalyticThrowPolicy`` is the poster's whole chain acting in the simulator. It is built from
the env's nominal MJCF (``ArmParams.from_mjmodel``), so the perturbations of the ``realistic``
and ``hard`` presets stay unknown to it. It can be called as ``policy(obs) -> action`` or
through Stable-Baselines3's ``predict`` so that evaluation code treats it like a trained model.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from baselines.controllers import (
    DEFAULT_KP,
    DEFAULT_KV,
    CartesianFeedbackLinearization,
    JointFeedbackLinearization,
)
from baselines.dynamics import inverse_dynamics_batch
from baselines.planning import ReleaseCorrection, ThrowPlan, ThrowPlanner, physics_of
from throw_env import validation
from throw_env.errors import ConfigError
from throw_env.servo import clip_torque_pair, clip_torques
from throw_env.throw_arm_v0 import OBSERVATION_NAMES
from throw_env.vector import ThrowArmVectorEnv

Controller = Literal["joint", "cartesian"]
CONTROLLERS = ("joint", "cartesian")

_OBS = {name: i for i, name in enumerate(OBSERVATION_NAMES)}
_Q = [_OBS["q_shoulder"], _OBS["q_elbow"]]
_QD = [_OBS["qd_shoulder"], _OBS["qd_elbow"]]
_TARGET = [_OBS["target_x"], _OBS["target_z"]]
_TIME = _OBS["time"]
_OBS_SHAPE = (len(OBSERVATION_NAMES),)
#: q_shoulder, q_elbow, qd_shoulder, qd_elbow: consecutive entries, read as one slice.
_STATE = slice(_Q[0], _Q[0] + 4)
assert [_Q[0], _Q[1], _QD[0], _QD[1]] == list(range(_Q[0], _Q[0] + 4))


#: Standard deviations of the gripper's jitter that the release margin allows for: a release
#: later than that comes about 3 times in 100,000 throws.
JITTER_SIGMAS = 4.0
#: Probe grid of :meth:`AnalyticThrowPolicy._check_every_target`: targets along x and z.
_PROBE_X, _PROBE_Z = 4, 3
#: (planner fingerprint, target box, start-pose noise) -> the probe's refusal ("" if none).
_PROBED: dict[tuple[Any, ...], str] = {}


def release_lag(
    ranges: Mapping[str, tuple[float, float]], control_dt: float, timestep: float
) -> float:
    """The longest the ball stays in the hand after the policy commands the release, s, for a
    robot drawn from the perturbation ``ranges`` (``throw_env.perturbations``):

        lag = delay_steps_max * control_dt + latency_max + JITTER_SIGMAS * jitter_max (+ timestep)

    the bus delay, the gripper's latency and its jitter at their largest, and one physics
    ``timestep`` (s) when the gripper has a latency (it opens on the nearest physics step).
    """
    delay = ranges.get("delay_steps", (0.0, 0.0))[1]
    latency = ranges.get("release_latency", (0.0, 0.0))[1]
    jitter = ranges.get("release_jitter", (0.0, 0.0))[1]
    rounding = timestep if latency > 0.0 or jitter > 0.0 else 0.0
    return float(delay * control_dt + latency + JITTER_SIGMAS * jitter + rounding)


#: A planned ``(q_d, qd_d, qdd_d)`` at one instant: rad, rad/s, rad/s^2 per joint.
Reference = tuple[Sequence[float], Sequence[float], Sequence[float]]


@dataclasses.dataclass
class EpisodeState:
    """What the policy remembers within one episode."""

    plan: ThrowPlan
    steps: int = 0
    saturated_steps: int = 0
    #: Steps in which the Cartesian controller handed some of its command over to the joint law
    #: (the elbow within reach of the straight-arm singularity): 0 for every planned throw.
    controller_blend_steps: int = 0
    #: Steps in which the Cartesian controller's torque was beyond the servo's limit (as the
    #: model knows it) and it handed some of its command over to the joint law.
    servo_handover_steps: int = 0
    last_torque: tuple[float, float] = (0.0, 0.0)
    last_reference: Reference | None = None
    #: The observation times the env will produce, control step after control step (s,
    #: ``(K,)``), and the plan's reference at each, ``(K, 3, 2)``: ``q_d``, ``qd_d`` and
    #: ``qdd_d`` per joint (rad, rad/s, rad/s^2; ``qdd_d`` read ``feedforward_lead`` of a step
    #: ahead), filled in one vectorised evaluation when the episode starts.
    reference_times: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    reference_table: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3, 2)))

    @functools.cached_property
    def references(self) -> dict[float, Reference]:
        """The table as an exact cache, ``time -> (q_d, qd_d, qdd_d)`` in Python floats, keyed
        by the time itself (the one-env path's lookup; made at its first use)."""
        table = self.reference_table
        rows = zip(table[:, 0].tolist(), table[:, 1].tolist(), table[:, 2].tolist(), strict=True)
        return dict(zip(self.reference_times.tolist(), rows, strict=True))


class _EpisodeTables:
    """What the batched path reads of each env's episode, as arrays indexed by env: the plan's
    target ``(n, 2)`` (m), its release time ``(n,)`` (s), and its reference times and table
    (:attr:`EpisodeState.reference_times`, ``reference_table``) padded to the longest (times
    past an episode's own are NaN, which no observation's time equals)."""

    def __init__(self) -> None:
        self.target = np.zeros((0, 2))
        self.release_time = np.zeros(0)
        self.times = np.zeros((0, 1))
        self.table = np.zeros((0, 1, 3, 2))

    def set(self, k: int, episode: EpisodeState) -> None:
        """Env ``k``'s new episode (growing the arrays to hold it)."""
        n, steps = len(self.target), self.times.shape[1]
        new_n, new_steps = max(n, k + 1), max(steps, len(episode.reference_times))
        if (new_n, new_steps) != (n, steps):
            self.target = np.pad(self.target, ((0, new_n - n), (0, 0)))
            self.release_time = np.pad(self.release_time, (0, new_n - n))
            self.times = np.pad(
                self.times, ((0, new_n - n), (0, new_steps - steps)), constant_values=np.nan
            )
            self.table = np.pad(
                self.table, ((0, new_n - n), (0, new_steps - steps), (0, 0), (0, 0))
            )
        self.target[k] = episode.plan.target
        self.release_time[k] = episode.plan.release_time
        own = len(episode.reference_times)
        self.times[k, :own], self.times[k, own:] = episode.reference_times, np.nan
        self.table[k, :own] = episode.reference_table

    def references(
        self, rows: Sequence[int], steps: np.ndarray, times: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The references ``(n, 3, 2)`` of envs ``rows`` at their step ``steps`` (``(n,)``),
        and whether each is the table's: its time there is the observation's ``times``
        (``(n,)``, s) to the bit (elsewhere the row is to be evaluated)."""
        at = np.minimum(steps, self.times.shape[1] - 1)
        return self.table[rows, at], self.times[rows, at] == times


class AnalyticThrowPolicy:
    """Plans with :class:`baselines.planning.ThrowPlanner` and tracks with feedback linearization.

    Args:
        env: a ThrowArm env (any wrapper around one), or a native vector env of one
            (``gym.make_vec``: its first arm's settings, and a batch of its size); only the
            nominal model and the timing are read.
        controller: ``"joint"`` (computed torque) or ``"cartesian"`` (operational space, with
            the servo's limit: it hands over to the joint law where its torque would not fit).
        kp: position gain, 1/s^2 (default 1600: both poles at -40 rad/s).
        kv: velocity gain, 1/s (default 80).
        feedforward_lead: fraction of a control step ahead at which the reference acceleration
            is read; 0.5 (the middle of the zero-order hold) halves the hold's tracking error.
        perturbation_ranges: the robots the policy must throw in time with, as
            ``throw_env.perturbations`` ranges (default: the env's own,
            ``env.unwrapped.perturbation_ranges``; a match passes the ones it draws from).
        **planner_kwargs: passed to :class:`ThrowPlanner` (``mode``, ``release_angle``, ...).

    The swing limit. The env truncates a swing whose ball is still in the hand at its
    ``max_swing_time``, and the release command reaches the gripper late (the bus delay) and
    opens it later still (the latency and its jitter). The policy therefore releases late
    *inside* the limit: its plans release (corrections included) by
    ``max_swing_time - control_dt -`` :func:`release_lag` of ``perturbation_ranges``, so that
    the ball is out before the limit for every robot of those ranges (bar a jitter beyond
    :data:`JITTER_SIGMAS` standard deviations). With the default 0.8 s swing this margin
    changes nothing (plans release by 0.7 s); a shorter limit shortens the plans.

    At construction the policy checks that it can throw to every target the env draws: by the
    planner's throwable-region map when one holds for its settings, else by planning to a grid
    of targets over the env's ranges (corners and edges) from the start poses at the ends of
    the reset noise.

    Raises:
        ConfigError: for an unknown controller, or an env whose target ranges reach beyond
            where the planner can throw in its swing limit (naming a target it cannot throw).
        ValueError: for an env that is not a ThrowArm env, or a swing limit that leaves no
            time for a throw.
    """

    def __init__(
        self,
        env: Any,
        controller: Controller = "joint",
        kp: float = DEFAULT_KP,
        kv: float = DEFAULT_KV,
        feedforward_lead: float = 0.5,
        perturbation_ranges: Mapping[str, tuple[float, float]] | None = None,
        **planner_kwargs: Any,
    ):
        if controller not in CONTROLLERS:
            raise ConfigError(
                f"controller = {controller!r}; valid controllers: {list(CONTROLLERS)}"
            )
        n_envs = 1
        if isinstance(env.unwrapped, ThrowArmVectorEnv):  # its arms share their settings
            n_envs, env = env.unwrapped.num_envs, env.unwrapped.envs[0]
        physics = physics_of(env)
        base = env.unwrapped
        ranges = base.perturbation_ranges if perturbation_ranges is None else perturbation_ranges
        #: s: the longest the ball may stay in the hand after the release command (the class
        #: docstring's swing limit).
        self.release_lag = release_lag(
            ranges, physics.control_dt, float(physics.model.opt.timestep)
        )
        latest = float(base.max_swing_time) - physics.control_dt - self.release_lag
        planner_kwargs.setdefault("latest_release", latest)
        planner_kwargs.setdefault("max_release_time", min(0.7, latest))
        self.planner = ThrowPlanner.from_env(env, **planner_kwargs)
        x_range, z_range = base.target_ranges
        inside, region = self.planner.target_ranges_ok(x_range, z_range)
        if not inside:
            raise ConfigError(
                f"the env draws targets from x {list(x_range)} m, z {list(z_range)} m, beyond "
                f"where the arm can throw: {region}"
            )
        if self.planner.region is None:
            self._check_every_target(base, physics.home_q)
        self.params = self.planner.params
        self.torque_limit = self.planner.limits.stall_torque
        self.no_load_speed = self.planner.limits.no_load_speed
        self._limits = (
            float(self.torque_limit[0]),
            float(self.torque_limit[1]),
            float(self.no_load_speed[0]),
            float(self.no_load_speed[1]),
        )
        self.controller: JointFeedbackLinearization | CartesianFeedbackLinearization = (
            JointFeedbackLinearization(self.params, kp=kp, kv=kv)
            if controller == "joint"
            else CartesianFeedbackLinearization(self.params, kp=kp, kv=kv, servo=self._limits)
        )
        self.controller_name = controller
        self.dt = physics.control_dt
        self._timestep = float(physics.model.opt.timestep)
        self._frame_skip = physics.frame_skip
        self._cartesian = (
            self.controller if isinstance(self.controller, CartesianFeedbackLinearization) else None
        )
        self.feedforward_lead = validation.in_interval(
            "feedforward_lead", feedforward_lead, 0.0, 1.0
        )
        self._episodes: list[EpisodeState | None] = [None] * n_envs
        self._batch = _EpisodeTables()

    def _check_every_target(self, base: Any, home_q: np.ndarray) -> None:
        """With no throwable-region map for this planner: plan to a grid over the env's target
        box from the start poses at the corners of its reset noise; refuse the env if any fails.

        Raises:
            ConfigError: naming the first target and start pose that cannot be thrown.
        """
        (x_lo, x_hi), (z_lo, z_hi) = base.target_ranges
        noise = float(base.reset_noise_scale)
        key = (
            self.planner.fingerprint(home_q),
            (x_lo, x_hi, z_lo, z_hi),
            noise,
        )
        if key not in _PROBED:
            refusal = ""
            xs = np.unique(np.linspace(x_lo, x_hi, _PROBE_X))
            zs = np.unique(np.linspace(z_lo, z_hi, _PROBE_Z))
            starts = [home_q + noise * np.array(s) for s in itertools.product((-1, 1), repeat=2)]
            for x, z, q in itertools.product(xs[::-1], zs[::-1], starts):
                try:
                    self.planner.plan(np.array([x, z]), q)
                except ValueError as exc:
                    refusal = (
                        f"the env draws targets from x [{x_lo}, {x_hi}] m, z [{z_lo}, {z_hi}] m, "
                        f"but from the start pose q = ({q[0]:.3f}, {q[1]:.3f}) rad (home +- "
                        f"reset_noise_scale) {exc} (with max_swing_time = {base.max_swing_time} "
                        f"s the plans must release by {self.planner.max_release_time:.3f} s, "
                        f"{self.release_lag * 1e3:.1f} ms of release lag before the limit); "
                        "narrow the target range or lengthen max_swing_time"
                    )
                    break
            _PROBED[key] = refusal
        if _PROBED[key]:
            raise ConfigError(_PROBED[key])

    # --- Calling conventions -----------------------------------------------------------------

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action ``(3,)`` for one observation; a new episode is noticed by itself."""
        if type(obs) is np.ndarray and obs.shape == _OBS_SHAPE and obs.dtype == np.float64:
            if len(self._episodes) != 1:
                self._episodes = [None]
            return self._act(0, obs, False)  # the per-step fast path
        action, _ = self.predict(obs)
        return action

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, None]:
        """SB3's interface: ``(action, state)`` for one observation ``(12,)`` or a batch
        ``(n_envs, 12)``. A new episode is recognised from its first observation (time 0) or
        from ``episode_start`` (per env); one seen first mid-swing, or a target that changes
        mid-episode, raises ``ValueError``."""
        obs = np.asarray(observation, dtype=float)
        if obs.ndim not in (1, 2) or obs.shape[-1] != len(OBSERVATION_NAMES):
            raise ValueError(
                f"observation has shape {obs.shape}: AnalyticThrowPolicy reads ThrowArm-v0's "
                f"observation, shape ({len(OBSERVATION_NAMES)},) or (n_envs, "
                f"{len(OBSERVATION_NAMES)}), entries {list(OBSERVATION_NAMES)}"
            )
        batch = obs.reshape(-1, obs.shape[-1])
        if len(self._episodes) != len(batch):
            self._episodes = [None] * len(batch)
        starts = np.zeros(len(batch), bool) if episode_start is None else np.asarray(episode_start)
        starts = starts.reshape(-1).astype(bool)
        actions = self.act_batch(batch, range(len(batch)), starts)
        return (actions if obs.ndim == 2 else actions[0]), None

    def act_batch(
        self, obs: np.ndarray, envs: Sequence[int], starts: np.ndarray | None = None
    ) -> np.ndarray:
        """The actions (float32 ``(n, 3)``) for the rows of ``obs`` (``(n, 12)``), which are
        the observations of envs ``envs`` (indices into the batch :meth:`predict` sizes: a
        vector env can ask for the arms still throwing only). ``starts``: per row, whether it
        starts an episode (default: recognised from time 0)."""
        starts = np.zeros(len(obs), dtype=bool) if starts is None else starts
        if len(obs) > 1 and self._cartesian is None:
            return self._act_batch(obs, envs, starts)
        rows = [self._act(k, row, bool(s)) for k, row, s in zip(envs, obs, starts, strict=True)]
        return np.stack(rows) if rows else np.zeros((0, 3), dtype=np.float32)

    def resize(self, n_envs: int) -> None:
        """Track ``n_envs`` envs (forgetting every episode) if it tracks another number."""
        if len(self._episodes) != n_envs:
            self._episodes = [None] * n_envs

    def reset(self) -> None:
        """Forget every episode (the next call plans again)."""
        self._episodes = [None] * len(self._episodes)

    # --- What the policy exposes for logging and residual learning ----------------------------

    @property
    def plan(self) -> ThrowPlan | None:
        """The current plan of the first (or only) env."""
        episode = self._episodes[0]
        return None if episode is None else episode.plan

    def episode(self, k: int = 0) -> EpisodeState:
        """The current episode of env ``k``.

        Raises:
            ValueError: before the env's first observation.
        """
        episode = self._episodes[k]
        if episode is None:
            raise ValueError(
                f"env {k} has no episode yet: call the policy on its first observation"
            )
        return episode

    def reference(self, k: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The planned ``(q_d, qd_d, qdd_d)`` used at the last step of env ``k``."""
        episode = self._episodes[k]
        if episode is None or episode.last_reference is None:
            return None
        q_d, qd_d, qdd_d = episode.last_reference
        return np.array(q_d), np.array(qd_d), np.array(qdd_d)

    def reference_at(self, t: float, k: int = 0) -> Reference:
        """The planned ``(q_d, qd_d, qdd_d)`` of env ``k`` at time ``t`` (s), as the policy acts on
        it (``qdd_d`` read ``feedforward_lead`` of a control step ahead)."""
        return self._reference_at(self.episode(k), float(t))

    def _reference_at(self, episode: EpisodeState, t: float) -> Reference:
        cached = episode.references.get(t)
        if cached is not None:
            return cached
        traj = episode.plan.trajectory
        q_d, qd_d, _ = traj.evaluate(t)
        _, _, qdd_d = traj.evaluate(t + self.feedforward_lead * self.dt)
        return q_d, qd_d, qdd_d

    def reference_series(self, k: int = 0) -> dict[str, float]:
        """The planned joint angles of env ``k``'s last step, named for
        :class:`throw_env.recording.RerunRecorder`'s ``extra_series``: ``q_d/shoulder`` and
        ``q_d/elbow`` (rad); empty before the first step."""
        reference = self.reference(k)
        if reference is None:
            return {}
        q_d = reference[0]
        return {"q_d/shoulder": float(q_d[0]), "q_d/elbow": float(q_d[1])}

    def start_episode(
        self, obs: np.ndarray, correction: ReleaseCorrection | None = None, k: int = 0
    ) -> EpisodeState:
        """Plan a new episode from its first observation, with an optional release correction
        (what the per-throw residual agent decides)."""
        plan = self.planner.plan(obs[_TARGET], obs[_Q], correction=correction)
        times, table = self._references(plan)
        episode = EpisodeState(plan=plan, reference_times=times, reference_table=table)
        self._episodes[k] = episode
        self._batch.set(k, episode)
        return episode

    def _references(self, plan: ThrowPlan) -> tuple[np.ndarray, np.ndarray]:
        """The times the env's clock will show, control step after control step (s, ``(K,)``):
        the same additions of the physics timestep that MuJoCo makes, so each is the
        observation's time to the bit; and the plan's reference at each, ``(K, 3, 2)``: what
        :meth:`_act` would evaluate (``qdd_d`` read ``feedforward_lead`` of a step ahead),
        computed at once."""
        steps = int(plan.trajectory.end_time / self.dt) + 2
        # The clock's additions, one physics timestep at a time: a cumulative sum adds in
        # order, as MuJoCo's clock does, so every control step's time is its to the bit.
        clock = np.cumsum(np.full(steps * self._frame_skip, self._timestep))
        times = np.concatenate(([0.0], clock[self._frame_skip - 1 :: self._frame_skip]))[:steps]
        # One evaluation of the plan at the times and at the times a lead ahead (elementwise,
        # so each value is what its own evaluation gives).
        q, qd, qdd = plan.trajectory.sample(
            np.concatenate((times, times + self.feedforward_lead * self.dt))
        )
        return times, np.stack([q[:steps], qd[:steps], qdd[steps:]], axis=1)

    def _episode_for(self, k: int, obs: np.ndarray, start: bool) -> EpisodeState:
        """The episode of env ``k``: a new plan at an episode's first observation (time 0, or
        ``episode_start``). A plan needs the arm at rest at time 0, so a first sight of an
        env mid-swing, or a target that changes mid-episode, is an error, not a silent re-plan.
        """
        episode = self._episodes[k]
        at_start = obs[_TIME] < 0.5 * self.dt
        if episode is None or (episode.steps > 0 and (start or at_start)):
            if not at_start:
                raise ValueError(
                    f"AnalyticThrowPolicy needs an episode's first observation to plan (time 0); "
                    f"env {k} is at t = {obs[_TIME]:.3f} s: reset it first"
                )
            return self.start_episode(obs, k=k)
        target = episode.plan.target
        if abs(obs[_TARGET[0]] - target[0]) > 1e-9 or abs(obs[_TARGET[1]] - target[1]) > 1e-9:
            raise ValueError(
                f"the target of env {k} changed mid-episode (t = {obs[_TIME]:.3f} s) from "
                f"{target.tolist()} to {obs[_TARGET].tolist()}: reset the env to throw again"
            )
        return episode

    def _act_batch(self, batch: np.ndarray, envs: Sequence[int], starts: np.ndarray) -> np.ndarray:
        """:meth:`_act` for every row of ``batch`` (``(n, 12)``, the observations of ``envs``)
        at once, with the joint-space
        law: the references looked up per env, then the torque, its clip to the servo's limit
        and the release decision in NumPy (:func:`baselines.dynamics.inverse_dynamics_batch`,
        the same operations as the per-env path; NumPy's ``cos`` and ``sin`` may differ from
        ``math``'s in the last bit). Returns float32 ``(n, 3)``."""
        rows = list(envs)
        times = batch[:, _TIME]
        found = [self._episodes[k] for k in rows]
        steps = np.array([-1 if e is None else e.steps for e in found])
        # A new plan where an episode starts (as _episode_for decides), then its checks.
        starting = (steps < 0) | ((steps > 0) & (starts | (times < 0.5 * self.dt)))
        steps[starting] = 0
        episodes = [
            e if e is not None and not new else self._episode_for(k, row, bool(s))
            for k, e, new, row, s in zip(rows, found, starting, batch, starts, strict=True)
        ]
        changed = np.abs(batch[:, _TARGET] - self._batch.target[rows]).max(axis=1) > 1e-9
        for j in np.flatnonzero(changed).tolist():
            self._episode_for(rows[j], batch[j], bool(starts[j]))  # raises, naming the env
        # The references by step, from the tables; a time the table does not hold (past the
        # plan's end, say) is evaluated.
        ref, cached = self._batch.references(rows, steps, times)
        for j in np.flatnonzero(~cached).tolist():
            ref[j] = self._reference_at(episodes[j], float(times[j]))
        q_d, qd_d, qdd_d = ref[:, 0], ref[:, 1], ref[:, 2]
        q, qd = batch[:, _Q], batch[:, _QD]
        kp, kv = self.controller.kp, self.controller.kv
        accel = qdd_d + kv * (qd_d - qd) + kp * (q_d - q)
        tau = inverse_dynamics_batch(self.params, q, qd, accel)
        torque, saturated = clip_torques(tau, qd, self.torque_limit, self.no_load_speed)
        clipped = saturated.tolist()
        release_times = self._batch.release_time[rows] - 0.5 * self.dt
        actions = np.empty((len(batch), 3), dtype=np.float32)
        actions[:, :2] = torque / self.torque_limit
        actions[:, 2] = np.where(times >= release_times, 1.0, -1.0)
        references = ref.tolist()
        for e, c, t, r in zip(episodes, clipped, torque.tolist(), references, strict=True):
            e.saturated_steps += c
            e.last_torque = (t[0], t[1])
            e.last_reference = (r[0], r[1], r[2])
            e.steps += 1
        return actions

    def _act(self, k: int, obs: np.ndarray, start: bool) -> np.ndarray:
        """The action (float32, ``(3,)``) for env ``k``'s observation: track the plan, clip to
        the servo's limit as the model knows it, release at the planned time."""
        episode = self._episode_for(k, obs, start)
        t = float(obs[_TIME])
        q_d, qd_d, qdd_d = self._reference_at(episode, t)
        q1, q2, w1, w2 = obs[_STATE].tolist()
        t1, t2 = self.controller.torque(q1, q2, w1, w2, q_d, qd_d, qdd_d)
        s1, s2, n1, n2 = self._limits
        c1, c2, clipped = clip_torque_pair(t1, t2, w1, w2, s1, s2, n1, n2)
        episode.saturated_steps += clipped
        if self._cartesian is not None:
            episode.controller_blend_steps += self._cartesian.cartesian_weight(q2) < 1.0
            episode.servo_handover_steps += self._cartesian.servo_share < 1.0
        episode.last_torque = (c1, c2)
        episode.last_reference = (q_d, qd_d, qdd_d)
        episode.steps += 1
        release = 1.0 if t >= episode.plan.release_time - 0.5 * self.dt else -1.0
        return np.array([c1 / s1, c2 / s2, release], dtype=np.float32)
