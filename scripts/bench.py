"""Speed benchmark of ThrowArm, every figure from one interleaved run on one machine.

    python scripts/bench.py                                 # 7 rounds, a few minutes on 2 cores
    python scripts/bench.py --quick --out /tmp/bench.md     # 2 tiny rounds: a smoke test only

What is measured (steps/s are control steps unless said otherwise):

1. raw ``mujoco.mj_step(nstep=frame_skip)`` on ThrowArm's own MJCF, random ctrl;
2. a ``ThrowArm-v0`` step, random torques, release kept negative (the swing only);
3. the closed loop: ``AnalyticThrowPolicy`` + env step, real throws: swing steps/s and throws/s;
4. ``ThrowArmResidual-v0`` steps/s and ``ThrowArmReleaseResidual-v0`` throws/s;
5. Gymnasium's ``Reacher-v5`` step and raw ``mj_step(nstep=frame_skip)`` on its model;
6. the analytic model and the controllers, microseconds per call (``timeit``);
7. baseline throws/s with 1 and 2 worker processes;
8. the closed loop with and without ``throw_env.recording.RerunRecorder``.

Each round runs every measurement once, in a shuffled order; the report gives the median over
rounds with the min and max, and ratios are taken within a round before the median. The report
(``docs/results/bench.md`` by default) starts with the command that made it. Run the full
benchmark on an otherwise idle machine: anything else on the CPU lowers every figure, the
2-process ratio most.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import importlib.metadata
import math
import multiprocessing
import os
import platform
import random
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import throw_env
from baselines import dynamics
from baselines.controllers import CartesianFeedbackLinearization, JointFeedbackLinearization
from baselines.planning import nominal_params_with_ball
from baselines.policy import AnalyticThrowPolicy
from throw_env.servo import clip_torque

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "docs" / "results" / "bench.md"
_ENV_ID = "throw_env:ThrowArm-v0"  # the module prefix lets spawned workers register it
_RAW_EPISODE_STEPS = 200  # control steps between keyframe resets: ThrowArm's 0.8 s swing limit
_SEED_STRIDE = 100_000  # seed offset between pool workers, so every throw has its own seed
#: Force evaluations per physics step of each MuJoCo integrator.
_STAGES = {"mjINT_EULER": 1, "mjINT_RK4": 4, "mjINT_IMPLICIT": 1, "mjINT_IMPLICITFAST": 1}


# --- Settings ----------------------------------------------------------------------------------


def _setting(default: Any, help: str) -> Any:
    return dataclasses.field(default=default, metadata={"help": help})


@dataclasses.dataclass
class Settings:
    """Every knob of the benchmark; each field is a command-line option."""

    rounds: int = _setting(7, "rounds; each runs every measurement once (>= 5 for a result)")
    raw_steps: int = _setting(6000, "control steps per round of raw mj_step on ThrowArm's model")
    env_steps: int = _setting(6000, "ThrowArm-v0 steps per round (random torques, no release)")
    throws: int = _setting(30, "closed-loop throws per round (also the recorded ones)")
    residual_steps: int = _setting(4000, "ThrowArmResidual-v0 steps per round")
    release_throws: int = _setting(30, "ThrowArmReleaseResidual-v0 throws per round")
    reacher_steps: int = _setting(20000, "Reacher-v5 steps per round, and as many raw steps")
    timeit_number: int = _setting(20000, "calls per round of each analytic-model function")
    pool_throws: int = _setting(40, "throws per worker process per round")
    preset: str = _setting("nominal", "ThrowArm perturbation preset")
    controller: str = _setting("joint", "baseline controller, 'joint' or 'cartesian'")
    seed: int = _setting(0, "seed of the first throw and of the random actions")
    out: Path = _setting(DEFAULT_OUT, "markdown report to write")
    quick: bool = _setting(False, "2 rounds of tiny counts: a smoke test, not a result")


#: What ``--quick`` sets (a smoke test: checks that everything runs, measures nothing).
QUICK = {
    "rounds": 2,
    "raw_steps": 300,
    "env_steps": 300,
    "throws": 2,
    "residual_steps": 150,
    "release_throws": 2,
    "reacher_steps": 500,
    "timeit_number": 500,
    "pool_throws": 2,
}


def parse_settings(argv: Sequence[str] | None = None) -> Settings:
    """Settings from the command line: one option per field of :class:`Settings`."""
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="Do not run the full benchmark beside other CPU work: the numbers would be wrong.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    for f in dataclasses.fields(Settings):
        flag = "--" + f.name.replace("_", "-")
        if f.type == "bool":
            parser.add_argument(flag, action="store_true", help=f.metadata["help"])
        else:
            kind = {"int": int, "str": str, "Path": Path}[f.type]
            parser.add_argument(flag, type=kind, default=f.default, help=f.metadata["help"])
    args = parser.parse_args(argv)
    settings = Settings(**vars(args))
    if settings.quick:
        settings = dataclasses.replace(settings, **QUICK)
    if settings.preset not in throw_env.PRESETS:
        parser.error(f"--preset {settings.preset}: must be one of {sorted(throw_env.PRESETS)}")
    if settings.controller not in ("joint", "cartesian"):
        parser.error(f"--controller {settings.controller}: must be 'joint' or 'cartesian'")
    small = [f.name for f in dataclasses.fields(Settings) if f.type == "int" and f.name != "seed"]
    for name in small:
        if getattr(settings, name) < 1:
            parser.error(f"--{name.replace('_', '-')} {getattr(settings, name)}: must be >= 1")
    return settings


# --- What is set up once -----------------------------------------------------------------------


@dataclasses.dataclass
class Fixtures:
    """Models, envs, policies and worker pools, built once and reused by every round."""

    throw_model: mujoco.MjModel
    throw_data: mujoco.MjData
    env: gym.Env  # ThrowArm-v0 driven by random actions
    loop_env: gym.Env  # ThrowArm-v0 driven by the baseline
    policy: AnalyticThrowPolicy
    residual_env: gym.Env
    release_env: gym.Env
    reacher_env: gym.Env
    reacher_model: mujoco.MjModel
    reacher_data: mujoco.MjData
    pools: dict[int, Any]  # processes -> multiprocessing Pool
    tmpdir: Path
    recorder: type | None  # RerunRecorder, or None if it cannot be imported
    recorder_note: str


def make_fixtures(s: Settings, tmpdir: Path) -> Fixtures:
    """Build everything that the measurements reuse (untimed)."""
    throw_model = mujoco.MjModel.from_xml_path(str(throw_env.MODEL_PATH))
    env = gym.make(_ENV_ID, preset=s.preset)
    loop_env = gym.make(_ENV_ID, preset=s.preset)
    reacher_env = gym.make("Reacher-v5")
    reacher_model = mujoco.MjModel.from_xml_path(reacher_env.unwrapped.fullpath)
    try:  # the recorder is another engineer's work in progress: skip its row if it is broken
        from throw_env.recording import RerunRecorder

        recorder, note = RerunRecorder, ""
    except Exception as exc:  # any failure to import means "no recording row"
        recorder, note = (
            None,
            f"skipped: `from throw_env.recording import RerunRecorder` failed ({exc!r})",
        )
    ctx = multiprocessing.get_context("spawn")  # clean workers: no inherited Rerun threads
    pools = {
        n: ctx.Pool(n, initializer=_worker_init, initargs=(s.preset, s.controller)) for n in (1, 2)
    }
    return Fixtures(
        throw_model=throw_model,
        throw_data=mujoco.MjData(throw_model),
        env=env,
        loop_env=loop_env,
        policy=AnalyticThrowPolicy(loop_env, controller=s.controller),
        residual_env=gym.make("ThrowArmResidual-v0", preset=s.preset, controller=s.controller),
        release_env=gym.make(
            "ThrowArmReleaseResidual-v0", preset=s.preset, controller=s.controller
        ),
        reacher_env=reacher_env,
        reacher_model=reacher_model,
        reacher_data=mujoco.MjData(reacher_model),
        pools=pools,
        tmpdir=tmpdir,
        recorder=recorder,
        recorder_note=note,
    )


# --- Measurements: each returns named figures for one round ------------------------------------

Figures = dict[str, float]


def _raw_steps(
    model: mujoco.MjModel, data: mujoco.MjData, n: int, nstep: int, episode: int, seed: int
) -> float:
    """Seconds for ``n`` calls of ``mj_step(model, data, nstep)`` with random ctrl inside
    ``actuator_ctrlrange``; every ``episode`` calls the state is reset (untimed) to the
    ``home`` keyframe if the model has one, else to ``qpos0``."""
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
    return elapsed


def _env_steps(env: gym.Env, actions: np.ndarray, seed: int) -> tuple[float, float]:
    """``(seconds in step calls, seconds per reset)`` for ``len(actions)`` steps of ``env``;
    resets (when an episode ends) are timed apart."""
    clock, stepping, resetting, resets, i, n = time.perf_counter, 0.0, 0.0, 0, 0, len(actions)
    step = env.step
    while i < n:
        t0 = clock()
        env.reset(seed=seed + resets)
        t1 = clock()
        while i < n:
            _, _, terminated, truncated, _ = step(actions[i])
            i += 1
            if terminated or truncated:
                break
        stepping += clock() - t1
        resetting += t1 - t0
        resets += 1
    return stepping, resetting / resets


def measure_raw_throwarm(fx: Fixtures, s: Settings, r: int) -> Figures:
    """1. Raw ``mj_step(nstep=frame_skip)`` on ThrowArm's MJCF: control steps/s."""
    nstep = fx.env.unwrapped.frame_skip
    seconds = _raw_steps(
        fx.throw_model, fx.throw_data, s.raw_steps, nstep, _RAW_EPISODE_STEPS, s.seed + r
    )
    return {"raw_rate": s.raw_steps / seconds}


def _random_throwarm_actions(n: int, seed: int) -> np.ndarray:
    """Random torques in [-1, 1] and a release command kept in [-1, -0.01]: never released."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, size=(n, 3)).astype(np.float32)
    actions[:, 2] = rng.uniform(-1.0, -0.01, size=n)
    return actions


def measure_env(fx: Fixtures, s: Settings, r: int) -> Figures:
    """2. ThrowArm-v0 step (as made by ``gym.make``) with random actions, no release."""
    actions = _random_throwarm_actions(s.env_steps, s.seed + r)
    seconds, reset = _env_steps(fx.env, actions, s.seed)
    return {"env_rate": s.env_steps / seconds, "env_reset_ms": reset * 1e3}


def measure_env_unwrapped(fx: Fixtures, s: Settings, r: int) -> Figures:
    """2b. The same on ``env.unwrapped``: what gym.make's wrappers cost."""
    actions = _random_throwarm_actions(s.env_steps, s.seed + r)
    seconds, _ = _env_steps(fx.env.unwrapped, actions, s.seed)
    return {"env_unwrapped_rate": s.env_steps / seconds}


@dataclasses.dataclass
class ThrowTimes:
    """Where the time of closed-loop throws goes, s (sums over the throws)."""

    throws: int = 0
    swing_steps: int = 0  # env.step calls that did not release
    release_steps: int = 0  # env.step calls that released (and flew the ball, inside)
    reset: float = 0.0
    plan: float = 0.0
    policy: float = 0.0  # policy(obs) calls, every step
    swing_env: float = 0.0  # env.step, steps that did not release
    release_env: float = 0.0  # env.step, the releasing step
    flight_sim: float = 0.0  # simulated s of flight inside the releasing steps
    dt: float = float("nan")  # the env's control period, s

    @property
    def total(self) -> float:
        return self.reset + self.plan + self.policy + self.swing_env + self.release_env


def closed_loop_throws(
    env: gym.Env, policy: AnalyticThrowPolicy, seeds: Sequence[int]
) -> ThrowTimes:
    """Run one baseline throw per seed, timing the reset, the plan, the policy and the env
    steps apart; a step whose action releases (``action[2] > 0``) is timed on its own since
    it simulates the whole flight."""
    clock, t = time.perf_counter, ThrowTimes(dt=float(env.unwrapped.dt))
    for seed in seeds:
        t0 = clock()
        obs, _ = env.reset(seed=int(seed))
        t1 = clock()
        policy.start_episode(obs)
        t.reset += t1 - t0
        t.plan += clock() - t1
        done = False
        while not done:
            ta = clock()
            action = policy(obs)
            tb = clock()
            obs, _, terminated, truncated, info = env.step(action)
            tc = clock()
            done = terminated or truncated
            t.policy += tb - ta
            if action[2] > 0.0:
                t.release_env += tc - tb
                t.release_steps += 1
                t.flight_sim += float(info["sim_time"]) - float(info.get("release_time", np.nan))
            else:
                t.swing_env += tc - tb
                t.swing_steps += 1
        t.throws += 1
    return t


def _throw_figures(prefix: str, t: ThrowTimes) -> Figures:
    steps = t.swing_steps + t.release_steps
    return {
        f"{prefix}_throw_rate": t.throws / t.total,
        f"{prefix}_swing_rate": 1.0 / (t.policy / steps + t.swing_env / t.swing_steps),
        f"{prefix}_policy_us": t.policy / steps * 1e6,
        f"{prefix}_swing_env_us": t.swing_env / t.swing_steps * 1e6,
        f"{prefix}_reset_ms": t.reset / t.throws * 1e3,
        f"{prefix}_plan_ms": t.plan / t.throws * 1e3,
        f"{prefix}_swing_ms": (t.policy + t.swing_env) / t.throws * 1e3,
        f"{prefix}_release_ms": t.release_env / t.throws * 1e3,
        f"{prefix}_steps_per_throw": steps / t.throws,
        f"{prefix}_flight_steps": t.flight_sim / max(1, t.release_steps) / t.dt,
        f"{prefix}_total_s": t.total,
    }


def measure_closed_loop(fx: Fixtures, s: Settings, r: int) -> Figures:
    """3. AnalyticThrowPolicy + ThrowArm-v0 step, real throws (same seeds every round)."""
    t = closed_loop_throws(fx.loop_env, fx.policy, range(s.seed, s.seed + s.throws))
    return _throw_figures("loop", t)


def measure_residual(fx: Fixtures, s: Settings, r: int) -> Figures:
    """4a. ThrowArmResidual-v0 step with random residuals; the baseline releases, so each
    episode's last step flies the ball: swing steps are timed apart from it."""
    rng = np.random.default_rng(s.seed + r)
    actions = rng.uniform(-1.0, 1.0, size=(s.residual_steps, 2)).astype(np.float32)
    env, clock = fx.residual_env, time.perf_counter
    swing, swing_n, last, last_n, i, episode = 0.0, 0, 0.0, 0, 0, 0
    while i < len(actions):
        env.reset(seed=s.seed + episode)
        episode += 1
        done = False
        while not done and i < len(actions):
            t0 = clock()
            _, _, terminated, truncated, info = env.step(actions[i])
            dt = clock() - t0
            i += 1
            done = terminated or truncated
            if done and info["released"]:
                last, last_n = last + dt, last_n + 1
            else:
                swing, swing_n = swing + dt, swing_n + 1
    return {
        "residual_swing_rate": swing_n / swing,
        "residual_all_rate": (swing_n + last_n) / (swing + last),
    }


def measure_release_residual(fx: Fixtures, s: Settings, r: int) -> Figures:
    """4b. ThrowArmReleaseResidual-v0: reset + one step (= one whole throw), random residuals."""
    rng = np.random.default_rng(s.seed + r)
    actions = rng.uniform(-1.0, 1.0, size=(s.release_throws, 3)).astype(np.float32)
    env = fx.release_env
    t0 = time.perf_counter()
    for k, action in enumerate(actions):
        env.reset(seed=s.seed + k)
        env.step(action)
    return {"release_rate": len(actions) / (time.perf_counter() - t0)}


def measure_reacher(fx: Fixtures, s: Settings, r: int) -> Figures:
    """5a. Gymnasium Reacher-v5 step with random actions (resets timed apart)."""
    rng = np.random.default_rng(s.seed + r)
    space = fx.reacher_env.action_space
    actions = rng.uniform(space.low, space.high, size=(s.reacher_steps, 2)).astype(np.float32)
    seconds, _ = _env_steps(fx.reacher_env, actions, s.seed)
    return {"reacher_rate": s.reacher_steps / seconds}


def measure_reacher_raw(fx: Fixtures, s: Settings, r: int) -> Figures:
    """5b. Raw ``mj_step(nstep=frame_skip)`` on Reacher-v5's model, reset every episode length."""
    env = fx.reacher_env
    episode = env.spec.max_episode_steps or 50
    nstep = env.unwrapped.frame_skip
    seconds = _raw_steps(
        fx.reacher_model, fx.reacher_data, s.reacher_steps, nstep, episode, s.seed + r
    )
    return {"reacher_raw_rate": s.reacher_steps / seconds}


def _per_call_us(stmt: str, namespace: dict[str, Any], number: int) -> float:
    return timeit.Timer(stmt, globals=namespace).timeit(number) / number * 1e6


def measure_analytic(fx: Fixtures, s: Settings, r: int) -> Figures:
    """6. The analytic model, the controllers and the policy's helpers: us per call."""
    params = nominal_params_with_ball(fx.env)
    plan = fx.policy.plan or fx.policy.start_episode(fx.loop_env.reset(seed=s.seed)[0]).plan
    ns = {
        **vars(dynamics),
        "params": params,
        "q": np.array([-1.2, 1.4]),
        "qd": np.array([2.0, 3.0]),
        "q_d": np.array([-1.19, 1.41]),
        "qd_d": np.array([2.1, 2.9]),
        "qdd_d": np.array([30.0, -20.0]),
        "joint": JointFeedbackLinearization(params),
        "cartesian": CartesianFeedbackLinearization(params),
        "trajectory": plan.trajectory,
        "t_mid": 0.5 * plan.release_time,
        "clip_torque": clip_torque,
        "tau": np.array([5.0, -9.0]),
        "limit": fx.policy.torque_limit,
        "no_load": fx.policy.no_load_speed,
    }
    calls = {
        "mass_matrix": "mass_matrix(params, q)",
        "coriolis_matrix": "coriolis_matrix(params, q, qd)",
        "gravity_vector": "gravity_vector(params, q)",
        "mass_matrix_terms": "mass_matrix_terms(params, 1.4)",
        "bias_terms": "bias_terms(params, -1.2, 1.4, 2.0, 3.0)",
        "gravity_terms": "gravity_terms(params, -1.2, 1.4)",
        "joint_controller": "joint(q, qd, q_d, qd_d, qdd_d)",
        "cartesian_controller": "cartesian(q, qd, q_d, qd_d, qdd_d)",
        "trajectory_evaluate": "trajectory.evaluate(t_mid)",
        "clip_torque": "clip_torque(tau, qd, limit, no_load)",
    }
    return {f"us_{name}": _per_call_us(stmt, ns, s.timeit_number) for name, stmt in calls.items()}


#: What one ThrowArm-v0 step does around ``mj_step``, as statements on its unwrapped env
#: ``base`` (with ``d = base.data``), and how many times per step. Most are private methods:
#: a piece whose statement no longer runs is left out of the report.
ENV_PIECES: dict[str, tuple[str, int]] = {
    "check_action": ("base._check_action(a)", 1),
    "servo_torque": ("base._servo_torque(tau)", 1),
    "instability_check": ("base._was_reset(0.0) or not math.isfinite(float(d.qvel.sum()))", 1),
    "kinematics_compos": ("mujoco.mj_kinematics(m, d); mujoco.mj_comPos(m, d)", 1),
    "get_obs": ("base._get_obs()", 1),
    "get_rew": ("base._get_rew(a, False, False)", 1),
}


def measure_env_internals(fx: Fixtures, s: Settings, r: int) -> Figures:
    """6b. The pieces of a ThrowArm-v0 step around ``mj_step`` (:data:`ENV_PIECES`): us per
    call, timed on the unwrapped env just after a reset."""
    base = fx.env.unwrapped
    base.reset(seed=s.seed)
    ns = {"mujoco": mujoco, "np": np, "math": math, "m": base.model, "d": base.data, "base": base}
    ns |= {"a": np.array([0.1, -0.2, -1.0], dtype=np.float32), "tau": np.array([1.0, -2.0])}
    out: Figures = {}
    for name, (stmt, _) in ENV_PIECES.items():
        try:
            out[f"us_{name}"] = _per_call_us(stmt, ns, s.timeit_number)
        except Exception:  # the env changed: this piece is not measured
            continue
    return out


def _worker_init(preset: str, controller: str) -> None:
    """Pool initializer: one env and one policy per worker process."""
    global _WORKER
    env = gym.make(_ENV_ID, preset=preset)
    _WORKER = (env, AnalyticThrowPolicy(env, controller=controller))


_WORKER: tuple[gym.Env, AnalyticThrowPolicy] | None = None


def _worker_throws(seeds: Sequence[int]) -> tuple[int, float, float]:
    """Run one baseline throw per seed in this worker: ``(throws, wall s, CPU s)`` spent in
    the worker."""
    env, policy = _WORKER
    cpu = time.process_time()
    t = closed_loop_throws(env, policy, seeds)
    return t.throws, t.total, time.process_time() - cpu


def _pool_seeds(s: Settings, worker: int) -> list[int]:
    start = s.seed + _SEED_STRIDE * (worker + 1)
    return list(range(start, start + s.pool_throws))


def measure_pool(fx: Fixtures, s: Settings, r: int) -> Figures:
    """7. Baseline throws/s with 1 and 2 processes (warm pools: start-up not counted), run
    back to back in an order that alternates between rounds."""
    out: Figures = {"pool_cpu_s": 0.0}
    for n in (1, 2) if r % 2 == 0 else (2, 1):
        tasks = [_pool_seeds(s, k) for k in range(n)]
        t0 = time.perf_counter()
        results = fx.pools[n].map(_worker_throws, tasks, chunksize=1)
        wall = time.perf_counter() - t0
        out[f"pool{n}_rate"] = sum(k for k, _, _ in results) / wall
        out[f"pool{n}_worker_rate"] = statistics.fmean(k / sec for k, sec, _ in results)
        out[f"pool{n}_dispatch_ms"] = (wall - max(sec for _, sec, _ in results)) * 1e3
        out["pool_cpu_s"] += sum(cpu for _, _, cpu in results)
    return out


def measure_recording(fx: Fixtures, s: Settings, r: int) -> Figures:
    """8. The closed loop of 3 (same seeds) inside a RerunRecorder writing a temp .rrd, timed
    up to and including ``close()`` (the final flush); building the recorder is not timed."""
    if fx.recorder is None:
        return {}
    env = gym.make(_ENV_ID, preset=s.preset)
    policy = AnalyticThrowPolicy(env, controller=s.controller)
    closed_loop_throws(env, policy, [s.seed + _SEED_STRIDE * 9])  # warm, like the env of 3
    path = fx.tmpdir / f"round{r}.rrd"
    try:  # work in progress elsewhere: a failing recorder drops this row, not the benchmark
        recorder = fx.recorder(env, path, reference_fn=policy.reference)
        t = closed_loop_throws(recorder, policy, range(s.seed, s.seed + s.throws))
        t0 = time.perf_counter()
        recorder.close()
        close = time.perf_counter() - t0
    except Exception as exc:
        fx.recorder, fx.recorder_note = None, f"skipped: RerunRecorder failed ({exc!r})"
        env.close()
        return {}
    size = path.stat().st_size
    path.unlink()
    out = _throw_figures("rec", t)
    out["rec_total_s"] += close
    out["rec_throw_rate"] = t.throws / out["rec_total_s"]
    out["rec_close_ms"] = close * 1e3
    out["rec_kb_per_throw"] = size / t.throws / 1e3
    return out


Measurement = Callable[[Fixtures, Settings, int], Figures]
MEASUREMENTS: dict[str, Measurement] = {
    "raw ThrowArm": measure_raw_throwarm,
    "ThrowArm-v0": measure_env,
    "ThrowArm-v0 unwrapped": measure_env_unwrapped,
    "closed loop": measure_closed_loop,
    "ThrowArmResidual-v0": measure_residual,
    "ThrowArmReleaseResidual-v0": measure_release_residual,
    "Reacher-v5": measure_reacher,
    "raw Reacher": measure_reacher_raw,
    "analytic model": measure_analytic,
    "env internals": measure_env_internals,
    "processes": measure_pool,
    "recording": measure_recording,
}


def _cpu_busy_seconds() -> float:
    """CPU-seconds the whole machine has been busy since boot (all CPUs), from /proc/stat."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
        user, nice, system, _idle, _iowait, irq, softirq, steal = map(int, fields[:8])
    except (OSError, ValueError):
        return float("nan")
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


@dataclasses.dataclass
class Contention:
    """How much of the machine other processes used while the rounds ran."""

    wall: float  # s of the rounds
    others_cpu: float  # CPU-s used by processes other than this benchmark and its workers
    cpus: int  # logical CPUs of the machine
    load_start: float  # 1-minute load average before the run
    load_end: float

    @property
    def others(self) -> float:
        """Average number of CPUs kept busy by other processes."""
        return self.others_cpu / self.wall

    def sentence(self) -> str:
        return (
            f"While the rounds ran ({self.wall:.0f} s), processes other than this benchmark used "
            f"{self.others_cpu:.0f} CPU-s, i.e. {self.others:.2f} of the {self.cpus} CPUs on "
            f"average (from /proc/stat minus this benchmark's own CPU time). 1-minute load "
            f"average: {self.load_start:.2f} before the run, {self.load_end:.2f} after it "
            "(the latter includes the benchmark)."
        )


def ratios(f: Figures) -> Figures:
    """Ratios of one round's figures (so that drift between rounds cancels)."""
    out = {
        "env_cost": f["raw_rate"] / f["env_rate"],
        "reacher_cost": f["reacher_raw_rate"] / f["reacher_rate"],
        "loop_vs_env": f["loop_swing_rate"] / f["env_rate"],
        "residual_vs_env": f["residual_swing_rate"] / f["env_rate"],
        "pool_speedup": f["pool2_rate"] / f["pool1_rate"],
        "pool_worker_speed": f["pool2_worker_rate"] / f["pool1_worker_rate"],
        "raw_vs_reacher_raw": f["reacher_raw_rate"] / f["raw_rate"],
    }
    if "rec_total_s" in f:
        out["rec_cost"] = f["rec_total_s"] / f["loop_total_s"]
    return out


# --- The report ----------------------------------------------------------------------------------


@dataclasses.dataclass
class Stats:
    """Median, min and max over rounds of every figure."""

    values: dict[str, list[float]]

    def med(self, key: str) -> float:
        return statistics.median(self.values[key]) if key in self.values else float("nan")

    def spread(self, key: str) -> str:
        v = self.values.get(key)
        if not v:
            return "-"
        return f"{_fmt(statistics.median(v))} [{_fmt(min(v))}, {_fmt(max(v))}]"

    def has(self, key: str) -> bool:
        return bool(self.values.get(key))


def _fmt(v: float) -> str:
    if not np.isfinite(v):
        return "n/a"
    a = abs(v)
    return (
        f"{v:,.0f}" if a >= 100 else f"{v:.1f}" if a >= 10 else f"{v:.2f}" if a >= 1 else f"{v:.3f}"
    )


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def machine() -> dict[str, str]:
    """What the numbers were measured on."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()

    def version(dist: str) -> str:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return "not installed"

    try:
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain"], capture_output=True, text=True
        ).stdout.strip()
        commit += " (with uncommitted changes)" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {
        "CPU": cpu,
        "cores": f"{os.cpu_count()} logical, {usable} usable by this process",
        "OS": platform.platform(),
        "Python": platform.python_version(),
        "mujoco": version("mujoco"),
        "gymnasium": version("gymnasium"),
        "stable-baselines3": version("stable-baselines3"),
        "numpy": version("numpy"),
        "rerun-sdk": version("rerun-sdk"),
        "git": commit,
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
    }


def integration(model: mujoco.MjModel, frame_skip: int) -> tuple[str, int]:
    """The model's integrator (``"RK4"``, ...) and its force evaluations per control step."""
    integrator = mujoco.mjtIntegrator(model.opt.integrator).name
    return integrator.removeprefix("mjINT_"), frame_skip * _STAGES.get(integrator, 1)


def _constraint_rows(model: mujoco.MjModel) -> int:
    """Constraint rows (``nefc``) of the model at its initial state."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return int(data.nefc)


def physics_row(name: str, model: mujoco.MjModel, frame_skip: int, rate: float) -> list[str]:
    """Integrator facts of a model and what its raw control step costs per force evaluation."""
    integrator, evaluations = integration(model, frame_skip)
    per_step_us = 1e6 / rate
    return [
        name,
        integrator,
        f"{model.opt.timestep * 1e3:g}",
        str(frame_skip),
        str(evaluations),
        f"{model.nv} / {model.neq} / {_constraint_rows(model)}",
        _fmt(per_step_us),
        _fmt(per_step_us / evaluations),
    ]


def physics_note(fx: Fixtures) -> str:
    """What the physics table says, in words, from the compiled models."""
    (ta, tn), (ra, rn) = (
        integration(fx.throw_model, fx.env.unwrapped.frame_skip),
        integration(fx.reacher_model, fx.reacher_env.unwrapped.frame_skip),
    )
    same = f"Both models integrate with {ta}" if ta == ra else f"ThrowArm uses {ta}, Reacher {ra}"
    return (
        f"{same} (read from the compiled models; RK4 evaluates the forces, and solves the "
        "constraints, 4 times per physics step, Euler once). A control step is therefore "
        f"{tn} force evaluations for ThrowArm against {rn} for Reacher-v5, and each of "
        f"ThrowArm's also solves {_constraint_rows(fx.throw_model)} constraint rows (at rest: "
        "the weld that holds the free ball body in the hand). A dearer raw step makes the same Python overhead a smaller fraction "
        "of an env step."
    )


def explain_targets(
    st: Stats, s: Settings, fx: Fixtures, contention: Contention
) -> list[list[str]]:
    """The Targets table: threshold, measurement, met or not, and what it costs and why."""
    rows = []
    (ta, tn), (ra, rn) = (
        integration(fx.throw_model, fx.env.unwrapped.frame_skip),
        integration(fx.reacher_model, fx.reacher_env.unwrapped.frame_skip),
    )

    # 1. env step vs raw step
    raw_us, env_us = 1e6 / st.med("raw_rate"), 1e6 / st.med("env_rate")
    unwrapped_us = 1e6 / st.med("env_unwrapped_rate")
    over = env_us - raw_us
    labels = {
        "check_action": "action check (`_check_action`: asarray, isfinite, clip)",
        "servo_torque": "servo model (`_servo_torque`: delay queue, `clip_torque`)",
        "instability_check": "instability check (MuJoCo reset? finite qvel?)",
        "kinematics_compos": "`mj_kinematics` + `mj_comPos` after `mj_step`",
        "get_obs": "observation (`_get_obs`: Jacobian, concatenate, clip, copies)",
        "get_rew": "reward and its info dict (`_get_rew`)",
    }
    parts = {"gym.make wrappers (OrderEnforcing, PassiveEnvChecker)": env_us - unwrapped_us}
    for name, (_, per_step) in ENV_PIECES.items():
        if st.has(f"us_{name}"):
            parts[labels.get(name, name)] = per_step * st.med(f"us_{name}")
    parts["the rest of `step` (branches, indexing, timing noise)"] = over - sum(parts.values())
    met = st.med("env_cost") <= 1.5
    r_raw, r_env = 1e6 / st.med("reacher_raw_rate"), 1e6 / st.med("reacher_rate")
    why = (
        f"{over:.0f} us of Python per step: "
        + "; ".join(f"{k} {v:.1f} us" for k, v in parts.items() if np.isfinite(v))
        + f". For scale, Reacher-v5 adds {r_env - r_raw:.0f} us to a {r_raw:.0f} us raw step."
    )
    rows.append(
        [
            "ThrowArm-v0 step <= 1.5x raw `mj_step(nstep=frame_skip)`",
            f"{st.spread('env_cost')}x (Reacher-v5: {st.spread('reacher_cost')}x)",
            "met" if met else "**not met**",
            f"{env_us:.0f} us per step vs {raw_us:.0f} us raw (+{over:.0f} us); the raw step "
            f"is {tn} {ta} force evaluations (Reacher-v5's: {rn} {ra})",
            "-" if met else why,
        ]
    )

    # 2. closed loop vs env alone
    policy_us = st.med("loop_policy_us")
    parts = {
        f"{s.controller} controller": st.med(f"us_{s.controller}_controller"),
        "2 trajectory evaluations": 2 * st.med("us_trajectory_evaluate"),
        "torque clip": st.med("us_clip_torque"),
    }
    parts["`predict`'s array handling and the rest"] = policy_us - sum(parts.values())
    met = st.med("loop_vs_env") >= 0.5
    why = (
        f"the policy adds {policy_us:.0f} us per step to the {st.med('loop_swing_env_us'):.0f} us "
        "env step: " + "; ".join(f"{k} {v:.1f} us" for k, v in parts.items())
    )
    rows.append(
        [
            "closed-loop swing steps/s >= 0.5x env-alone steps/s",
            f"{st.spread('loop_vs_env')}x",
            "met" if met else "**not met**",
            f"{1e6 / st.med('loop_swing_rate'):.0f} us per swing step "
            f"(policy {policy_us:.0f} us + env {st.med('loop_swing_env_us'):.0f} us) "
            f"vs {env_us:.0f} us env alone",
            "-" if met else why,
        ]
    )

    # 3. two processes
    speedup, worker = st.med("pool_speedup"), st.med("pool_worker_speed")
    met = speedup >= 1.7
    busy = contention.others
    if worker < 0.9 and busy > 0.2:
        cause = (
            f"each worker ran at {worker:.0%} of its 1-process speed beside the other: 2 workers "
            f"plus {busy:.2f} CPUs' worth of other processes on {contention.cpus} CPUs, so the "
            "workers had to share them"
        )
    elif worker < 0.9:
        cause = (
            f"each worker ran at {worker:.0%} of its 1-process speed beside the other on an "
            f"otherwise idle machine (others: {busy:.2f} CPUs): shared caches, memory bandwidth, "
            "clock boost or SMT siblings"
        )
    else:
        cause = (
            f"the workers kept {worker:.0%} of their speed; the loss is dispatch "
            f"({st.med('pool2_dispatch_ms'):.0f} ms per map) against "
            f"{s.pool_throws} throws per worker"
        )
    rows.append(
        [
            "2 processes >= 1.7x the throws/s of 1",
            f"{st.spread('pool_speedup')}x",
            "met" if met else "**not met**",
            f"{st.med('pool2_rate'):.1f} vs {st.med('pool1_rate'):.1f} throws/s",
            "-" if met else cause,
        ]
    )

    # 4. recording
    if st.has("rec_cost"):
        steps = st.med("loop_steps_per_throw")
        extra_ms = 1e3 / st.med("rec_throw_rate") - 1e3 / st.med("loop_throw_rate")
        met = st.med("rec_cost") <= 2.0
        why = (
            "per throw the recorder adds "
            f"{st.med('rec_reset_ms') - st.med('loop_reset_ms'):.1f} ms to the reset (Rerun log "
            f"calls), {st.med('rec_swing_env_us') - st.med('loop_swing_env_us'):.0f} us to each "
            "swing step (buffering state, reference and torque), "
            f"{st.med('rec_release_ms') - st.med('loop_release_ms'):.1f} ms to the releasing step "
            "(drawn flight, `send_columns`, flush) and "
            f"{st.med('rec_close_ms') / s.throws:.1f} ms of `close()`"
        )
        rows.append(
            [
                "recording costs <= 2x the closed loop",
                f"{st.spread('rec_cost')}x",
                "met" if met else "**not met**",
                f"+{extra_ms:.1f} ms per throw ({extra_ms * 1e3 / steps:.0f} us per env step), "
                f"{st.med('rec_kb_per_throw'):.0f} kB per throw",
                "-" if met else why,
            ]
        )
    return rows


def report(
    st: Stats, s: Settings, fx: Fixtures, info: dict[str, str], command: str, c: Contention
) -> str:
    """The markdown report."""
    n_rounds = len(next(iter(st.values.values())))
    frame_skip = fx.env.unwrapped.frame_skip
    reacher_skip = fx.reacher_env.unwrapped.frame_skip
    med = f"median [min, max] of {n_rounds} rounds"
    out = [
        "# ThrowArm speed benchmark",
        "",
        f"Made by `{command}`.",
        "",
    ]
    if s.quick:
        out += [
            "> **Quick run (`--quick`): a smoke test with tiny counts and 2 rounds. These numbers "
            "check that the script runs; they are not results.**",
            "",
        ]
    if not s.quick and s.rounds < 5:
        out += [f"> **Only {s.rounds} rounds: fewer than 5, not a result.**", ""]
    if c.others > 0.1:
        out += [
            f"> **Other processes kept {c.others:.2f} of the {c.cpus} CPUs busy on average "
            "during the run: every figure is lower than on an idle machine, the 2-process one "
            "most.**",
            "",
        ]
    out += [
        "Every figure comes from the same run: each round ran every measurement once in a "
        "shuffled order; tables give the " + med + ". Ratios are taken within each round, then "
        "the median. A *control step* is one env step: "
        f"{frame_skip} x {fx.throw_model.opt.timestep * 1e3:g} ms of physics for ThrowArm, "
        f"{reacher_skip} x {fx.reacher_model.opt.timestep * 1e3:g} ms for Reacher-v5. "
        f"Preset `{s.preset}`, controller `{s.controller}`.",
        "",
        "## Machine",
        "",
        _table(["", ""], [[k, v] for k, v in info.items()]),
        "",
        c.sentence(),
        "",
        "## Throughput",
        "",
    ]
    rows = [
        (
            "raw_rate",
            "1",
            "raw `mj_step(nstep=frame_skip)`, ThrowArm MJCF",
            "control steps/s; random ctrl in ctrlrange; keyframe reset every "
            f"{_RAW_EPISODE_STEPS} steps, untimed",
        ),
        (
            "env_rate",
            "2",
            "`ThrowArm-v0` step (gym.make)",
            "control steps/s; random torques, release < 0 (swing only); resets untimed",
        ),
        (
            "env_unwrapped_rate",
            "2b",
            "`ThrowArm-v0` step, `env.unwrapped`",
            "as 2, without gym.make's wrappers",
        ),
        (
            "loop_swing_rate",
            "3",
            "closed loop: `AnalyticThrowPolicy` + env step",
            "swing control steps/s: policy call + env.step; the releasing step (which flies "
            "the ball) and reset/plan excluded",
        ),
        (
            "loop_throw_rate",
            "3",
            "closed loop, whole throws",
            "throws/s: reset + plan + swing + releasing step with the flight",
        ),
        (
            "residual_swing_rate",
            "4",
            "`ThrowArmResidual-v0` step",
            "control steps/s, swing steps (base policy inside); the flight step excluded",
        ),
        (
            "residual_all_rate",
            "4",
            "`ThrowArmResidual-v0` step, all",
            "env.step calls/s including each episode's flight step; resets untimed",
        ),
        ("release_rate", "4", "`ThrowArmReleaseResidual-v0`", "throws/s: reset + 1 step"),
        (
            "reacher_rate",
            "5",
            "`Reacher-v5` step (gym.make)",
            "control steps/s; random actions; resets untimed",
        ),
        (
            "reacher_raw_rate",
            "5",
            "raw `mj_step(nstep=frame_skip)`, Reacher MJCF",
            "control steps/s; random ctrl; reset every 50 steps, untimed",
        ),
        ("pool1_rate", "7", "baseline throws, 1 process", "throws/s, wall time of the pool map"),
        (
            "pool2_rate",
            "7",
            "baseline throws, 2 processes",
            f"throws/s, wall time, 2 x {s.pool_throws} throws",
        ),
        (
            "rec_throw_rate",
            "8",
            "closed loop + `RerunRecorder`",
            "throws/s as in 3, same seeds, including `close()`",
        ),
    ]
    table = [[n, what, counted, st.spread(key)] for key, n, what, counted in rows if st.has(key)]
    out += [_table(["#", "measurement", "what is counted", med], table), ""]
    if fx.recorder_note:
        out += [f"Row 8 (recording): {fx.recorder_note}", ""]

    out += ["## Ratios", ""]
    ratio_rows = [
        ("env_cost", "ThrowArm-v0 step cost / raw step cost (1 / 2)"),
        ("reacher_cost", "Reacher-v5 step cost / its raw step cost"),
        ("loop_vs_env", "closed-loop swing steps/s / env-alone steps/s (3 / 2)"),
        ("residual_vs_env", "ThrowArmResidual-v0 swing steps/s / env-alone steps/s"),
        ("pool_speedup", "throws/s, 2 processes / 1 process"),
        ("pool_worker_speed", "one worker's throws/s beside another / alone"),
        ("rec_cost", "time per throw with recorder / without (8 / 3)"),
        ("raw_vs_reacher_raw", "raw ThrowArm control step cost / raw Reacher control step cost"),
    ]
    table = [[label, st.spread(key)] for key, label in ratio_rows if st.has(key)]
    out += [_table(["ratio", med], table), ""]

    out += ["## Targets", "", "Judged on the median.", ""]
    out += [
        _table(
            ["target", "measured", "status", "what it costs", "why (when not met)"],
            explain_targets(st, s, fx, c),
        ),
        "",
    ]
    out += [
        "## Physics per control step",
        "",
        _table(
            [
                "model",
                "integrator",
                "timestep (ms)",
                "frame_skip",
                "force evaluations",
                "nv / neq / constraint rows",
                "raw us per control step",
                "us per force evaluation",
            ],
            [
                physics_row("ThrowArm", fx.throw_model, frame_skip, st.med("raw_rate")),
                physics_row(
                    "Reacher-v5", fx.reacher_model, reacher_skip, st.med("reacher_raw_rate")
                ),
            ],
        ),
        "",
        physics_note(fx),
        "",
    ]
    out += [
        "## Where a closed-loop throw's time goes",
        "",
        _table(
            ["part", "without recorder", "with recorder"],
            [
                [label, st.spread(f"loop_{key}"), st.spread(f"rec_{key}")]
                for key, label in (
                    ("reset_ms", "reset, ms"),
                    ("plan_ms", "plan (`start_episode`), ms"),
                    ("swing_ms", "swing: policy + env steps, ms"),
                    ("release_ms", "releasing step, flight inside, ms"),
                    ("policy_us", "policy call, us per step"),
                    ("swing_env_us", "env.step, us per swing step"),
                    ("steps_per_throw", "env.step calls per throw"),
                    ("flight_steps", "control steps of flight simulated in the releasing step"),
                )
            ],
        ),
        "",
        f"ThrowArm-v0 reset (random-action run, 2): {st.spread('env_reset_ms')} ms.",
        "",
        "## Analytic model and env internals, us per call",
        "",
    ]
    calls = [
        ("us_mass_matrix", "`dynamics.mass_matrix(params, q)` (NumPy)"),
        ("us_coriolis_matrix", "`dynamics.coriolis_matrix(params, q, qd)` (NumPy)"),
        ("us_gravity_vector", "`dynamics.gravity_vector(params, q)` (NumPy)"),
        ("us_mass_matrix_terms", "`dynamics.mass_matrix_terms(params, q2)` (floats)"),
        ("us_bias_terms", "`dynamics.bias_terms(params, q1, q2, qd1, qd2)` (floats)"),
        ("us_gravity_terms", "`dynamics.gravity_terms(params, q1, q2)` (floats)"),
        ("us_joint_controller", "`JointFeedbackLinearization(...)(q, qd, q_d, qd_d, qdd_d)`"),
        ("us_cartesian_controller", "`CartesianFeedbackLinearization(...)(...)`"),
        ("us_trajectory_evaluate", "`PiecewiseQuintic.evaluate(t)` (policy, twice a step)"),
        ("us_clip_torque", "`servo.clip_torque` (env and policy, once a step each)"),
    ]
    calls += [
        (f"us_{name}", f"env step piece: `{stmt}` ({n} per step)")
        for name, (stmt, n) in ENV_PIECES.items()
    ]
    table = [[label, st.spread(key)] for key, label in calls if st.has(key)]
    out += [_table(["call", f"us, {med}"], table), ""]
    out += [
        f"`timeit`, {s.timeit_number} calls per round each, with NumPy `(2,)` arrays for the "
        "array functions and controllers and plain floats for the `*_terms` fast paths.",
        "",
    ]
    return "\n".join(out)


# --- Main -------------------------------------------------------------------------------------


def run_rounds(fx: Fixtures, s: Settings, load_start: float) -> tuple[Stats, Contention]:
    """A warm-up pass with tiny counts, then ``s.rounds`` rounds in shuffled orders; also how
    much CPU other processes took meanwhile."""
    warm = dataclasses.replace(s, **QUICK)
    for fn in MEASUREMENTS.values():
        fn(fx, warm, s.rounds)  # a round index of its own: its own random actions
    busy0, cpu0, wall0 = _cpu_busy_seconds(), time.process_time(), time.perf_counter()
    values: dict[str, list[float]] = {}
    order = list(MEASUREMENTS)
    shuffle = random.Random(s.seed)
    for r in range(s.rounds):
        shuffle.shuffle(order)
        t0 = time.perf_counter()
        figures: Figures = {}
        for name in order:
            figures.update(MEASUREMENTS[name](fx, s, r))
        figures.update(ratios(figures))
        for key, value in figures.items():
            values.setdefault(key, []).append(value)
        print(f"round {r + 1}/{s.rounds}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    own = time.process_time() - cpu0 + sum(values["pool_cpu_s"])
    contention = Contention(
        wall=time.perf_counter() - wall0,
        others_cpu=max(0.0, _cpu_busy_seconds() - busy0 - own),
        cpus=os.cpu_count() or 1,
        load_start=load_start,
        load_end=os.getloadavg()[0],
    )
    return Stats(values), contention


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    s = parse_settings(argv)
    command = "python scripts/bench.py" + "".join(" " + shlex.quote(a) for a in argv)
    load_start = os.getloadavg()[0]
    info = machine()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="throwarm-bench-") as tmp:
        fx = make_fixtures(s, Path(tmp))
        try:
            stats, contention = run_rounds(fx, s, load_start)
        finally:
            for pool in fx.pools.values():
                pool.close()
                pool.join()
            for env in (fx.env, fx.loop_env, fx.residual_env, fx.release_env, fx.reacher_env):
                env.close()
    text = report(stats, s, fx, info, command, contention)
    text += f"\nThe whole run took {time.perf_counter() - t_start:.0f} s.\n"
    s.out.parent.mkdir(parents=True, exist_ok=True)
    s.out.write_text(text)
    print(text)
    print(f"wrote {s.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
