"""Many throws per Python call above the baseline: native Gymnasium ``VectorEnv`` s of
``ThrowArmReleaseResidual-v0`` (and its basket form) and of ``ThrowArmMatch-v0``
(:class:`MatchVectorEnv`), and an SB3 ``VecEnv`` over any native vector env.

:class:`ReleaseResidualVectorEnv` runs ``num_envs`` throws per ``step``: each arm's residual
action becomes its release correction and its plan, then the baseline's batched path
(:meth:`baselines.policy.AnalyticThrowPolicy.act_batch`) and the native vector env of the task
(:class:`throw_env.vector.ThrowArmVectorEnv`) swing all the arms together until each throw
has landed. Arm ``i`` plays what ``gym.make("ThrowArmReleaseResidual-v0")`` seeded ``seed + i``
plays (tests: the same landings to 1e-9 m, the same outcomes). A throw is one episode, so the
vector env resets an arm in the step that ends it (``AutoresetMode.SAME_STEP``): the step
returns the next throw's context, and ``info["final_obs"]`` and ``info["final_info"]`` the
throw's own.

SB3 does not take Gymnasium's ``VectorEnv``; :class:`SB3VecEnv` gives it one as an SB3
``VecEnv``, in either autoreset mode (SB3's convention: a finished env is reset in the same
step, its last observation in ``info["terminal_observation"]``).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from agents.residual import RESIDUAL_ENV_DEFAULTS, ReleaseResidualWrapper
from baselines.policy import Controller
from throw_env.errors import ConfigError
from throw_env.throw_arm_basket_v0 import ThrowArmBasketEnv
from throw_env.throw_arm_v0 import ThrowArmEnv
from throw_env.vector import (
    ThrowArmVectorEnv,
    check_autoreset_mode,
    reset_mask_of,
    robots_of,
    seeds_of,
)


class ReleaseResidualVectorEnv(VectorEnv):
    """``num_envs`` per-throw release residuals, one throw each per ``step`` (module docstring).

    Args:
        num_envs: the number of arms.
        task: the single env of the throw, :class:`ThrowArmEnv` or :class:`ThrowArmBasketEnv`.
        num_threads: threads that step the arms' physics.
        max_speed_change, max_angle_change, max_time_change, controller, perturbation_ranges:
            :class:`agents.residual.ReleaseResidualWrapper`'s.
        max_episode_steps: ignored (a throw is one step; ``gym.make_vec`` passes the registered
            limit of 1).
        autoreset_mode: ``AutoresetMode.SAME_STEP``, the one supported (a throw is an episode).
        **env_kwargs: the task's keyword arguments (over the residual's reward defaults).

    Raises:
        ValueError: as the single residual env (``flight_in_one_step=False`` included).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self,
        num_envs: int,
        task: type[ThrowArmEnv] = ThrowArmEnv,
        num_threads: int = 1,
        max_speed_change: float = 0.10,
        max_angle_change: float = 0.10,
        max_time_change: float = 0.016,
        controller: Controller = "joint",
        perturbation_ranges: Mapping[str, tuple[float, float]] | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        **env_kwargs: Any,
    ):
        check_autoreset_mode(autoreset_mode, AutoresetMode.SAME_STEP, type(self).__name__)
        if env_kwargs.get("flight_in_one_step", True) is not True:
            raise ValueError(
                f"flight_in_one_step = {env_kwargs['flight_in_one_step']!r}: "
                "a release residual needs flight_in_one_step=True (one step, one throw)"
            )
        kwargs = {**RESIDUAL_ENV_DEFAULTS, **env_kwargs}
        self.inner = ThrowArmVectorEnv(num_envs, task, num_threads=num_threads, **kwargs)
        self.num_envs = self.inner.num_envs
        # The single residual around arm 0 is the one source of the spaces, the correction an
        # action stands for, the context and the baseline (never stepped itself).
        self._single = ReleaseResidualWrapper(
            self.inner.envs[0],
            max_speed_change,
            max_angle_change,
            max_time_change,
            controller,
            perturbation_ranges,
        )
        self.policy = self._single.base_policy
        self.policy.resize(self.num_envs)
        self.single_observation_space = self._single.observation_space
        self.single_action_space = self._single.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None

    @property
    def envs(self) -> list[ThrowArmEnv]:
        """The arms' task envs (read them; stepping one directly breaks the bookkeeping)."""
        return self.inner.envs

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """As :meth:`throw_env.vector.ThrowArmVectorEnv.reset`; returns the contexts."""
        obs, infos = self.inner.reset(seed=seed, options=options)
        return self._contexts(obs), infos

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        n = self.num_envs
        done = np.ones(n, dtype=bool)
        throws = self.throw(actions, range(n))
        final_obs = np.empty(n, dtype=object)
        final_infos: dict[str, Any] = {}
        totals = np.zeros(n)
        for i, (context, total, info) in enumerate(throws):
            final_obs[i], totals[i] = context, total
            final_infos = self._add_info(final_infos, info, i)
        obs, infos = self.inner.reset(options={"reset_mask": done})
        infos.update(final_obs=final_obs, _final_obs=done, final_info=final_infos, _final_info=done)
        return self._contexts(obs), totals, done.copy(), np.zeros(n, dtype=bool), infos

    def throw(
        self, actions: Any, arms: Sequence[int]
    ) -> list[tuple[np.ndarray, float, dict[str, Any]]]:
        """One corrected throw by each of ``arms`` (the rows of ``actions``, ``(num_envs, 3)``,
        of the other arms are ignored), without resetting them: per arm, the throw's last
        context, its return and its final ``info`` (what the single residual env's ``step``
        returns). The layer under :meth:`step`, for a vector of matches."""
        n = self.num_envs
        arms = list(arms)
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (n, 3):
            raise ValueError(f"residual actions have shape {a.shape}: expected ({n}, 3)")
        bad = [i for i in arms if not np.isfinite(a[i]).all()]
        if bad:
            raise ValueError(
                f"residual actions[{bad[0]}] = {a[bad[0]].tolist()}: need 3 finite numbers in "
                "[-1, 1]"
            )
        corrections = {i: self._single.correction(a[i]) for i in arms}
        start_obs = self.inner.observations.copy()
        episodes = {
            i: self.policy.start_episode(start_obs[i], correction=corrections[i], k=i) for i in arms
        }
        totals = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        finals: list[tuple[np.ndarray, dict[str, Any]] | None] = [None] * n
        active = list(arms)
        full = np.zeros((n, 3))
        while active:
            full[active] = self.policy.act_batch(self.inner.observations[active], active)
            rewards, finished = self.inner.step_arms(self.inner.check_actions(full), active)
            still = []
            for i in active:
                steps[i] += 1
                result = finished[i]
                if result is None:
                    totals[i] += rewards[i]
                    still.append(i)
                    continue
                obs, reward, terminated, truncated, info = result
                totals[i] += float(reward)
                if terminated or truncated:
                    finals[i] = (obs, info)
                else:
                    still.append(i)
            active = still
        out = []
        for i in arms:
            final = finals[i]
            assert final is not None
            obs, info = final
            info["correction"] = episodes[i].plan.correction
            info["correction_shrunk"] = episodes[i].plan.correction != corrections[i]
            info["inner_steps"] = int(steps[i])
            out.append((self._single._context(obs), float(totals[i]), info))
        return out

    def close(self, **kwargs: Any) -> None:
        self.inner.close()

    def _contexts(self, obs: np.ndarray) -> np.ndarray:
        return np.stack([self._single._context(row) for row in obs])


def make_release_residual(num_envs: int, **kwargs: Any) -> ReleaseResidualVectorEnv:
    """``gym.make_vec("ThrowArmReleaseResidual-v0", num_envs)``."""
    return ReleaseResidualVectorEnv(num_envs, ThrowArmEnv, **kwargs)


def make_basket_release_residual(num_envs: int, **kwargs: Any) -> ReleaseResidualVectorEnv:
    """``gym.make_vec("ThrowArmBasketReleaseResidual-v0", num_envs)``."""
    return ReleaseResidualVectorEnv(num_envs, ThrowArmBasketEnv, **kwargs)


# --- Matches --------------------------------------------------------------------------------


class MatchVectorEnv(VectorEnv):
    """``num_envs`` matches of ``ThrowArmMatch-v0``, one throw each per ``step``: match ``i``
    is the single match env seeded ``seed + i`` (tests: the same observations, and rewards and
    landings to 1e-9). The throws run in a :class:`ReleaseResidualVectorEnv`; each match's
    draws and history are kept by the single match env's own code (shallow copies of one
    match env, which share its residual env for its settings and never step it). Autoreset:
    next-step, as ``gym.make_vec`` of the single env.

    Args:
        num_envs: the number of matches.
        num_threads: threads that step the arms' physics.
        max_episode_steps: a step limit per match (``gym.make_vec`` passes the registered
            one, which covers every match).
        autoreset_mode: ``AutoresetMode.NEXT_STEP``, the one supported.
        **match_kwargs: :class:`agents.match.ThrowArmMatchEnv`'s (``render_mode`` is refused).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        num_threads: int = 1,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **match_kwargs: Any,
    ):
        from agents.match import ThrowArmMatchEnv

        check_autoreset_mode(autoreset_mode, AutoresetMode.NEXT_STEP, type(self).__name__)
        if match_kwargs.get("render_mode") is not None:
            raise ConfigError(
                f"render_mode = {match_kwargs['render_mode']!r}: a vector of matches does not "
                "render; render one match env"
            )
        prototype = ThrowArmMatchEnv(**match_kwargs)
        task = ThrowArmBasketEnv if prototype.task == "basket" else ThrowArmEnv
        self.inner = ReleaseResidualVectorEnv(
            num_envs, task, num_threads=num_threads, **prototype.residual_kwargs
        )
        self.num_envs = self.inner.num_envs
        self.matches = [copy.copy(prototype) for _ in range(self.num_envs)]
        for match in self.matches:
            match._past, match._arcs, match._releases, match._np_random = [], [], [], None
        self.max_episode_steps = max_episode_steps
        self.single_observation_space = prototype.observation_space
        self.single_action_space = prototype.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._started = False

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """New matches for every arm (or those of ``options["reset_mask"]``); ``seed`` and the
        other options as :meth:`throw_env.vector.ThrowArmVectorEnv.reset` (a ``perturbation``
        gives the robot of every throw, as the single match env's option)."""
        n = self.num_envs
        options = dict(options or {})
        mask = reset_mask_of(options, n)
        givens = robots_of(options.pop("perturbation", None), n)
        seeds = seeds_of(seed, n)
        obs, infos = self._new_matches(mask, seeds, givens, options)
        self._started = True
        return obs, infos

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("the vector env has not been reset: call reset() first")
        n = self.num_envs
        resetting = self._needs_reset.copy()
        arms = np.flatnonzero(~resetting).tolist()
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        infos: dict[str, Any] = {}
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (n, 3):
            raise ValueError(f"match actions have shape {a.shape}: expected ({n}, 3)")
        throw_actions = np.zeros((n, 3))
        base_actions: dict[int, np.ndarray | None] = {}
        for i in arms:  # the residual env's action (over the classical update's, if the base)
            throw_actions[i], base_actions[i] = self.matches[i].throw_action(a[i])
        for i, (_, total, info) in zip(arms, self.inner.throw(throw_actions, arms), strict=True):
            rewards[i] = self.matches[i].throw_reward(total, info, a[i])
            if base_actions[i] is not None:
                info["base_action"] = base_actions[i]
            terminated[i] = self.matches[i].record_throw(info, self.inner.policy.episode(i).plan)
            infos = self._add_info(infos, info, i)
        self._steps[arms] += 1
        truncated = np.zeros(n, dtype=bool)
        if self.max_episode_steps is not None:
            truncated = (self._steps >= self.max_episode_steps) & ~resetting & ~terminated
        going_on = ~resetting & ~terminated & ~truncated
        if going_on.any():  # the next throw of each match: the same robot, a new target
            robots = [m._perturbation for m in self.matches]
            contexts, _ = self.inner.reset(options={"reset_mask": going_on, "perturbation": robots})
            for i in np.flatnonzero(going_on).tolist():
                self.matches[i]._context = contexts[i]
        obs = np.stack([m._observation() for m in self.matches])
        if resetting.any():
            reset_obs, reset_infos = self._new_matches(resetting, [None] * n, [None] * n, {})
            obs[resetting] = reset_obs[resetting]
            for i in np.flatnonzero(resetting).tolist():
                infos = self._add_info(infos, arm_info(reset_infos, i), i)
        self._needs_reset = terminated | truncated
        return obs, rewards, terminated, truncated, infos

    def close(self, **kwargs: Any) -> None:
        self.inner.close()

    @property
    def envs(self) -> list[ThrowArmEnv]:
        """The arms' task envs (read them only)."""
        return self.inner.envs

    def _new_matches(
        self,
        mask: np.ndarray,
        seeds: Sequence[int | None],
        givens: Sequence[Any],
        options: dict[str, Any],
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start new matches on the arms of ``mask``: each match's draws (its RNG seeded by
        ``seeds`` where given, as ``gym.Env.reset`` does), then the first throw's reset."""
        inner_seeds: list[int | None] = [None] * self.num_envs
        robots: list[Any] = [m._perturbation for m in self.matches]
        for i in np.flatnonzero(mask).tolist():
            match = self.matches[i]
            if seeds[i] is not None or match._np_random is None:
                match._np_random, match._np_random_seed = seeding.np_random(seeds[i])
            match._preset, match._perturbation, inner_seeds[i] = match.draw_robot(match.np_random)
            robots[i] = match._perturbation if givens[i] is None else givens[i]
        contexts, infos = self.inner.reset(
            seed=inner_seeds, options={**options, "reset_mask": mask, "perturbation": robots}
        )
        presets = np.empty(self.num_envs, dtype=object)
        for i in np.flatnonzero(mask).tolist():
            match = self.matches[i]
            if givens[i] is not None:  # as the throw env checked and holds it
                match._perturbation, match._preset = self.inner.envs[i].perturbation, "given"
            match.start_match(contexts[i])
            presets[i] = match._preset
            self._steps[i] = 0
            self._needs_reset[i] = False
        infos["match_preset"], infos["_match_preset"] = presets, mask.copy()
        return np.stack([m._observation() for m in self.matches]), infos


def make_match(num_envs: int, **kwargs: Any) -> MatchVectorEnv:
    """``gym.make_vec("ThrowArmMatch-v0", num_envs)``."""
    return MatchVectorEnv(num_envs, **kwargs)


# --- SB3 --------------------------------------------------------------------------------------


def arm_info(infos: Mapping[str, Any], i: int) -> dict[str, Any]:
    """Arm ``i``'s ``info`` out of a Gymnasium vector ``infos`` (arrays and ``_key`` masks)."""
    info: dict[str, Any] = {}
    for key, value in infos.items():
        if key.startswith("_") or not infos.get(f"_{key}", np.zeros(i + 1, bool))[i]:
            continue
        info[key] = arm_info(value, i) if isinstance(value, dict) else value[i]
    return info


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a Gymnasium ``VectorEnv`` whose autoreset mode is next-step or
    same-step (the native ones here). SB3's conventions: ``step_wait`` returns the next
    episode's first observation for an env that finished, its last in
    ``info["terminal_observation"]``, and ``info["TimeLimit.truncated"]`` for a truncation.
    Wrap it in SB3's ``VecMonitor`` for episode statistics.
    """

    def __init__(self, vector_env: Any):
        self.vector_env = vector_env
        base = vector_env.unwrapped
        self._mode = base.metadata.get("autoreset_mode")
        if self._mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(
                f"autoreset mode {self._mode!r}: SB3VecEnv needs next-step or same-step autoreset"
            )
        super().__init__(
            vector_env.num_envs, vector_env.single_observation_space, vector_env.single_action_space
        )
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds)
        seed = None if all(s is None for s in seeds) else seeds
        obs, infos = self.vector_env.reset(seed=seed)
        self._reset_seeds()
        self.reset_infos = [arm_info(infos, i) for i in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        assert self._actions is not None, "step_async first"
        obs, rewards, terminated, truncated, infos = self.vector_env.step(self._actions)
        done = terminated | truncated
        n = self.num_envs
        if self._mode == AutoresetMode.SAME_STEP:
            finals = infos.get("final_info", {})
            arm_infos = [arm_info(finals, i) if done[i] else arm_info(infos, i) for i in range(n)]
            for i in np.flatnonzero(done).tolist():
                arm_infos[i]["terminal_observation"] = infos["final_obs"][i]
        else:
            arm_infos = [arm_info(infos, i) for i in range(n)]
            if done.any():
                for i in np.flatnonzero(done).tolist():
                    arm_infos[i]["terminal_observation"] = obs[i].copy()
                reset_obs, _ = self.vector_env.reset(options={"reset_mask": done})
                obs = np.where(done[:, None], reset_obs, obs)
        for i in np.flatnonzero(done).tolist():
            arm_infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), done, arm_infos

    def close(self) -> None:
        self.vector_env.close()

    def _arms(self, indices: Any) -> list[Any]:
        envs = self.vector_env.unwrapped.envs
        return [envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(env, attr_name) for env in self._arms(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for env in self._arms(indices):
            setattr(env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        return [
            getattr(env, method_name)(*method_args, **method_kwargs) for env in self._arms(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.vector_env.render()
        return list(frames) if frames is not None else [None] * self.num_envs
