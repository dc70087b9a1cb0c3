"""Speed benchmark: every figure from one interleaved run on one machine, reported as ratios.

Machines here vary by 2x or more from day to day, so absolute rates mean little; what the
report judges are ratios taken within one round (the same seconds of the same machine), then
the median over rounds. Each round runs every measurement once, in a shuffled order.

What is measured (a *control step* is one env step: ``frame_skip`` physics steps):

- ``throw``: whole throws of ``AnalyticThrowPolicy`` on ``ThrowArm-v0`` (reset, plan, swing,
  the releasing step that flies the ball), each part timed apart; and the same throws replayed
  as raw physics (``mj_step`` with the throw's own torques and release), the physics limit.
- ``env_step``: ``ThrowArm-v0`` swing steps under random torques (``gym.make``'s wrappers
  included) against raw ``mj_step(nstep=frame_skip)`` on its model; the same for Reacher-v5.
- ``residual``: ``ThrowArmResidual-v0`` swing steps and ``ThrowArmReleaseResidual-v0`` throws.
- ``pool``: baseline throws with 1 and 2 worker processes.
- ``recording``: the closed loop with ``RerunRecorder`` around the env.
- ``training``: env steps/s while SB3's SAC trains the per-throw residual with 1 and with 2
  subprocess workers, and the share of that wall time spent in gradient updates.
- ``vector``: whole baseline throws through the native vector env (``throw_env.vector``, the
  baseline's batched path) with one and two threads, and the same throws as raw physics.
- ``release_vector``: release residual throws through its native vector env against the single
  env in two ``SubprocVecEnv`` workers; ``vector_training``: SAC env steps/s on each, with the
  same gradient steps per env step.
- once, after the rounds: the memory of a process holding ``memory_envs`` arms.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import random
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import agents
from agents.files import check_writable
from agents.reporting import Provenance, markdown_table
from agents.vec_envs import close_quietly, make_vec_env
from baselines.evaluation import play_episode
from baselines.policy import AnalyticThrowPolicy
from throw_env import validation
from throw_env.errors import settings_check

gym.register_envs(agents)  # the residual and match envs

Figures = dict[str, float]


@dataclasses.dataclass
class BenchConfig:
    """Speed benchmark of ThrowArm: every figure from one interleaved run, as ratios."""

    rounds: int = 5
    """rounds; each runs every measurement once (>= 5 for a result)"""
    throws: int = 20
    """closed-loop throws per round (also the replayed, the recorded and the residual ones)"""
    env_steps: int = 3000
    """ThrowArm-v0 and ThrowArmResidual-v0 swing steps per round"""
    reacher_steps: int = 10000
    """Reacher-v5 steps per round, and as many raw steps"""
    pool_throws: int = 20
    """throws per worker process per round"""
    train_steps: int = 300
    """SAC steps per round of the training measurement, after the learning_starts steps"""
    vector_envs: int = 64
    """arms of the native vector env (whole throws, threads)"""
    residual_vector_envs: int = 16
    """arms of the release residual's native vector env (throws/s, SAC training)"""
    memory_envs: int = 256
    """arms of the native vector env whose process memory is reported"""
    preset: str = "nominal"
    """ThrowArm perturbation preset"""
    seed: int = 0
    """seed of the first throw and of the random actions"""
    out: Path | None = None
    """markdown report to write (default: print only)"""
    quick: bool = False
    """2 rounds of tiny counts: a smoke test, not a result"""


_QUICK: dict[str, Any] = {
    "rounds": 2,
    "throws": 2,
    "env_steps": 200,
    "reacher_steps": 300,
    "pool_throws": 2,
    "train_steps": 20,
    "vector_envs": 4,
    "residual_vector_envs": 4,
    "memory_envs": 8,
}


def _base(env: gym.Env) -> Any:
    """The unwrapped MuJoCo env (typed loosely: its attributes are the subclass's)."""
    return env.unwrapped


def _make(env_id: str, preset: str, **kwargs: Any) -> gym.Env:
    return gym.make(env_id, preset=preset, **kwargs)


# --- Fixtures -----------------------------------------------------------------------------------


@dataclasses.dataclass
class _Fixtures:
    loop_env: gym.Env
    policy: AnalyticThrowPolicy
    env: gym.Env
    raw_model: mujoco.MjModel
    raw_data: mujoco.MjData
    reacher: gym.Env
    reacher_model: mujoco.MjModel
    reacher_data: mujoco.MjData
    residual: gym.Env
    release: gym.Env
    pools: dict[int, Any]
    tmp: Path
    vectors: dict[int, Any]  # threads -> the native ThrowArm-v0 vector env
    vector_policy: AnalyticThrowPolicy
    release_vector: Any  # the release residual's native vector env, 2 threads
    release_workers: Any  # the single release residual env in 2 SubprocVecEnv workers


def _worker_init(preset: str) -> None:
    global _WORKER
    env = gym.make("throw_env:ThrowArm-v0", preset=preset)
    _WORKER = (env, AnalyticThrowPolicy(env))


_WORKER: tuple[gym.Env, AnalyticThrowPolicy] | None = None


def _worker_throws(seeds: Sequence[int]) -> tuple[int, float]:
    assert _WORKER is not None
    env, policy = _WORKER
    t0 = time.perf_counter()
    for seed in seeds:
        _throw(env, policy, int(seed))
    return len(seeds), time.perf_counter() - t0


def _fixtures(c: BenchConfig, tmp: Path) -> _Fixtures:
    loop_env = _make("ThrowArm-v0", c.preset)
    env = _make("ThrowArm-v0", c.preset)
    raw_model = mujoco.MjModel.from_xml_path(_base(env).fullpath)
    reacher = gym.make("Reacher-v5")
    reacher_model = mujoco.MjModel.from_xml_path(_base(reacher).fullpath)
    ctx = multiprocessing.get_context("spawn")
    pools = {n: ctx.Pool(n, initializer=_worker_init, initargs=(c.preset,)) for n in (1, 2)}
    vectors: dict[int, Any] = {
        n: gym.make_vec("ThrowArm-v0", c.vector_envs, preset=c.preset, num_threads=n).unwrapped
        for n in (1, 2)
    }
    release_id = "ThrowArmReleaseResidual-v0"
    release_vector = gym.make_vec(
        release_id, c.residual_vector_envs, preset=c.preset, num_threads=2
    ).unwrapped
    release_workers = make_vec_env(release_id, 2, 0, {"preset": c.preset}, subproc=True)
    return _Fixtures(
        loop_env=loop_env,
        policy=AnalyticThrowPolicy(loop_env),
        env=env,
        raw_model=raw_model,
        raw_data=mujoco.MjData(raw_model),
        reacher=reacher,
        reacher_model=reacher_model,
        reacher_data=mujoco.MjData(reacher_model),
        residual=_make("ThrowArmResidual-v0", c.preset),
        release=_make("ThrowArmReleaseResidual-v0", c.preset),
        pools=pools,
        tmp=tmp,
        vectors=vectors,
        vector_policy=AnalyticThrowPolicy(vectors[1].envs[0]),
        release_vector=release_vector,
        release_workers=release_workers,
    )


# --- Whole throws and their physics -------------------------------------------------------------


def _throw(env: gym.Env, policy: AnalyticThrowPolicy, seed: int) -> dict[str, Any]:
    obs, _ = env.reset(seed=seed)
    return play_episode(env, policy, obs).info


@dataclasses.dataclass
class _ThrowLog:
    """One throw's controls, for a raw-physics replay."""

    qpos: np.ndarray
    ctrl: list[np.ndarray]
    release_step: int


def measure_throws(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    """Whole baseline throws, each part timed, then the same throws as raw physics."""
    env, policy, clock = fx.loop_env, fx.policy, time.perf_counter
    physics = _base(env).physics
    reset = plan = swing = release = policy_time = 0.0
    swing_steps = 0
    logs: list[_ThrowLog] = []
    for seed in range(c.seed, c.seed + c.throws):
        t0 = clock()
        obs, _ = env.reset(seed=seed)
        t1 = clock()
        policy.start_episode(obs)
        t2 = clock()
        reset, plan = reset + t1 - t0, plan + t2 - t1
        log = _ThrowLog(_base(env).data.qpos.copy(), [], -1)
        while True:
            ta = clock()
            action = policy(obs)
            tp = clock()
            obs, _, terminated, truncated, info = env.step(action)
            tb = clock()
            policy_time += tp - ta
            log.ctrl.append(physics.applied_torque)
            if action[2] > 0 and log.release_step < 0:
                log.release_step = len(log.ctrl) - 1
                release += tb - ta
                log.ctrl += [np.zeros(2)] * _flight_steps(info, physics.control_dt)
            else:
                swing, swing_steps = swing + tb - ta, swing_steps + 1
            if terminated or truncated:
                break
        logs.append(log)
    total = reset + plan + swing + release
    raw, raw_release = _replay(fx, logs)
    n = c.throws
    steps = swing_steps + n
    return {
        "throw_rate": n / total,
        "physics_throw_rate": n / raw,
        "throw_ms": total / n * 1e3,
        "physics_throw_ms": raw / n * 1e3,
        "swing_steps": swing_steps / n,
        "policy_us": policy_time / steps * 1e6,
        "plan_share": plan / total,
        "reset_ms": reset / n * 1e3,
        "plan_ms": plan / n * 1e3,
        "swing_step_us": swing / swing_steps * 1e6,
        "release_step_ms": release / n * 1e3,
        "raw_release_ms": raw_release / n * 1e3,
        "flight_cost": release / raw_release,
    }


def _flight_steps(info: dict[str, Any], control_dt: float) -> int:
    """Control steps of a releasing step's flight after the one that released, for the replay:
    the time from release to the episode's end (s), less that step."""
    return round((info["sim_time"] - info["release_time"]) / control_dt - 1)


def _replay(fx: _Fixtures, logs: Sequence[_ThrowLog]) -> tuple[float, float]:
    """Seconds of raw ``mj_step(nstep=frame_skip)`` for the logged throws: all of them, and the
    releasing step plus the flight alone."""
    m, d = fx.raw_model, fx.raw_data
    grip = m.equality("grip").id
    nstep = _base(fx.loop_env).frame_skip
    clock, total, flight = time.perf_counter, 0.0, 0.0
    for log in logs:
        mujoco.mj_resetData(m, d)
        d.qpos[:] = log.qpos
        mujoco.mj_forward(m, d)
        t0 = clock()
        for k, ctrl in enumerate(log.ctrl):
            if k == log.release_step:
                t_release = clock()
                d.eq_active[grip] = 0
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d, nstep=nstep)
        t1 = clock()
        total += t1 - t0
        if log.release_step >= 0:
            flight += t1 - t_release
    return total, flight


def _replay_together(vec: Any, logs: Sequence[_ThrowLog]) -> float:
    """Seconds of raw ``mj_step(nstep=frame_skip)`` for the logged throws of a vector env's
    arms stepped together, as the vector env steps them: control step by control step, each
    arm on its own model and a data of its own (the physics limit of ``N`` arms, whose data
    do not all fit in the cache as one arm's do)."""
    arms = [env for env, log in zip(vec.envs, logs, strict=True) if log.ctrl]
    logs = [log for log in logs if log.ctrl]
    models = [env.model for env in arms]
    datas = [mujoco.MjData(m) for m in models]
    grips = [m.equality("grip").id for m in models]
    nstep = arms[0].frame_skip if arms else 1
    for m, d, log in zip(models, datas, logs, strict=True):
        d.qpos[:] = log.qpos
        mujoco.mj_forward(m, d)
    clock, total = time.perf_counter, 0.0
    for k in range(max((len(log.ctrl) for log in logs), default=0)):
        t0 = clock()
        for m, d, log, grip in zip(models, datas, logs, grips, strict=True):
            if k < len(log.ctrl):
                if k == log.release_step:
                    d.eq_active[grip] = 0
                d.ctrl[:] = log.ctrl[k]
                mujoco.mj_step(m, d, nstep=nstep)
        total += clock() - t0
    return total


# --- The native vector env --------------------------------------------------------------------


def _vector_throws(
    vec: Any, policy: AnalyticThrowPolicy, seed: int
) -> tuple[float, float, list[_ThrowLog]]:
    """One baseline throw per arm of a native vector env (``throw_env.vector``), stepping only
    the arms still throwing: seconds in all (reset, plan, swing, flight), seconds of the first
    step (the plans), and each arm's controls for the raw replay (logged untimed)."""
    clock, n = time.perf_counter, vec.num_envs
    policy.resize(n)
    policy.reset()
    t0 = clock()
    vec.reset(seed=seed)
    elapsed, plans = clock() - t0, 0.0
    logs = [_ThrowLog(env.data.qpos.copy(), [], -1) for env in vec.envs]
    active, actions = list(range(n)), np.zeros((n, 3))
    while active:
        t0 = clock()
        actions[active] = policy.act_batch(vec.observations[active], active)
        _, finished = vec.step_arms(vec.check_actions(actions), active)
        dt = clock() - t0
        elapsed, plans = elapsed + dt, plans if plans else dt
        still = []
        for i in active:
            log, result = logs[i], finished[i]
            log.ctrl.append(vec.envs[i].physics.applied_torque)
            if actions[i, 2] > 0 and log.release_step < 0:
                log.release_step = len(log.ctrl) - 1
                if result is not None and "release_time" in result[4]:
                    log.ctrl += [np.zeros(2)] * _flight_steps(result[4], vec.envs[i].dt)
            if result is None or not (result[2] or result[3]):
                still.append(i)
        active = still
    return elapsed, plans, logs


def measure_vector(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    """Whole baseline throws through the native vector env, one and two threads, against the
    same throws as raw physics on one thread."""
    out: Figures = {}
    for threads in (1, 2) if r % 2 == 0 else (2, 1):
        vec = fx.vectors[threads]
        elapsed, plans, logs = _vector_throws(vec, fx.vector_policy, c.seed)
        out[f"vector{threads}_rate"] = vec.num_envs / elapsed
        out[f"vector{threads}_plan_share"] = plans / elapsed
        if threads == 1:
            raw, _ = _replay(fx, logs)
            out["vector_physics_rate"] = vec.num_envs / raw
            out["vector_physics_together_rate"] = vec.num_envs / _replay_together(vec, logs)
    out["vector_vs_physics"] = out["vector1_rate"] / out["vector_physics_rate"]
    out["vector_vs_physics_together"] = out["vector1_rate"] / out["vector_physics_together_rate"]
    out["physics_together_vs_alone"] = (
        out["vector_physics_together_rate"] / out["vector_physics_rate"]
    )
    out["vector_vs_physics_unplanned"] = out["vector_vs_physics"] / (
        1.0 - out["vector1_plan_share"]
    )
    out["vector_threads"] = out["vector2_rate"] / out["vector1_rate"]
    return out


def measure_release_vector(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    """Release residual throws/s: the native vector env (2 threads) against the single env in
    two SubprocVecEnv workers, on the same number of throws."""
    n = fx.release_vector.num_envs
    rng = np.random.default_rng(c.seed + r)
    actions = rng.uniform(-1.0, 1.0, size=(n, 3)).astype(np.float32)
    fx.release_vector.reset(seed=c.seed + r)
    t0 = time.perf_counter()
    fx.release_vector.step(actions)
    vector_rate = n / (time.perf_counter() - t0)
    workers = fx.release_workers
    workers.reset()
    t0 = time.perf_counter()
    for k in range(0, n, 2):
        workers.step(actions[k : k + 2])
    workers_rate = 2 * math.ceil(n / 2) / (time.perf_counter() - t0)
    return {
        "release_vector_rate": vector_rate,
        "release_workers_rate": workers_rate,
        "release_vector_vs_workers": vector_rate / workers_rate,
    }


def measure_vector_training(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    """SAC on the per-throw residual: env steps/s with the native vector env of
    ``residual_vector_envs`` arms against 2 SubprocVecEnv workers, with the hyperparameter
    file's settings and its gradient steps per env step (``gradient_steps`` scaled with the
    number of envs, so both make the same updates per throw)."""
    from agents.hyperparameters import algo_class, load_hyperparams, split_hyperparams
    from agents.vec_envs import make_native_vec_env

    env_id = "ThrowArmReleaseResidual-v0"
    zoo, kwargs = split_hyperparams(load_hyperparams("sac", env_id))
    per_step = float(kwargs.get("gradient_steps", 1)) / float(zoo.get("n_envs", 1))
    out: Figures = {}
    for kind in ("vector", "workers") if r % 2 == 0 else ("workers", "vector"):
        n = c.residual_vector_envs if kind == "vector" else 2
        seed = 1000 * (r + 1)
        vec = (
            make_native_vec_env(env_id, n, seed, {"preset": c.preset})
            if kind == "vector"
            else make_vec_env(env_id, n, seed, {"preset": c.preset}, subproc=True)
        )
        settings = {**kwargs, "gradient_steps": max(1, round(per_step * n))}
        steps = max(c.train_steps, 4 * n)
        try:
            model = algo_class("sac")(
                zoo.get("policy", "MlpPolicy"), vec, seed=r, device="cpu", **settings
            )
            model.learn(total_timesteps=int(kwargs.get("learning_starts", 100)))  # untimed
            t0 = time.perf_counter()
            model.learn(total_timesteps=steps, reset_num_timesteps=False)
            out[f"train_{kind}_rate"] = steps / (time.perf_counter() - t0)
        finally:
            close_quietly(vec)
    out["train_vector_vs_workers"] = out["train_vector_rate"] / out["train_workers_rate"]
    return out


def vector_memory(num_envs: int, preset: str) -> dict[str, float]:
    """The resident memory of a fresh process holding a native ThrowArm-v0 vector env of
    ``num_envs`` arms, reset and stepped once, and of the same process before: MB."""
    import subprocess
    import sys

    code = (
        "import resource, gymnasium as gym, numpy as np, throw_env\n"
        "gym.register_envs(throw_env)\n"
        "def rss():\n"
        "    return int(open('/proc/self/statm').read().split()[1]) * 4096 / 1e6\n"
        "before = rss()\n"
        f"vec = gym.make_vec('ThrowArm-v0', {num_envs}, preset={preset!r})\n"
        "vec.reset(seed=0)\n"
        f"vec.step(np.zeros(({num_envs}, 3)))\n"
        "print(before, rss())\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    before, after = (float(v) for v in result.stdout.split())
    return {
        "memory_before_mb": before,
        "memory_mb": after,
        "memory_per_arm_mb": (after - before) / num_envs,
    }


# --- Env steps against raw steps -----------------------------------------------------------------


def _raw_rate(
    model: mujoco.MjModel, data: mujoco.MjData, n: int, nstep: int, episode: int, seed: int
) -> float:
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    ctrl = rng.uniform(low, high, size=(n, model.nu))
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    clock, elapsed, i = time.perf_counter, 0.0, 0
    while i < n:
        if key >= 0:
            mujoco.mj_resetDataKeyframe(model, data, key)
        else:
            mujoco.mj_resetData(model, data)
        stop = min(n, i + episode)
        t0 = clock()
        for k in range(i, stop):
            data.ctrl[:] = ctrl[k]
            mujoco.mj_step(model, data, nstep=nstep)
        elapsed += clock() - t0
        i = stop
    return n / elapsed


def _env_rate(env: gym.Env, actions: np.ndarray, seed: int) -> float:
    clock, stepping, i, resets = time.perf_counter, 0.0, 0, 0
    step = env.step
    while i < len(actions):
        env.reset(seed=seed + resets)
        resets += 1
        t0 = clock()
        while i < len(actions):
            _, _, terminated, truncated, _ = step(actions[i])
            i += 1
            if terminated or truncated:
                break
        stepping += clock() - t0
    return len(actions) / stepping


def measure_env_step(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    rng = np.random.default_rng(c.seed + r)
    actions = rng.uniform(-1.0, 1.0, size=(c.env_steps, 3)).astype(np.float32)
    actions[:, 2] = -1.0  # the swing only: no release
    nstep = _base(fx.env).frame_skip
    episode = fx.env.spec.max_episode_steps if fx.env.spec else 200
    env_rate = _env_rate(fx.env, actions, c.seed)
    raw_rate = _raw_rate(fx.raw_model, fx.raw_data, c.env_steps, nstep, episode or 200, c.seed + r)
    space: Any = fx.reacher.action_space
    reacher_actions = rng.uniform(space.low, space.high, size=(c.reacher_steps, 2)).astype(
        np.float32
    )
    reacher_rate = _env_rate(fx.reacher, reacher_actions, c.seed)
    reacher_raw = _raw_rate(
        fx.reacher_model,
        fx.reacher_data,
        c.reacher_steps,
        _base(fx.reacher).frame_skip,
        50,
        c.seed + r,
    )
    return {
        "env_step_us": 1e6 / env_rate,
        "raw_step_us": 1e6 / raw_rate,
        "env_overhead_us": 1e6 / env_rate - 1e6 / raw_rate,
        "env_cost": raw_rate / env_rate,
        "reacher_step_us": 1e6 / reacher_rate,
        "reacher_raw_us": 1e6 / reacher_raw,
        "reacher_overhead_us": 1e6 / reacher_rate - 1e6 / reacher_raw,
        "reacher_cost": reacher_raw / reacher_rate,
        "env_steps_per_s": env_rate,
    }


# --- Residual envs --------------------------------------------------------------------------------


def measure_residual(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    rng = np.random.default_rng(c.seed + r)
    actions = rng.uniform(-1.0, 1.0, size=(c.env_steps, 2)).astype(np.float32)
    env, clock = fx.residual, time.perf_counter
    swing, n, i, episode = 0.0, 0, 0, 0
    while i < len(actions):
        env.reset(seed=c.seed + episode)
        episode += 1
        while i < len(actions):
            t0 = clock()
            _, _, terminated, truncated, info = env.step(actions[i])
            dt = clock() - t0
            i += 1
            if terminated or truncated:
                break  # the releasing step flies the ball: not a swing step
            swing, n = swing + dt, n + 1
    release_actions = rng.uniform(-1.0, 1.0, size=(c.throws, 3)).astype(np.float32)
    t0 = clock()
    for k, action in enumerate(release_actions):
        fx.release.reset(seed=c.seed + k)
        fx.release.step(action)
    release_rate = c.throws / (clock() - t0)
    return {"residual_swing_step_us": swing / n * 1e6, "release_throw_rate": release_rate}


# --- Processes, recording, training -----------------------------------------------------------------


def measure_pool(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    out: Figures = {}
    for n in (1, 2) if r % 2 == 0 else (2, 1):
        tasks = [
            list(range(100_000 * (k + 1), 100_000 * (k + 1) + c.pool_throws)) for k in range(n)
        ]
        t0 = time.perf_counter()
        done = sum(k for k, _ in fx.pools[n].map(_worker_throws, tasks, chunksize=1))
        out[f"pool{n}_rate"] = done / (time.perf_counter() - t0)
    out["pool_speedup"] = out["pool2_rate"] / out["pool1_rate"]
    return out


def measure_recording(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    from throw_env.recording import RerunRecorder

    env = _make("ThrowArm-v0", c.preset)
    policy = AnalyticThrowPolicy(env)
    seeds = range(c.seed, c.seed + c.throws)
    t0 = time.perf_counter()
    for seed in seeds:
        _throw(env, policy, seed)
    plain = time.perf_counter() - t0
    path = fx.tmp / f"round{r}.rrd"
    recorder = RerunRecorder(env, path, extra_series=lambda info: policy.reference_series())
    t0 = time.perf_counter()
    for seed in seeds:
        _throw(recorder, policy, seed)
    recorder.close()
    recorded = time.perf_counter() - t0
    path.unlink()
    return {"recording_cost": recorded / plain}


def measure_training(fx: _Fixtures, c: BenchConfig, r: int) -> Figures:
    """SAC on the per-throw residual, past ``learning_starts``: env steps per second of wall
    time with 1 and 2 subprocess workers, and the share of the 2-worker run in updates."""
    from agents.hyperparameters import algo_class, load_hyperparams, split_hyperparams
    from agents.training import update_timer

    env_id = "ThrowArmReleaseResidual-v0"
    zoo, kwargs = split_hyperparams(load_hyperparams("sac", env_id))
    out: Figures = {}
    for n in (1, 2) if r % 2 == 0 else (2, 1):
        vec = make_vec_env(env_id, n, 1000 * (r + 1), {"preset": c.preset}, subproc=True)
        try:
            model = algo_class("sac")(
                zoo.get("policy", "MlpPolicy"), vec, seed=r, device="cpu", **kwargs
            )
            model.learn(total_timesteps=int(kwargs.get("learning_starts", 100)))  # fill, untimed
            timer = update_timer()
            t0 = time.perf_counter()
            model.learn(total_timesteps=c.train_steps, callback=timer, reset_num_timesteps=False)
            wall = time.perf_counter() - t0
        finally:
            close_quietly(vec)
        out[f"train{n}_rate"] = c.train_steps / wall
        out[f"train{n}_update_share"] = timer.seconds / wall
    out["train_speedup"] = out["train2_rate"] / out["train1_rate"]
    return out


MEASUREMENTS: dict[str, Callable[[_Fixtures, BenchConfig, int], Figures]] = {
    "throws": measure_throws,
    "env_step": measure_env_step,
    "residual": measure_residual,
    "pool": measure_pool,
    "recording": measure_recording,
    "training": measure_training,
    "vector": measure_vector,
    "release_vector": measure_release_vector,
    "vector_training": measure_vector_training,
}


# --- The run and its report -------------------------------------------------------------------------


def derived(f: Figures) -> Figures:
    """Ratios across measurements of one round."""
    out = dict(f)
    out["throw_vs_physics"] = f["throw_rate"] / f["physics_throw_rate"]
    out["overhead_vs_reacher"] = f["env_overhead_us"] / f["reacher_overhead_us"]
    out["release_vs_throw"] = f["release_throw_rate"] / f["throw_rate"]
    out["residual_vs_env"] = f["env_step_us"] / f["residual_swing_step_us"]
    return out


#: (figure, what it is, goal, whether higher is better)
TARGETS: list[tuple[str, str, float, bool]] = [
    ("throw_vs_physics", "whole baseline throws/s / the same throws as raw physics", 0.8, True),
    ("plan_share", "the plan's share of a throw's time", 0.10, False),
    ("overhead_vs_reacher", "ThrowArm-v0 step overhead (env - raw, us) / Reacher-v5's", 1.0, False),
    ("env_cost", "ThrowArm-v0 step / raw mj_step(nstep=frame_skip)", 1.5, False),
    ("flight_cost", "the releasing step (flight inside) / its raw physics steps", 1.1, False),
    (
        "release_vs_throw",
        "ThrowArmReleaseResidual-v0 throws/s / baseline whole throws/s",
        0.9,
        True,
    ),
    ("residual_vs_env", "ThrowArmResidual-v0 swing steps/s / ThrowArm-v0's", 0.8, True),
    ("train_speedup", "SAC training env steps/s, 2 workers / 1 worker", 1.7, True),
    (
        "vector_vs_physics",
        "native vector env, whole baseline throws/s (N arms, 1 thread) / the same throws as raw "
        "physics",
        0.9,
        True,
    ),
    ("vector_threads", "native vector env throws/s, 2 threads / 1 thread", 1.8, True),
    (
        "release_vector_vs_workers",
        "release residual throws/s, native vector env / 2 SubprocVecEnv workers",
        3.0,
        True,
    ),
    (
        "train_vector_vs_workers",
        "SAC training env steps/s, native vector env / 2 SubprocVecEnv workers",
        2.0,
        True,
    ),
]


def run(config: BenchConfig) -> tuple[dict[str, list[float]], float]:
    """Every measurement once per round, shuffled; returns figure -> values over rounds.

    Raises:
        ConfigError: for a bad count or preset, or an ``out`` that cannot be written, before
            anything runs.
    """
    c = dataclasses.replace(config, **_QUICK) if config.quick else config
    with settings_check():
        for name in (
            "rounds",
            "throws",
            "env_steps",
            "reacher_steps",
            "pool_throws",
            "train_steps",
        ):
            validation.integer(name, getattr(c, name), minimum=1)
        validation.choice("preset", c.preset, ("nominal", "realistic", "hard"))
    if c.out is not None:
        check_writable(c.out)  # minutes of measuring must not end in a refused write
    values: dict[str, list[float]] = {}
    t0 = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        fx = _fixtures(c, Path(tmp))
        try:
            for fn in MEASUREMENTS.values():  # warm-up round, not reported
                fn(fx, dataclasses.replace(c, **_QUICK), c.rounds)
            order = list(MEASUREMENTS)
            for r in range(c.rounds):
                random.Random(c.seed + r).shuffle(order)
                figures: Figures = {}
                for name in order:
                    figures.update(MEASUREMENTS[name](fx, c, r))
                for key, value in derived(figures).items():
                    values.setdefault(key, []).append(value)
        finally:
            for pool in fx.pools.values():
                pool.terminate()
            close_quietly(fx.release_workers)
            for vec in (*fx.vectors.values(), fx.release_vector):
                vec.close()
    for key, value in vector_memory(c.memory_envs, c.preset).items():
        values[key] = [value]  # once: memory does not vary from round to round
    return values, time.time() - t0


#: The integrator study's report (``scripts/integrator_study.py``), whose decision the
#: benchmark report carries.
INTEGRATOR_REPORT = Path("docs/results/integrators.md")


def integrator_section(path: Path = INTEGRATOR_REPORT) -> list[str]:
    """The integrator study's provenance line and its "Decision" section, as the report at
    ``path`` (relative to the repository) has them: the integrator the physics runs with is
    part of what the speed figures mean. Empty if there is no report."""
    from agents.reporting import ROOT

    full = path if path.is_absolute() else ROOT / path
    if not full.is_file():
        return []
    lines = full.read_text().splitlines()
    made = next((line for line in lines if line.startswith("Made by")), "")
    start = lines.index("## Decision") + 1 if "## Decision" in lines else len(lines)
    end = next((k for k in range(start, len(lines)) if lines[k].startswith("## ")), len(lines))
    provenance = (made[0].lower() + made[1:]).rstrip(".") if made else "no provenance line"
    return [
        "## The integrator",
        "",
        f"From [{path.name}]({path.name}) ({provenance}):",
        *lines[start:end],
    ]


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "n/a"
    a = abs(v)
    return (
        f"{v:,.0f}" if a >= 100 else f"{v:.1f}" if a >= 10 else f"{v:.2f}" if a >= 1 else f"{v:.3f}"
    )


def report(values: dict[str, list[float]], elapsed: float, config: BenchConfig) -> str:
    measured = dataclasses.replace(config, **_QUICK) if config.quick else config  # the counts

    def med(key: str) -> float:
        return statistics.median(values[key])

    def cell(key: str) -> str:
        v = values[key]
        return f"{_fmt(statistics.median(v))} [{_fmt(min(v))}, {_fmt(max(v))}]"

    rows = []
    for key, what, goal, higher in TARGETS:
        value = med(key)
        met = value >= goal if higher else value <= goal
        rows.append(
            [
                what,
                cell(key),
                f"{'>=' if higher else '<='} {goal:g}",
                "met" if met else "**not met**",
            ]
        )
    # Where a throw's time goes, against its physics (medians; absolute times vary by day).
    throw, physics = med("throw_ms"), med("physics_throw_ms")
    swing_python = med("swing_steps") * (med("swing_step_us") - med("raw_step_us")) * 1e-3
    release_python = med("release_step_ms") - med("raw_release_ms")
    budget = [
        [
            "the physics (raw `mj_step`, the same throws)",
            f"{physics:.1f}",
            f"{physics / throw:.0%}",
        ],
        ["the plan", f"{med('plan_ms'):.2f}", f"{med('plan_ms') / throw:.0%}"],
        ["reset", f"{med('reset_ms'):.2f}", f"{med('reset_ms') / throw:.0%}"],
        [
            f"Python in the swing: {med('swing_steps'):.0f} steps x ({med('policy_us'):.0f} us policy "
            f"+ {med('env_overhead_us'):.0f} us env)",
            f"{swing_python:.1f}",
            f"{swing_python / throw:.0%}",
        ],
        [
            "Python in the releasing step and its flight",
            f"{release_python:.2f}",
            f"{release_python / throw:.0%}",
        ],
        ["whole throw", f"{throw:.1f}", "100%"],
    ]
    parts = [
        ("ThrowArm-v0 step (us)", "env_step_us"),
        ("  raw mj_step(nstep=frame_skip) on its model (us)", "raw_step_us"),
        ("  overhead (us)", "env_overhead_us"),
        ("Reacher-v5 step (us)", "reacher_step_us"),
        ("  raw (us)", "reacher_raw_us"),
        ("  overhead (us)", "reacher_overhead_us"),
        ("AnalyticThrowPolicy call (us)", "policy_us"),
        ("ThrowArmResidual-v0 swing step (us)", "residual_swing_step_us"),
        ("releasing step with its flight (ms)", "release_step_ms"),
        ("  the same as raw physics (ms)", "raw_release_ms"),
        ("baseline throws/s, 2 processes / 1", "pool_speedup"),
        ("time per throw, recorded / not", "recording_cost"),
        ("SAC training env steps/s, 1 worker", "train1_rate"),
        ("SAC training env steps/s, 2 workers", "train2_rate"),
        ("  share of wall time in gradient updates, 1 worker", "train1_update_share"),
        ("  share of wall time in gradient updates, 2 workers", "train2_update_share"),
        (
            f"native vector env ({measured.vector_envs} arms), baseline throws/s, 1 thread",
            "vector1_rate",
        ),
        ("  the same throws as raw physics, throws/s", "vector_physics_rate"),
        (
            "  the same throws as raw physics of the arms stepped together (each its own data), "
            "throws/s",
            "vector_physics_together_rate",
        ),
        ("    / one throw at a time (the cache's share of the limit)", "physics_together_vs_alone"),
        ("  throws/s / raw physics of the arms stepped together", "vector_vs_physics_together"),
        ("  the plans' share of its time (made one arm at a time)", "vector1_plan_share"),
        ("  throws/s / raw physics, the plans' time left out", "vector_vs_physics_unplanned"),
        ("  2 threads, throws/s", "vector2_rate"),
        (
            f"release residual, native vector env ({measured.residual_vector_envs} arms, 2 threads), "
            "throws/s",
            "release_vector_rate",
        ),
        ("  2 SubprocVecEnv workers, throws/s", "release_workers_rate"),
        ("SAC training env steps/s, native vector env", "train_vector_rate"),
        ("  2 SubprocVecEnv workers", "train_workers_rate"),
        (f"memory of a process with {measured.memory_envs} arms (MB)", "memory_mb"),
        ("  before the vector env was made (MB)", "memory_before_mb"),
        ("  per arm (MB)", "memory_per_arm_mb"),
    ]
    provenance = Provenance.now()
    rounds = len(next(iter(values.values())))
    lines = [
        "# ThrowArm speed benchmark",
        "",
        provenance.block(),
        f"{rounds} rounds in {elapsed:.0f} s; median [min, max] over rounds; ratios are taken within "
        f"a round, so they hold however fast the machine is that day. Preset `{config.preset}`."
        + (" **--quick: a smoke test, not a result.**" if config.quick else ""),
        "",
        "## Goals",
        "",
        markdown_table(["ratio", "measured", "goal", ""], rows),
        "",
        "## Where a throw's time goes (ms per throw, medians)",
        "",
        markdown_table(["part", "ms", "share"], budget),
        "",
        "## The figures behind the ratios",
        "",
        markdown_table(
            ["figure", "median [min, max]"], [[label, cell(key)] for label, key in parts]
        ),
        "",
        *integrator_section(),
    ]
    return "\n".join(lines)
