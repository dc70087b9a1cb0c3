"""Many per-throw release residuals in one call: a native Gymnasium ``VectorEnv`` of
``ThrowArmReleaseResidual-v0`` (and its basket form), and an SB3 ``VecEnv`` over any native
vector env.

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

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from agents.residual import RESIDUAL_ENV_DEFAULTS, ReleaseResidualWrapper
from baselines.policy import Controller
from throw_env.throw_arm_basket_v0 import ThrowArmBasketEnv
from throw_env.throw_arm_v0 import ThrowArmEnv
from throw_env.vector import ThrowArmVectorEnv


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
        **env_kwargs: Any,
    ):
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
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (n, 3):
            raise ValueError(f"residual actions have shape {a.shape}: expected ({n}, 3)")
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"residual actions[{i}] = {a[i].tolist()}: need 3 finite numbers in [-1, 1]"
            )
        corrections = [self._single.correction(row) for row in a]
        start_obs = self.inner.observations.copy()
        episodes = [
            self.policy.start_episode(start_obs[i], correction=corrections[i], k=i)
            for i in range(n)
        ]
        totals = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        finals: list[tuple[np.ndarray, dict[str, Any]] | None] = [None] * n
        active = list(range(n))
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
        final_obs = np.empty(n, dtype=object)
        final_infos: dict[str, Any] = {}
        for i, final in enumerate(finals):
            assert final is not None
            obs, info = final
            info["correction"] = episodes[i].plan.correction
            info["correction_shrunk"] = episodes[i].plan.correction != corrections[i]
            info["inner_steps"] = int(steps[i])
            final_obs[i] = self._single._context(obs)
            final_infos = self._add_info(final_infos, info, i)
        obs, infos = self.inner.reset(options={"reset_mask": np.ones(n, dtype=bool)})
        done = np.ones(n, dtype=bool)
        infos.update(final_obs=final_obs, _final_obs=done, final_info=final_infos, _final_info=done)
        return self._contexts(obs), totals, done.copy(), np.zeros(n, dtype=bool), infos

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
        seeds = [s for s in self._seeds]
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
