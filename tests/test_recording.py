"""RerunRecorder: what it writes, read back from the .rrd, and that the file survives Ctrl-C."""

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

import throw_env
from baselines.policy import AnalyticThrowPolicy
from throw_env.recording import drawn_flight

SEED = 7
STATE_PATHS = {
    "/world/arm/links",
    "/world/arm/joints",
    "/world/ball",
    "/world/ball/trail",
    "/plots/q/shoulder",
    "/plots/q/elbow",
}
EXPECTED_PATHS = STATE_PATHS | {
    "/world",
    "/world/floor",
    "/world/arm/shoulder",
    "/world/target",
    "/world/target/success_radius",
    "/world/release",
    "/world/release/velocity",
    "/world/landing",
    "/plots/q_d/shoulder",
    "/plots/q_d/elbow",
    "/plots/tau/shoulder/command",
    "/plots/tau/elbow/command",
    "/plots/landing_error",
    "/events",
}


def _rerun_cli() -> str:
    """The `rerun` binary of this venv (next to sys.executable), else the one on PATH."""
    found = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if found is None:
        pytest.skip("the rerun CLI is not installed")
    return found


def _read(path: Path) -> dict[str, dict[str, list]]:
    """Temporal rows per entity path: column name -> values, concatenated over chunks and
    padded with None where a chunk lacks a column (a Clear has no positions); times
    (``sim_time``, ``log_time``) as int64 nanoseconds."""
    rows: dict[str, dict[str, list]] = {}
    counts: dict[str, int] = {}
    for chunk in RrdReader(path).stream():
        columns = rows.setdefault(chunk.entity_path, {})
        if chunk.is_static:
            continue
        n = counts.get(chunk.entity_path, 0)
        batch = chunk.to_record_batch()
        for name, values in zip(batch.schema.names, batch.columns, strict=True):
            if pa.types.is_temporal(values.type):
                values = values.cast(pa.int64())
            columns.setdefault(name, [None] * n).extend(values.to_pylist())
        counts[chunk.entity_path] = n + batch.num_rows
        for values in columns.values():
            values.extend([None] * (n + batch.num_rows - len(values)))
    return rows


def _n_rows(rows: dict[str, list], component: str) -> int:
    return sum(v is not None for v in rows.get(component, []))


def _last_position(rows: dict[str, list]) -> np.ndarray:
    """The Points3D position of the latest row with one, on (step, sim_time)."""
    rows_with = [k for k, v in enumerate(rows["Points3D:positions"]) if v]
    last = max(rows_with, key=lambda k: (rows["step"][k], rows["sim_time"][k]))
    return np.array(rows["Points3D:positions"][last][0])


def _run_episode(recorder: gym.Env, policy: AnalyticThrowPolicy, seed: int, max_steps=None):
    obs, _ = recorder.reset(seed=seed)
    steps = 0
    while True:
        obs, _, terminated, truncated, info = recorder.step(policy(obs))
        steps += 1
        if terminated or truncated or steps == max_steps:
            return steps, info


@pytest.fixture(scope="module", params=[True, False], ids=["one-step-flight", "stepped-flight"])
def recorded(request, tmp_path_factory):
    """One nominal episode of the analytic baseline, recorded; (path, steps, final info, plan)."""
    env = gym.make("ThrowArm-v0", preset="nominal", flight_in_one_step=request.param)
    policy = AnalyticThrowPolicy(env)
    path = tmp_path_factory.mktemp("rec") / "episode.rrd"
    recorder = throw_env.RerunRecorder(env, path, reference_fn=policy.reference)
    try:
        steps, info = _run_episode(recorder, policy, SEED)
    finally:
        recorder.close()
    assert info["is_success"]
    return path, steps, info, policy.plan


def test_entity_paths_and_blueprint(recorded):
    path, *_ = recorded
    assert EXPECTED_PATHS <= set(_read(path))
    reader = RrdReader(path)
    assert [r.application_id for r in reader.recordings()] == ["throwarm"]
    assert len(reader.blueprints()) == 1


def test_one_row_per_env_step(recorded):
    path, steps, _, plan = recorded
    rows = _read(path)
    for joint in ("shoulder", "elbow"):
        for entity in (f"/plots/q/{joint}", f"/plots/q_d/{joint}", f"/plots/tau/{joint}/command"):
            assert _n_rows(rows[entity], "Scalars:scalars") == steps, entity
    q = rows["/plots/q/shoulder"]
    assert sorted(q["step"]) == list(range(steps))
    # q_d is the plan at the start of each step: the time the policy acted on
    q_d = rows["/plots/q_d/elbow"]
    for t_ns, (value,) in zip(q_d["sim_time"][::20], q_d["Scalars:scalars"][::20], strict=True):
        assert value == pytest.approx(plan.trajectory(t_ns * 1e-9)[0][1], abs=1e-9)
    assert min(q_d["sim_time"]) == 0 and min(q["sim_time"]) > 0
    assert set(q["episode"]) == {0}
    # the arm has its reset pose plus one pose per step
    assert _n_rows(rows["/world/arm/links"], "LineStrips3D:strips") == steps + 1


def test_ball_ends_at_the_landing_point(recorded):
    path, _, info, _ = recorded
    rows = _read(path)
    landing = np.asarray(info["landing_point"])
    ball = _last_position(rows["/world/ball"])
    np.testing.assert_allclose(ball, [landing[0], 0.0, landing[1]], atol=1e-6)
    np.testing.assert_allclose(_last_position(rows["/world/landing"]), ball, atol=1e-6)
    trail = rows["/world/ball/trail"]["LineStrips3D:strips"]
    longest = max(trail, key=lambda strips: len(strips[0]))[0]
    np.testing.assert_allclose(longest[-1], ball, atol=1e-6)
    (error,) = rows["/plots/landing_error"]["Scalars:scalars"]
    assert error == pytest.approx([info["landing_error"]])


def test_drawn_flight_follows_the_real_flight():
    """Nominal preset (no drag): the drawn arc lies on the flight that the env steps through
    when ``flight_in_one_step=False``, to well under a millimetre."""
    env = gym.make("ThrowArm-v0", preset="nominal", flight_in_one_step=False)
    policy = AnalyticThrowPolicy(env)
    base = env.unwrapped
    obs, _ = env.reset(seed=SEED)
    times, path = [], []
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
        if base.released and not done:
            times.append(base.data.time)
            path.append(base.ball_state()[0])
    s, points = drawn_flight(
        info["release_position"], info["release_velocity"], info["landing_point"], -9.81, base.dt
    )
    assert np.array_equal(points[-1], info["landing_point"])
    elapsed = np.array(times) - info["release_time"]
    path = np.array(path)
    drawn = np.stack([np.interp(elapsed, s, points[:, k]) for k in range(2)], axis=-1)
    assert np.max(np.linalg.norm(drawn - path, axis=1)) < 2e-4


@pytest.mark.parametrize(
    "path", ["/nonexistent_dir/x.rrd", "{tmp}/x.txt", "{tmp}/x", "{tmp}/folder.rrd"], ids=str
)
def test_bad_path_raises_before_any_simulation(path, tmp_path):
    (tmp_path / "folder.rrd").mkdir()
    path = path.format(tmp=tmp_path)
    env = gym.make("ThrowArm-v0")
    env.reset(seed=0)
    qpos = env.unwrapped.data.qpos.copy()
    with pytest.raises(ValueError, match=r"\.rrd") as excinfo:
        throw_env.RerunRecorder(env, path)
    assert str(Path(path)) in str(excinfo.value)
    assert env.unwrapped.data.time == 0.0
    assert np.array_equal(env.unwrapped.data.qpos, qpos)
    # the path is checked first: the env is not even looked at
    with pytest.raises(ValueError, match=r"\.rrd"):
        throw_env.RerunRecorder(None, path)
    assert os.listdir(tmp_path) == ["folder.rrd"]  # nothing written


class _AddsResidualInfo(gym.Wrapper):
    """Reports the torque as a base part and a residual part, as agents' residual wrappers do."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        tau = np.clip(action[:2], -1, 1) * self.env.unwrapped.torque_limit
        info["base_torque"], info["residual_torque"] = 0.9 * tau, 0.1 * tau
        return obs, reward, terminated, truncated, info


def test_two_recorders_residual_torques_and_log_reference(tmp_path):
    """Two recorders at once, each its own file; one logs base/residual torques and gets q_d
    through log_reference()."""
    env_a, env_b = gym.make("ThrowArm-v0"), _AddsResidualInfo(gym.make("ThrowArm-v0"))
    policy_a, policy_b = AnalyticThrowPolicy(env_a), AnalyticThrowPolicy(env_b)
    rec_a = throw_env.RerunRecorder(env_a, tmp_path / "a.rrd", reference_fn=policy_a.reference)
    rec_b = throw_env.RerunRecorder(env_b, tmp_path / "b.rrd")
    steps = {"a": 0, "b": 0}
    try:
        obs_a, _ = rec_a.reset(seed=1)
        obs_b, _ = rec_b.reset(seed=2)
        done_a = done_b = False
        while not (done_a and done_b):
            if not done_a:
                obs_a, _, term, trunc, _ = rec_a.step(policy_a(obs_a))
                done_a, steps["a"] = term or trunc, steps["a"] + 1
            if not done_b:
                action = policy_b(obs_b)
                rec_b.log_reference(policy_b.reference()[0])
                obs_b, _, term, trunc, _ = rec_b.step(action)
                done_b, steps["b"] = term or trunc, steps["b"] + 1
    finally:
        rec_a.close()
        rec_b.close()
    rows_a, rows_b = _read(tmp_path / "a.rrd"), _read(tmp_path / "b.rrd")
    assert _n_rows(rows_a["/plots/q/shoulder"], "Scalars:scalars") == steps["a"]
    assert _n_rows(rows_b["/plots/q/shoulder"], "Scalars:scalars") == steps["b"]
    assert _n_rows(rows_b["/plots/q_d/elbow"], "Scalars:scalars") == steps["b"]
    for kind in ("base", "residual"):
        assert _n_rows(rows_b[f"/plots/tau/shoulder/{kind}"], "Scalars:scalars") == steps["b"]
    assert "/plots/tau/shoulder/command" not in rows_b
    assert "/plots/tau/shoulder/base" not in rows_a


@pytest.mark.parametrize("where", ["user loop", "inside step"])
def test_keyboard_interrupt_leaves_a_valid_file(where, tmp_path):
    env = gym.make("ThrowArm-v0")
    policy = AnalyticThrowPolicy(env)
    calls = {"armed": False, "second episode": 0}

    def reference():
        if calls["armed"]:
            calls["second episode"] += 1
            if where == "inside step" and calls["second episode"] == 31:
                raise KeyboardInterrupt  # as if Ctrl-C hit inside RerunRecorder.step
        return policy.reference()

    path = tmp_path / "interrupted.rrd"
    recorder = throw_env.RerunRecorder(env, path, reference_fn=reference)
    with pytest.raises(KeyboardInterrupt):
        try:
            _run_episode(recorder, policy, SEED)  # a whole first episode
            calls["armed"] = True
            obs, _ = recorder.reset(seed=SEED + 1)
            for _ in range(30):
                obs, *_ = recorder.step(policy(obs))
            if where == "user loop":
                raise KeyboardInterrupt
            recorder.step(policy(obs))
        finally:
            recorder.close()
    rows = _read(path)
    q = rows["/plots/q/shoulder"]
    assert q["episode"].count(1) == 30  # the partial episode is there
    result = subprocess.run(
        [_rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_sigint_without_close_still_leaves_a_valid_file(tmp_path):
    """A real Ctrl-C in a script that never calls close(): the atexit hook saves the file."""
    path = tmp_path / "sigint.rrd"
    script = textwrap.dedent(
        f"""
        import signal

        import gymnasium as gym
        import throw_env
        from baselines.policy import AnalyticThrowPolicy

        # a child started in the background may inherit SIGINT ignored: restore Ctrl-C
        signal.signal(signal.SIGINT, signal.default_int_handler)
        env = gym.make("ThrowArm-v0")
        policy = AnalyticThrowPolicy(env)
        recorder = throw_env.RerunRecorder(env, {str(path)!r}, reference_fn=policy.reference)
        seed = 0
        while True:
            obs, _ = recorder.reset(seed=seed)
            done = False
            while not done:
                obs, _, terminated, truncated, _ = recorder.step(policy(obs))
                done = terminated or truncated
            seed += 1
            if seed == 1:
                obs, _ = recorder.reset(seed=seed)  # episode 1 has started when we say so
                print("recorded", flush=True)
                done = False
                while not done:
                    obs, _, terminated, truncated, _ = recorder.step(policy(obs))
                    done = terminated or truncated
                seed += 1
        """
    )
    root = Path(__file__).resolve().parents[1]
    environ = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        cwd=root,
        env=environ,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "recorded", proc.stderr.read()
        time.sleep(0.3)  # episode 1 or later (about 0.1 s each)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert "KeyboardInterrupt" in stderr
    rows = _read(path)
    started = max(rows["/events"]["episode"])  # the episode that Ctrl-C interrupted
    assert started >= 1
    assert max(rows["/world/arm/links"]["episode"]) >= started  # its buffered rows were saved
    result = subprocess.run(
        [_rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stdout + result.stderr
