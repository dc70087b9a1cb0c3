"""The training envs: SB3 VecEnvs of Monitor-wrapped ThrowArm envs, in this process or in
worker processes, and a close that never waits for ever on a worker."""

from __future__ import annotations

import functools
import os
import signal
import time
from collections.abc import Callable, Mapping
from typing import Any

from agents import ENVS

MONITOR_KEYWORDS = ("is_success", "landing_error")
#: Env processes a run may start per CPU of the machine (each is a process with its pipes).
N_ENVS_PER_CPU = 4


def max_n_envs() -> int:
    """The most env processes a run may start on this machine: :data:`N_ENVS_PER_CPU` per CPU
    (more only wait for a core, and each takes a process and its pipes).

    Returns:
        The bound.
    """
    return N_ENVS_PER_CPU * (os.cpu_count() or 1)


def qualified(env_id: str) -> str:
    """``package:<id>``, so that subprocess workers import (and register) the env's package."""
    if ":" in env_id:
        return env_id
    return f"agents:{env_id}" if env_id in ENVS else f"throw_env:{env_id}"


def _make_env(env_id: str, rank: int, seed: int, env_kwargs: dict[str, Any], quiet: bool) -> Any:
    """One Monitor-wrapped env. In a worker process (``quiet``) Ctrl-C is ignored: a terminal's
    SIGINT reaches every process of the job, and the parent must be the one to stop the run and
    close the workers."""
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    if quiet:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    env = gym.make(qualified(env_id), **env_kwargs)
    env.action_space.seed(seed + rank)
    return Monitor(env, info_keywords=MONITOR_KEYWORDS)


def make_vec_env(
    env_id: str, n_envs: int, seed: int, env_kwargs: Mapping[str, Any], subproc: bool
) -> Any:
    """SB3 VecEnv of ``n_envs`` Monitor-wrapped envs, seeded ``seed, seed + 1, ...`` (as SB3's
    ``make_vec_env``); subprocess workers ignore SIGINT."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns: list[Callable[[], Any]] = [
        functools.partial(_make_env, env_id, rank, seed, dict(env_kwargs), subproc)
        for rank in range(n_envs)
    ]
    vec = SubprocVecEnv(fns) if subproc else DummyVecEnv(fns)
    vec.seed(seed)
    return vec


#: The env ids with a native vector env (``gym.make_vec``'s ``vector_entry_point``).
VECTOR_ENV_IDS = (
    "ThrowArm-v0",
    "ThrowArmBasket-v0",
    "ThrowArmReleaseResidual-v0",
    "ThrowArmBasketReleaseResidual-v0",
    "ThrowArmMatch-v0",
)


def make_native_vec_env(
    env_id: str, num_envs: int, seed: int, env_kwargs: Mapping[str, Any]
) -> Any:
    """SB3 VecEnv over the env's native vector env of ``num_envs`` arms in this process
    (:class:`agents.vector_residual.SB3VecEnv`, under SB3's ``VecMonitor``), arm ``i`` seeded
    ``seed + i`` as :func:`make_vec_env` seeds its envs."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecMonitor

    import agents
    from agents.vector_residual import SB3VecEnv

    gym.register_envs(agents)
    vector = gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **dict(env_kwargs)
    )
    vector.action_space.seed(seed)
    vec = VecMonitor(SB3VecEnv(vector), info_keywords=MONITOR_KEYWORDS)
    vec.seed(seed)
    return vec


#: Seconds a closing VecEnv waits for its workers to exit before terminating them.
CLOSE_TIMEOUT_S = 10.0


def close_quietly(vec_env: Any, timeout: float = CLOSE_TIMEOUT_S) -> None:
    """Close a VecEnv whose workers may be gone, busy or out of step, without waiting forever.

    ``SubprocVecEnv.close()`` first reads the answer of every worker of an unfinished
    ``step_async``, and blocks for ever on one whose answer was already read when a Ctrl-C
    cut ``step_wait`` short. Here each worker is asked to close (a busy one closes once its
    step is done), given ``timeout`` seconds in all to exit, and terminated (then killed) if it
    has not. Other VecEnvs are closed as usual; a broken pipe is not an error here.
    """
    from stable_baselines3.common.vec_env import SubprocVecEnv

    if not isinstance(vec_env, SubprocVecEnv):
        try:
            vec_env.close()
        except (EOFError, BrokenPipeError, ConnectionResetError, OSError):
            pass
        return
    if vec_env.closed:
        return
    for remote in vec_env.remotes:
        try:
            remote.send(("close", None))
        except (EOFError, BrokenPipeError, ConnectionResetError, OSError):
            pass  # that worker is gone
    deadline = time.monotonic() + timeout
    for process in vec_env.processes:
        process.join(max(0.0, deadline - time.monotonic()))
    for process in vec_env.processes:
        if process.is_alive():
            process.terminate()
            process.join(timeout)
        if process.is_alive():
            process.kill()
            process.join()
    for remote in vec_env.remotes:
        remote.close()
    vec_env.waiting = False
    vec_env.closed = True
