"""Many ThrowArm arms stepped by one call: a native Gymnasium ``VectorEnv``.

``gym.make_vec("ThrowArm-v0", num_envs=64)`` (and the same for ``ThrowArmBasket-v0``) returns a
:class:`ThrowArmVectorEnv`: ``num_envs`` arms, each with its own MuJoCo model and data (so each
can be a different robot), advanced together by one ``step`` call. Arm ``i`` *is* the single env
seeded with ``seed + i``: the vector env holds one single env per arm and runs that env's own
actuation, flight and episode-end code on it, so the episodes are the single env's to the bit
(tests hold them equal on every registered id, with perturbations and across autoresets). The
one exception is the observation's hand position and velocity in a held step, which batched
kinematics give to about 1e-16 m and m/s (``throw_env.held_swings``); nothing in an episode is
computed from them.

What one ``step`` saves over a loop of single-env steps is the per-step Python around the
physics, which in the single env costs about half as much again as the physics itself
(``docs/results/bench.md``):

- the actions are checked, clipped and scaled for all arms at once;
- the servo bus (``ThrowArmPhysics.actuate``'s first half, ``ServoBus.transmit``): each arm's
  delay queue and noise where its bus has them, then the torque-speed limit for all arms at
  once (``throw_env.servo.clip_torques``);
- the common step (the grip shut and staying shut, nothing ending) of every arm is one
  ``mujoco.rollout`` call (:class:`throw_env.held_swings.HeldSwings`): the arms' states are
  kept in one array and stepped in C, each with its own model, on ``num_threads`` threads
  outside Python's GIL; the blow-up checks, the observation and the bookkeeping (torque peaks,
  the smallest elbow angle, paid into the arm's episode before its own code next finishes a
  step), the reward and the ``info`` are computed for all arms at once in NumPy. An arm's own
  ``MjData`` lags while its swing is held; it is written back before the arm's own code runs,
  and whenever :attr:`ThrowArmVectorEnv.envs` is read;
- a step in which something happens (the grip opens, the ball flies, the swing times out, the
  simulation blows up) is finished by the single env's own code
  (``ThrowArmEnv._finish_step``), one arm at a time (a held step that times out or blows up is
  taken again from the state before it); with ``num_threads > 1`` those arms are split among
  threads too, since MuJoCo's ``mj_step`` releases the GIL.

Autoreset follows Gymnasium's ``AutoresetMode.NEXT_STEP`` (the only mode supported): the step
after an arm's episode ends resets that arm (its action is ignored; reward 0, not terminated,
not truncated, and its ``info`` is the reset's). ``max_episode_steps`` truncates as
``gym.make``'s ``TimeLimit`` does.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from throw_env import validation
from throw_env.basket import BasketPhysics
from throw_env.errors import ConfigError
from throw_env.held_swings import HeldSwings
from throw_env.physics import ThrowArmPhysics
from throw_env.servo import ServoBus, clip_torques
from throw_env.throw_arm_basket_v0 import ThrowArmBasketEnv
from throw_env.throw_arm_v0 import _OBS, ACTION_NAMES, Episode, ThrowArmEnv

_QD = slice(_OBS["qd_shoulder"], _OBS["qd_elbow"] + 1)  # adjacent (ThrowArmPhysics.arm_state)
_Q_ELBOW = _OBS["q_elbow"]

#: What a single env's ``step`` returns: ``(obs, reward, terminated, truncated, info)``.
StepResult = tuple[np.ndarray, float, bool, bool, dict[str, Any]]
#: Per-arm reset options: the number of dimensions of one arm's value (one more: one per arm).
#: A ``perturbation`` is one robot (a ``Perturbation`` or a dict), or a list of one per arm.
_OPTION_NDIM = {"target": 1, "basket_distance": 0}
#: Step ``info`` keys every step has (``ThrowArmEnv._get_rew``), in the order it writes them.
_STEP_KEYS = (
    "reward_ctrl",
    "reward_landing",
    "reward_success",
    "reward_no_release",
    "released",
    "sim_time",
)
#: The methods the batched common step stands in for: a subclass that overrides one of them
#: has every step finished by its own code instead.
_BATCHED_METHODS = ("_get_rew", "_get_obs", "_episode_end")
#: The physics steps whose held steps (the grip shut) are ``mj_step`` calls and nothing else,
#: which ``mujoco.rollout`` stands in for.
_HELD_STEPS = (ThrowArmPhysics.step, BasketPhysics.step)


class ThrowArmVectorEnv(VectorEnv):
    """``num_envs`` arms of one ThrowArm task, stepped together (module docstring).

    Args:
        num_envs: the number of arms, >= 1.
        env_class: the single env, :class:`ThrowArmEnv` or a subclass (the basket's).
        num_threads: threads that step the arms' physics (at most ``num_envs``): rollout's for the
            held steps, Python's (each running ``mj_step``, which releases the GIL) for the rest.
        max_episode_steps: a step limit per episode, as ``gym.make``'s ``TimeLimit`` (None:
            only the env's own ends).
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (or ``"NextStep"``), the one supported.
        **kwargs: the single env's keyword arguments, the same for every arm (``render_mode``
            ``"rgb_array"`` is allowed; ``"human"`` is not).

    Raises:
        ConfigError: for a bad ``num_envs``, ``num_threads``, ``max_episode_steps`` or
            ``render_mode``; the single env's own errors for its keyword arguments.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"]}

    def __init__(
        self,
        num_envs: int,
        env_class: type[ThrowArmEnv] = ThrowArmEnv,
        num_threads: int = 1,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ):
        check_autoreset_mode(autoreset_mode, AutoresetMode.NEXT_STEP, type(self).__name__)
        self.num_envs = _positive_int("num_envs", num_envs)
        num_threads = _positive_int("num_threads", num_threads)
        if num_threads > self.num_envs:
            raise ConfigError(
                f"num_threads = {num_threads} is more than num_envs = {self.num_envs}: each "
                "thread steps at least one arm"
            )
        if max_episode_steps is not None:
            max_episode_steps = _positive_int("max_episode_steps", max_episode_steps)
        render_mode = kwargs.get("render_mode")
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(
                f"render_mode = {render_mode!r}: a vector env renders 'rgb_array' frames (one "
                "per arm) or nothing; watch one arm with the single env instead"
            )
        self._envs = [env_class(**kwargs) for _ in range(self.num_envs)]
        first = self._envs[0]
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": first.metadata["render_fps"]}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        self.max_episode_steps = max_episode_steps
        if max_episode_steps is not None and max_episode_steps < first.horizon:
            warnings.warn(
                f"{env_class.__name__} episodes last up to {first.horizon} steps with these "
                f"settings, but max_episode_steps = {max_episode_steps} truncates them: pass "
                f"max_episode_steps={first.horizon}",
                stacklevel=2,
            )
        self.num_threads = num_threads
        self._pool = ThreadPoolExecutor(num_threads) if num_threads > 1 else None
        self._chunks = [list(c) for c in np.array_split(np.arange(self.num_envs), num_threads)]
        self._batched = all(
            getattr(env_class, name) is getattr(ThrowArmEnv, name) for name in _BATCHED_METHODS
        )
        check_own_actuation(env_class, first.physics)
        self._swings = HeldSwings([env.physics for env in self._envs], num_threads, self._batched)
        n = self.num_envs
        self._torque_limit = np.array([env._torque_limit for env in self._envs])  # (n, 2), N m
        self._ctrl_cost_weight = first._ctrl_cost_weight
        self._max_swing_time = first.max_swing_time
        self._obs_low, self._obs_high = first._obs_low, first._obs_high
        self._obs = np.zeros((n, len(first._obs_low)))
        self._targets = np.zeros((n, 2))
        self._steps = np.zeros(n, dtype=np.int64)
        self._needs_reset = np.zeros(n, dtype=bool)
        self._started = False
        # Per arm, between steps: its joint speeds (rad/s, what the bus's torque-speed limit
        # reads), this episode's servo limits (N m, rad/s, from its supply voltage), whether
        # its bus delays or adds noise (then that part runs per arm), whether its grip is open
        # or opening (its steps are then the single env's own), and the common steps' peak
        # |torque| (N m) and smallest elbow angle (rad), owed to its episode's bookkeeping.
        self._qd = np.zeros((n, 2))
        self._stall = np.zeros((n, 2))
        self._no_load = np.zeros((n, 2))
        self._bus_per_arm = np.zeros(n, dtype=bool)
        self._free = np.zeros(n, dtype=bool)
        self._peak = np.zeros((n, 2))
        self._min_elbow = np.full(n, np.inf)
        # Per step: the torques the joints get (N m), whether a release command arrives, the
        # clipped actions, and what each arm's step returned when its own code finished it
        # (None: the batched common step).
        self._applied: list[list[float]] = []
        self._arrives: list[bool] = []
        self._clipped: np.ndarray = np.zeros((n, len(ACTION_NAMES)))
        self._finished: list[StepResult | None] = []

    # --- Gymnasium API ----------------------------------------------------------------------

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every arm (or those of ``options["reset_mask"]``). ``seed``: an int seeds arm
        ``i`` with ``seed + i``, a list one seed per arm. Other options are the single env's,
        each for all arms or one per arm (a ``target`` of shape ``(num_envs, 2)``, a
        ``basket_distance`` of shape ``(num_envs,)``, a list of ``num_envs`` perturbations)."""
        n = self.num_envs
        options = dict(options or {})
        mask = reset_mask_of(options, n)
        if not self._started and not mask.all():
            raise ValueError("the first reset must reset every arm: reset_mask must be all True")
        seeds = seeds_of(seed, n)
        per_arm = [self._options_of(options, i) for i in range(n)]
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask).tolist():
            infos = self._add_info(infos, self._reset_arm(i, seeds[i], per_arm[i]), i)
        self._started = True
        return self._obs.copy(), infos

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("the vector env has not been reset: call reset() first")
        n = self.num_envs
        a = self.check_actions(actions)
        resetting = self._needs_reset.copy()
        active = np.flatnonzero(~resetting).tolist()
        rewards, finished = self.step_arms(a, active)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        self._steps[~resetting] += 1
        infos = self._common_infos(rewards, active)
        for i in active:
            result = finished[i]
            if result is not None:
                _, rewards[i], terminated[i], truncated[i], info = result
                infos = self._add_info(infos, info, i)
        if self.max_episode_steps is not None:
            truncated |= (self._steps >= self.max_episode_steps) & ~resetting
        for i in np.flatnonzero(resetting).tolist():
            rewards[i] = 0.0
            infos = self._add_info(infos, self._reset_arm(i, None, {}), i)
        self._needs_reset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos

    def step_arms(
        self, actions: np.ndarray, arms: Sequence[int]
    ) -> tuple[np.ndarray, list[StepResult | None]]:
        """One step of ``arms`` only, without autoreset or a step limit: the layer under
        :meth:`step`, for vector envs built on this one (a per-throw residual's).

        Args:
            actions: ``(num_envs, 3)`` actions, already checked (:meth:`check_actions`); the
                rows of arms not in ``arms`` are ignored.
            arms: the arms to step, each in an episode that has not ended.

        Returns:
            ``(rewards, finished)``: the rewards of the common step (the control cost; 0 for an
            arm not stepped), and per arm the single env's ``(obs, reward, terminated,
            truncated, info)`` where its own code finished the step (None otherwise: a common
            step, whose reward is in ``rewards`` and whose ``info`` has only the reward terms).
            :attr:`observations` holds every stepped arm's new observation.
        """
        arms = list(arms)
        for i in arms:  # refuse an arm whose episode has ended before anything moves
            self._envs[i]._current_episode()
        stepped = np.zeros(self.num_envs, dtype=bool)
        stepped[arms] = True
        applied, arrives = self._transmit(actions, arms)
        obs = self._obs
        # The common step of every arm at once (HeldSwings); an arm whose step turned out not
        # to be common (a blow-up, the swing's end) takes it again below with its own code.
        held = np.flatnonzero(stepped & ~self._free & ~arrives & self._batched)
        own = stepped.copy()
        if held.size:
            kept, arm_state = self._swings.step(held, applied[held], self._max_swing_time - 1e-9)
            obs[held[kept], : arm_state.shape[1]] = arm_state[kept]
            own[held[kept]] = False
        self._applied, self._arrives = applied.tolist(), arrives.tolist()
        self._clipped = actions
        self._finished = [None] * self.num_envs
        by_own_code = np.flatnonzero(own).tolist()
        if self._pool is None or len(by_own_code) < 2:
            self._advance(by_own_code)
        else:
            chosen = set(by_own_code)
            chunks = [[i for i in chunk if i in chosen] for chunk in self._chunks]
            for future in [self._pool.submit(self._advance, c) for c in chunks if c]:
                future.result()
        rewards = -self._ctrl_cost_weight * (
            actions[:, 0] * actions[:, 0] + actions[:, 1] * actions[:, 1]
        )
        rewards[~stepped] = 0.0
        # The common step's observation: the arm state above, then the rest at once; its
        # torques and elbow angle owed to the episode's peaks (paid at its next own step).
        common = np.flatnonzero(stepped & ~own)
        self._qd[common] = obs[common, _QD]
        self._peak[common] = np.maximum(self._peak[common], np.abs(applied[common]))
        self._min_elbow[common] = np.minimum(self._min_elbow[common], obs[common, _Q_ELBOW])
        obs[common, _OBS["target_x"]] = self._targets[common, 0]
        obs[common, _OBS["target_z"]] = self._targets[common, 1]
        obs[common, _OBS["time"]] = self._swings.times[common]
        obs[common, _OBS["released"]] = 0.0
        obs[common] = np.clip(obs[common], self._obs_low, self._obs_high)
        for i in by_own_code:
            result = self._finished[i]
            if result is not None:
                obs[i] = result[0]
        return rewards, self._finished

    @property
    def envs(self) -> list[ThrowArmEnv]:
        """The arms' single envs, unwrapped, each with its data brought up to date (read them;
        stepping, resetting or restoring one directly breaks the vector env's bookkeeping)."""
        self._swings.sync_all()
        return self._envs

    @property
    def observations(self) -> np.ndarray:
        """The arms' current observations, ``(num_envs, 12)`` (a view: copy to keep)."""
        return self._obs

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``rgb_array`` frame per arm (with ``render_mode="rgb_array"``), else None."""
        if self.render_mode is None:
            return None
        return tuple(env.render() for env in self.envs)  # the property: their data synced

    def close(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        self._swings.close()
        for env in self._envs:
            env.close()

    # --- Internals ---------------------------------------------------------------------------

    def _transmit(self, actions: np.ndarray, arms: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """The servo bus of ``arms`` for one step (:meth:`throw_env.servo.ServoBus.transmit`):
        each arm's delay and noise where its bus has them (per arm: its queue and its noise
        generator are its own), then the torque-speed limit for all at once. Returns the
        torques the joints get ``(num_envs, 2)`` (N m) and whether a release command arrives
        ``(num_envs,)``; rows of other arms are zero."""
        tau = actions[:, :2] * self._torque_limit
        release = actions[:, 2] > 0.0
        per_arm = [i for i in arms if self._bus_per_arm[i]]
        if per_arm:
            commands, releases = tau.tolist(), release.tolist()
            for i in per_arm:
                env = self._envs[i]
                bus = env.physics.bus
                command, release[i] = bus.delayed(commands[i], releases[i])
                tau[i] = bus.noisy(command, env._step_rng)
        applied = np.zeros((self.num_envs, 2))
        arrives = np.zeros(self.num_envs, dtype=bool)
        applied[arms], clipped = clip_torques(
            tau[arms], self._qd[arms], self._stall[arms], self._no_load[arms]
        )
        arrives[arms] = release[arms]
        for i in np.asarray(arms)[clipped].tolist():
            self._envs[i].physics.bus.saturated_steps += 1
        return applied, arrives

    def _advance(self, arms: list[int]) -> None:
        """Step ``arms`` by the single env's own code (one thread's share): the physics
        (:meth:`ThrowArmPhysics.actuate_transmitted`) and :meth:`ThrowArmEnv._finish_step`, for
        a step that is not the common one or a common one that ends the swing or meets a
        blow-up (then taken again from the state before it)."""
        applied, arrives, clipped = self._applied, self._arrives, self._clipped
        swings = self._swings
        for i in arms:
            env = self._envs[i]
            physics = env.physics
            swings.sync(i)
            time_before = physics.time
            held = not physics.released
            torque = applied[i]
            physics.actuate_transmitted(torque, arrives[i])
            episode = env._current_episode()
            self._pay_peaks(i, episode)
            # The single env reports its last sound observation after a blow-up: the vector
            # env's (its common steps do not write the single env's own).
            env._last_obs[:] = self._obs[i]
            a1, a2, a3 = clipped[i].tolist()
            self._finished[i] = env._finish_step(
                episode, (a1, a2, a3), (torque[0], torque[1]), held, time_before
            )
            self._qd[i] = physics.joint_state()[1]
            self._free[i] = physics.releasing
            swings.load(i)

    def _pay_peaks(self, i: int, episode: Episode) -> None:
        """Add arm ``i``'s common steps' peak torques and smallest elbow angle to its episode
        (``Episode.note_held_step``: maxima and minima, so the order does not matter)."""
        elbow = float(self._min_elbow[i])
        t1, t2 = self._peak[i].tolist()
        episode.note_held_step((t1, t2), elbow if math.isfinite(elbow) else None)
        self._peak[i] = 0.0
        self._min_elbow[i] = math.inf

    def _common_infos(self, rewards: np.ndarray, active: list[int]) -> dict[str, Any]:
        """The ``info`` of the common step (``ThrowArmEnv._get_rew``'s keys) for the stepped
        arms; an arm whose own code finished its step overwrites its entries."""
        n = self.num_envs
        mask = np.zeros(n, dtype=bool)
        mask[active] = True
        values = {
            "reward_ctrl": np.where(mask, rewards, 0.0),
            "reward_landing": np.zeros(n),
            "reward_success": np.zeros(n),
            "reward_no_release": np.zeros(n),
            "released": np.zeros(n, dtype=bool),
            "sim_time": self._swings.times.copy(),
        }
        infos: dict[str, Any] = {}
        for key in _STEP_KEYS:
            infos[key] = values[key]
            infos[f"_{key}"] = mask.copy()
        return infos

    def _reset_arm(self, i: int, seed: int | None, options: dict[str, Any]) -> dict[str, Any]:
        env = self._envs[i]
        self._swings.sync(i)
        obs, info = env.reset(seed=seed, options=options or None)
        self._swings.load(i)
        physics = env.physics
        bus = physics.bus
        self._qd[i] = physics.joint_state()[1]
        self._stall[i], self._no_load[i] = bus.stall_torque, bus.no_load_speed
        self._bus_per_arm[i] = bus.delay_steps > 0 or bus.torque_noise > 0
        self._free[i] = physics.releasing
        self._peak[i], self._min_elbow[i] = 0.0, math.inf
        self._obs[i] = obs
        self._targets[i] = env.target
        self._steps[i] = 0
        self._needs_reset[i] = False
        return info

    def _options_of(self, options: dict[str, Any], i: int) -> dict[str, Any]:
        """Arm ``i``'s share of the vector reset's options."""
        mine: dict[str, Any] = {}
        n = self.num_envs
        for key, value in options.items():
            if key == "perturbation":
                mine[key] = robots_of(value, n)[i]
            elif key in _OPTION_NDIM and np.ndim(value) == _OPTION_NDIM[key] + 1:
                if len(value) != n:
                    raise ValueError(
                        f"reset option {key!r} has {len(value)} entries for {n} arms: give "
                        "one value for all, or one per arm"
                    )
                mine[key] = value[i]
            else:
                mine[key] = value
        return mine

    def check_actions(self, actions: Any) -> np.ndarray:
        """The actions as float64 ``(num_envs, 3)`` clipped to [-1, 1]; ``ValueError`` for a
        wrong shape or a NaN or infinite entry (naming the arm)."""
        a = np.asarray(actions, dtype=np.float64)
        expected = (self.num_envs, len(ACTION_NAMES))
        if a.shape != expected:
            raise ValueError(
                f"actions have shape {a.shape}: expected {expected} = (num_envs, "
                f"{list(ACTION_NAMES)})"
            )
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"actions[{i}] = {a[i].tolist()} is not finite; every entry of "
                f"{list(ACTION_NAMES)} must be a finite number (values outside [-1, 1] are "
                "clipped)"
            )
        return np.clip(a, -1.0, 1.0)


def check_autoreset_mode(mode: Any, supported: AutoresetMode, env: str) -> None:
    """Refuse an autoreset mode other than ``supported`` (an ``AutoresetMode`` or its value).

    Raises:
        ConfigError: naming the mode and the one supported.
    """
    try:
        ok = AutoresetMode(mode) == supported
    except ValueError:
        ok = False
    if not ok:
        raise ConfigError(
            f"autoreset_mode = {mode!r}: {env} supports {supported!r} ({supported.value!r}) only"
        )


def check_own_actuation(env_class: type[ThrowArmEnv], physics: ThrowArmPhysics) -> None:
    """Refuse an env whose step, actuation or servo bus is its own: the vector env runs the
    bus and the physics steps itself (``ServoBus.delayed``, ``noisy``, :func:`clip_torques`;
    ``mujoco.rollout`` for a held step, ``ThrowArmPhysics.actuate_transmitted`` for the rest),
    so an override of ``ThrowArmEnv.step``, ``ThrowArmPhysics.actuate``,
    ``ThrowArmPhysics.actuate_transmitted`` or ``ServoBus.transmit`` would be skipped, and so
    would a physics ``step`` other than the two whose held steps are plain ``mj_step`` calls
    (``ThrowArmPhysics.step``, ``BasketPhysics.step``). A held step also computes the
    observation's arm state and the blow-up checks itself (``throw_env.held_swings``), so
    ``ThrowArmPhysics.arm_state``, ``state_is_finite`` and ``was_reset`` must be the base
    class's too.

    Raises:
        ConfigError: naming the class and the method.
    """
    for owner, base, name in (
        (env_class, ThrowArmEnv, "step"),
        (type(physics), ThrowArmPhysics, "actuate"),
        (type(physics), ThrowArmPhysics, "actuate_transmitted"),
        (type(physics), ThrowArmPhysics, "arm_state"),
        (type(physics), ThrowArmPhysics, "state_is_finite"),
        (type(physics), ThrowArmPhysics, "was_reset"),
        (type(physics.bus), ServoBus, "transmit"),
    ):
        if getattr(owner, name) is not getattr(base, name):
            raise ConfigError(
                f"{owner.__name__} overrides {base.__name__}.{name}, which the native vector "
                "env does not call (it runs the servo bus, the physics steps and a held step's "
                "observation itself): use "
                "gymnasium's SyncVectorEnv for it"
            )
    if type(physics).step not in _HELD_STEPS:
        raise ConfigError(
            f"{type(physics).__name__} overrides ThrowArmPhysics.step, which the native vector "
            "env does not call while the grip is shut (it steps held swings with "
            "mujoco.rollout): use gymnasium's SyncVectorEnv for it"
        )


def _positive_int(name: str, value: Any) -> int:
    try:
        return validation.integer(name, value, minimum=1)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc


def reset_mask_of(options: dict[str, Any], n: int) -> np.ndarray:
    """Pop a vector reset's ``reset_mask`` from ``options``: a bool array of shape ``(n,)``
    (default: every arm).

    Raises:
        ValueError: naming its shape and dtype, if it is not one.
    """
    mask = np.asarray(options.pop("reset_mask", np.ones(n, dtype=bool)))
    if mask.shape != (n,) or mask.dtype != np.bool_:
        raise ValueError(
            f"reset_mask has shape {mask.shape} and dtype {mask.dtype}: expected a bool "
            f"array of shape ({n},)"
        )
    return mask


def robots_of(value: Any, n: int) -> list[Any]:
    """A vector reset's ``perturbation`` option as one robot per arm: a list or tuple is one
    per arm, anything else (a ``Perturbation``, a dict, None) is for all.

    Raises:
        ValueError: for a list of another length than ``n``.
    """
    if not isinstance(value, list | tuple):
        return [value] * n
    if len(value) != n:
        raise ValueError(
            f"reset option 'perturbation' lists {len(value)} robots for {n} arms: give one "
            "robot for all, or a list of one per arm"
        )
    return list(value)


def seeds_of(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """One seed per arm: ``seed + i`` for an int (Gymnasium's convention), a list as given."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int | np.integer):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed lists {len(seeds)} seeds for {n} arms: give one int or {n} seeds")
    return seeds


def make_throw_arm(num_envs: int, **kwargs: Any) -> ThrowArmVectorEnv:
    """``gym.make_vec("ThrowArm-v0", num_envs, vectorization_mode="vector_entry_point")``."""
    return ThrowArmVectorEnv(num_envs, ThrowArmEnv, **kwargs)


def make_basket(num_envs: int, **kwargs: Any) -> ThrowArmVectorEnv:
    """``gym.make_vec("ThrowArmBasket-v0", num_envs, vectorization_mode="vector_entry_point")``."""
    return ThrowArmVectorEnv(num_envs, ThrowArmBasketEnv, **kwargs)
