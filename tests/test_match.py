"""ThrowArmMatch-v0, the classical adaptive baseline and sweeps on Ray: real MuJoCo, a real
local Ray."""

import dataclasses
import json
import re
import shutil
import signal
import socket
import subprocess
import sys
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import ROOT, SCRIPTS, signal_when
from gymnasium.utils.env_checker import check_env, data_equivalence

import agents
from agents.adaptive import NewtonAdaptivePolicy
from agents.conditions import MATCH_CONDITIONS
from agents.match import OFFSET_SCALE, RELEASE_NAMES, ThrowArmMatchEnv, observation_names
from agents.models import load_model
from agents.sweep import (
    EVAL_SETS,
    METHODS,
    PUBLISHED_SWEEP,
    RunSpec,
    SweepConfig,
    _player,
    evaluate_run,
    match_env_kwargs,
    missing_conditions,
    plan_runs,
    probe_address,
    run_one,
    runs_to_do,
    train_config,
)
from agents.training import train
from throw_env.errors import ConfigError
from throw_env.perturbations import PRESETS, widened

gym.register_envs(agents)


def _names(env):
    return {name: i for i, name in enumerate(observation_names(env.unwrapped.history))}


def test_one_robot_per_match_and_a_new_one_for_the_next():
    env = gym.make("ThrowArmMatch-v0", preset="hard")
    robots = []
    for seed in (0, 1):
        _, info = env.reset(seed=seed)
        first = info["perturbation"]
        for _ in range(5):
            _, _, terminated, _, info = env.step(np.zeros(3))
            assert info["perturbation"] == first  # the same joints, ball and battery
        assert terminated
        robots.append(first)
    assert robots[0] != robots[1]


def test_reset_with_a_given_perturbation_throws_with_that_robot_again():
    """``reset(options={"perturbation": p})``, as the README documents: every throw of the match
    is by robot ``p`` (a Perturbation or its dict), and the targets are the seed's own."""
    env: Any = gym.make("ThrowArmMatch-v0", preset="hard")
    env.reset(seed=1)
    robot = env.unwrapped.robot
    own, _ = env.reset(seed=7)
    assert env.unwrapped.robot != robot  # seed 7 draws another robot
    obs, info = env.reset(seed=7, options={"perturbation": robot})
    np.testing.assert_array_equal(obs, own)  # the same targets and start pose as seed 7's
    assert env.unwrapped.robot == robot and info["perturbation"] == robot.as_dict()
    assert info["match_preset"] == "given"
    for _ in range(5):
        _, _, terminated, _, step_info = env.step(np.zeros(3))
        assert step_info["perturbation"] == robot.as_dict()  # what the throw env simulated
    assert terminated
    env.reset(seed=3, options={"perturbation": robot.as_dict()})
    assert env.unwrapped.robot == robot


def test_the_next_observation_shows_the_last_throws_offset_and_correction():
    env = gym.make("ThrowArmMatch-v0", preset="realistic")
    index = _names(env)
    obs, _ = env.reset(seed=3)
    assert np.all(obs[index["past0/target_x"] :] == 0.0)  # nothing thrown yet
    action = np.array([0.5, -0.2, 0.0])
    target = obs[:2].copy()
    obs, _, _, _, info = env.step(action)
    offset = OFFSET_SCALE * (np.asarray(info["landing_point"]) - target)
    assert obs[index["past0/offset_x_cm"]] == pytest.approx(offset[0])
    assert obs[index["past0/offset_z_cm"]] == pytest.approx(offset[1])
    assert obs[index["past0/speed"]] == pytest.approx(0.5) and obs[index["past0/landed"]] == 1.0
    assert obs[index["past0/target_x"]] == target[0] and obs[index["throw"]] == 1
    obs, _, _, _, _ = env.step(np.zeros(3))
    assert obs[index["past1/speed"]] == pytest.approx(0.5)  # the history shifts back


def test_the_release_state_is_each_throws_release_against_its_plan():
    """``release_state=True``: each past throw's release errors (agents.match.release_errors,
    against the plan the throw tracked) follow the history, and change nothing else."""
    plain: Any = gym.make("ThrowArmMatch-v0", preset="realistic", throws=3)
    env: Any = gym.make("ThrowArmMatch-v0", preset="realistic", throws=3, release_state=True)
    names = env.unwrapped.names
    assert names[: len(plain.unwrapped.names)] == plain.unwrapped.names
    assert names[len(plain.unwrapped.names) :] == tuple(
        f"past{j}/{n}" for j in range(2) for n in RELEASE_NAMES
    )
    assert env.observation_space.shape == (len(names),)
    obs, _ = env.reset(seed=3)
    same, _ = plain.reset(seed=3)
    release = [names.index(f"past0/{n}") for n in RELEASE_NAMES]
    assert np.all(obs[release] == 0.0)  # nothing thrown yet
    planner = env.unwrapped.residual.base_policy.planner
    for action in (np.array([0.5, -0.2, 0.3]), np.zeros(3)):
        target, start = obs[:2].copy(), obs[2:4].copy()
        obs, _, _, _, info = env.step(action)
        same, *_ = plain.step(action)
        np.testing.assert_array_equal(obs[: len(same)], same)  # the same throws
        # the plan the throw tracked, its correction in it
        plan = planner.plan(target, start, correction=info["correction"])
        v, planned = np.asarray(info["release_velocity"]), plan.release_velocity
        expected = (
            100 * (np.linalg.norm(v) / np.linalg.norm(planned) - 1),
            1000 * (info["release_time"] - plan.release_time),
            np.degrees(np.arctan2(v[1], v[0]) - np.arctan2(planned[1], planned[0])),
        )
        np.testing.assert_allclose(obs[release], expected, rtol=1e-12, atol=1e-12)
        assert np.any(np.abs(obs[release]) > 1e-3)  # a realistic robot's release is off
        assert env.observation_space.contains(obs)
    nominal = gym.make("ThrowArmMatch-v0", preset="nominal", release_state=True)
    nominal.reset(seed=3)
    obs, *_ = nominal.step(np.zeros(3))
    # the nominal robot releases as planned (to a hundredth of a percent or degree)
    np.testing.assert_allclose(obs[release], 0.0, atol=0.01)


def test_a_zero_correction_is_the_static_baseline():
    match = gym.make("ThrowArmMatch-v0", preset="realistic")
    _, info = match.reset(seed=5)
    obs, _, _, _, info = match.step(np.zeros(3))
    assert info["correction"].speed_scale == 1.0 and info["correction"].time_offset == 0.0
    assert not info["correction_shrunk"]


def test_every_method_meets_the_same_targets_in_every_throw():
    """Paired matches: the static baseline, the Newton update and a policy whose corrections
    change every swing's length (a stand-in for a learned one) meet the same robots and the
    same targets in all throws of 30 realistic matches (the per-step torque noise has its own
    stream; drawn from the env's, it changed every later target of a corrected swing)."""
    env = gym.make("ThrowArmMatch-v0", preset="realistic")
    newton = NewtonAdaptivePolicy(env)
    rng = np.random.default_rng(0)
    for seed in range(30):
        seen = []
        for k in range(3):
            obs, info = env.reset(seed=1_000 + seed)
            robot, targets = info["perturbation"], []
            while True:
                action = [np.zeros(3), newton.predict(obs)[0], rng.uniform(-0.5, 0.5, 3)][k]
                obs, _, terminated, truncated, info = env.step(action)
                targets.append(tuple(info["target"]))
                if terminated or truncated:
                    break
            seen.append((robot, targets))
        assert data_equivalence(seen[0], seen[1]) and data_equivalence(seen[0], seen[2])


def test_the_checkers_pass_without_warnings():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(ThrowArmMatchEnv(preset=["nominal", "hard"]), skip_render_check=True)
        sb3_check_env(ThrowArmMatchEnv(task="basket", throws=3), warn=True)


def test_same_seed_same_match():
    def play(seed):
        env = gym.make("ThrowArmMatch-v0", preset=["nominal", "realistic", "hard"])
        out: list[tuple[Any, ...]] = [env.reset(seed=seed)]
        for a in (0.3, -0.1, 0.0, 0.2, 0.0):
            out.append(env.step(np.array([a, 0.0, 0.0])))
        return out

    assert data_equivalence(play(11), play(11))


def test_the_newton_update_removes_a_constant_bias_within_three_throws():
    """Joints with ten times the realistic damping lose speed on every throw of the match; from
    the third throw on, the classical adaptive policy cuts the static baseline's error by far
    (the mean of throws 3-5: one throw alone scatters with the torque noise)."""
    kwargs: dict[str, Any] = dict(preset="nominal", perturbations={"damping": (0.1, 0.1)})
    static_env, adaptive_env = (gym.make("ThrowArmMatch-v0", **kwargs) for _ in range(2))
    policy = NewtonAdaptivePolicy(adaptive_env)
    static: list[float] = []
    adaptive: list[float] = []
    for env, act, errors in (
        (static_env, lambda obs: np.zeros(3), static),
        (adaptive_env, lambda obs: policy.predict(obs)[0], adaptive),
    ):
        obs, _ = env.reset(seed=7)
        for _ in range(5):
            obs, _, _, _, info = env.step(act(obs))
            errors.append(info["landing_error"])
    assert adaptive[0] == static[0] > 0.005  # the first throw knows nothing yet
    assert adaptive[1] < static[1]
    assert np.mean(adaptive[2:]) < 0.3 * np.mean(static[2:])


def test_widened_conditions_stay_physical():
    ranges = widened(2.5)
    assert ranges["supply_voltage_offset"][0] == pytest.approx(-2.0)  # the servo's 10 V minimum
    assert ranges["release_latency"] == pytest.approx((0.005, 0.02))  # about 0 ms
    env = gym.make("ThrowArmMatch-v0", perturbations=ranges)
    env.reset(seed=0)
    env.step(np.zeros(3))
    # widened twice is the hard preset, a training condition: not held out
    assert widened(2.0) == PRESETS["hard"]
    assert all(robots.factor != 2.0 for robots in MATCH_CONDITIONS.values())


def test_the_points_reward_pays_the_laws_points_with_the_shaping():
    """reward="points": a throw earns its points minus points_shaping per cm of landing error
    (the same throws as the landing reward's: only the reward differs), on the basket only."""
    settings: dict[str, Any] = {"task": "basket", "preset": "hard", "throws": 5}
    landing = gym.make("ThrowArmMatch-v0", **settings)
    points = gym.make("ThrowArmMatch-v0", reward="points", points_shaping=0.5, **settings)
    landing.reset(seed=3)
    points.reset(seed=3)
    rng = np.random.default_rng(1)
    paid = set()
    for _ in range(5):
        action = rng.uniform(-1, 1, 3)
        _, r_landing, *_, info = landing.step(action)
        _, r_points, *_, info_p = points.step(action)
        assert info_p["landing_error"] == info["landing_error"]  # the same throw
        cm = 100.0 * info["landing_error"]
        assert r_points == pytest.approx(info["points"] - 0.5 * cm)
        assert r_landing < info["points"] / 2 - cm + 1e-9  # 1 per basket, 1 per cm, the ctrl cost
        paid.add(info["points"])
    assert paid == {0, 2}  # a hard robot with random corrections both scores and misses
    with pytest.raises(ValueError, match="only the basket scores points"):
        gym.make("ThrowArmMatch-v0", reward="points")
    with pytest.raises(ValueError, match="points_shaping"):
        gym.make("ThrowArmMatch-v0", task="basket", reward="points", points_shaping=-1.0)


@pytest.mark.parametrize("task", ["throw", "basket"])
def test_a_zero_residual_over_the_newton_base_throws_as_newton(task):
    """base="newton": the observation ends with the classical update's action, a zero action
    throws exactly as NewtonAdaptivePolicy on the static base (every throw of a hard match),
    and a non-zero action is added to it."""
    static = gym.make("ThrowArmMatch-v0", task=task, preset="hard", throws=3)
    over = gym.make("ThrowArmMatch-v0", task=task, preset="hard", throws=3, base="newton")
    assert over.observation_space.shape == (len(observation_names(2)) + 3,)
    newton = NewtonAdaptivePolicy(static)
    obs_s, _ = static.reset(seed=11)
    obs_o, _ = over.reset(seed=11)
    for _ in range(3):
        action = newton.predict(obs_s)[0]
        np.testing.assert_array_equal(obs_o[-3:], action)
        obs_s, reward_s, _, _, info_s = static.step(action)
        obs_o, reward_o, _, _, info_o = over.step(np.zeros(3))
        assert reward_s == reward_o and info_s["correction"] == info_o["correction"]
        np.testing.assert_array_equal(obs_s, obs_o[:-3])
    over.reset(seed=11)
    _, _, _, _, info = over.step(np.array([0.5, 0.0, 0.0]))
    max_speed_change = over.unwrapped.max_speed_change  # type: ignore[attr-defined]
    assert info["correction"].speed_scale == pytest.approx(1.0 + 0.5 * max_speed_change)
    with pytest.raises(ConfigError, match="base is 'newton'"):
        NewtonAdaptivePolicy(over)


def test_the_arc_hold_base_delays_a_damped_arms_release_by_its_measured_lag():
    """base="arc_hold": the first throw is the classical update's (nothing seen yet); its arc
    comes out flatter than the plan's on a damped arm, which the observation's last entry
    says (deg), and the next throw's base time action is the classical update's plus the hold's
    delay, which that throw's info reports."""
    kwargs = {**match_env_kwargs("held-out: joint damping 0.15 alone", "basket"), "throws": 3}
    newton = gym.make("ThrowArmMatch-v0", **kwargs, base="newton")
    held = gym.make("ThrowArmMatch-v0", **kwargs, base="arc_hold")
    size = len(newton.unwrapped.names)  # type: ignore[attr-defined]
    assert held.observation_space.shape == (size + 1,)
    assert held.unwrapped.names[-1] == "release_lag_deg"  # type: ignore[attr-defined]
    obs_n, _ = newton.reset(seed=11)
    obs_h, _ = held.reset(seed=11)
    np.testing.assert_array_equal(obs_h, [*obs_n, 0.0])
    _, _, _, _, info_n = newton.step(np.zeros(3))
    obs_h, _, _, _, info_h = held.step(np.zeros(3))
    assert info_h["release_hold"] == 0.0
    np.testing.assert_array_equal(info_h["landing_point"], info_n["landing_point"])
    lag = info_h["release_lag"]
    assert -0.2 < lag < -0.01, lag  # rad: the damped arm lets go a few degrees flatter
    assert obs_h[-1] == pytest.approx(np.degrees(lag))
    match = held.unwrapped
    delay = match.arc_hold_delay()  # type: ignore[attr-defined]
    assert 0.0 < delay < match.residual.max_time_change  # type: ignore[attr-defined]
    classical = NewtonAdaptivePolicy(held, _as_base=True)(obs_h[:-4])
    full = match.residual.max_time_change  # type: ignore[attr-defined]
    assert obs_h[-2] == pytest.approx(min(1.0, classical[2] + delay / full))
    np.testing.assert_array_equal(obs_h[-4:-2], classical[:2])
    _, _, _, _, info = held.step(np.zeros(3))
    assert info["release_hold"] == delay
    assert info["correction"].time_offset == pytest.approx(obs_h[-2] * full)
    for env in (newton, held):
        env.close()


def test_bad_match_arguments_are_refused():
    with pytest.raises(ValueError, match="task = 'golf'"):
        ThrowArmMatchEnv(task="golf")
    with pytest.raises(ValueError, match="throws = 0"):
        ThrowArmMatchEnv(throws=0)
    with pytest.raises(ValueError, match="base = 'oracle'"):
        ThrowArmMatchEnv(base="oracle")
    with pytest.raises(ConfigError, match="release_state = 'yes'"):
        ThrowArmMatchEnv(release_state="yes")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="preset = 'stormy'"):
        ThrowArmMatchEnv(preset=["nominal", "stormy"])
    with pytest.raises(ValueError, match="unknown keyword"):
        ThrowArmMatchEnv(wind=2)
    with pytest.raises(RuntimeError, match="reset"):
        ThrowArmMatchEnv().step(np.zeros(3))
    with pytest.raises(ValueError, match="method = 'magic'"):
        plan_runs(SweepConfig(methods=("magic",)))


def test_a_sweep_on_local_ray_resumes_without_redoing_a_finished_run(tmp_path):
    """A baseline run and a trained one, one at a time on a local Ray with 2 CPUs: interrupt
    the driver once the baseline has finished and the trained run is training, then run the
    same command again. The state it resumes from is certain: the trained run's budget (400
    steps, 200 of them past learning_starts with two gradient steps each) and its evaluation
    cannot be spent in the moment between its training starting and the signal landing."""
    command = [
        sys.executable, str(SCRIPTS / "sweep.py"), "--methods", "newton_adaptive",
        "static_release", "--seeds", "0", "--timesteps", "400", "--n-envs", "1",
        "--matches", "1", "--throws", "2", "--out", str(tmp_path), "--name", "tiny",
        "--cpus", "2", "--cpus-per-run", "1", "--max-parallel", "1",
    ]  # fmt: skip
    runs = tmp_path / "tiny" / "runs"
    first, second = runs / "newton_adaptive__s0", runs / "static_release__s0"
    proc = subprocess.Popen(
        command,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a background job inherits SIGINT ignored, and Python then never raises Ctrl-C
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )

    def second_is_training() -> bool:
        return (first / "done.json").is_file() and bool(list(second.glob("SAC_1/events.*")))

    stderr = signal_when(
        proc, second_is_training, "the baseline's done.json and the trained run's training",
        signal.SIGINT,
    )  # fmt: skip
    done = (first / "done.json").read_text()  # the finished baseline's, which nothing rewrites
    assert proc.returncode == 130, stderr[-3000:]
    assert "run the same command again to resume" in stderr
    assert not (second / "done.json").exists()

    again = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=1800)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "skip newton_adaptive__s0: finished" in again.stdout
    assert (first / "done.json").read_text() == done  # not redone
    assert json.loads((second / "done.json").read_text())["seed"] == 0
    assert list(runs.glob("static_release__s0.incomplete-*"))  # the cut run, kept aside
    evaluation = json.loads((second / "evaluation.json").read_text())
    assert (
        len(evaluation["realistic"]["error"]) == 1 and len(evaluation["realistic"]["error"][0]) == 2
    )


def test_a_training_is_reused_only_if_it_finished_with_the_settings_asked(tmp_path):
    """A run folder whose training finished but whose evaluation did not: the sweep keeps the
    training for a run with the same settings, and moves it aside (never deletes it) for a
    run asking for another budget, or when its record says the training failed."""
    spec = RunSpec("static_release", 0, 250, matches=1, throws=2, n_envs=1)
    folder = tmp_path / spec.name
    record = train(train_config(spec, folder), argv=[])
    assert record.status == "finished" and record.budget == 250
    assert runs_to_do([spec], tmp_path) == [spec] and folder.is_dir()  # kept: evaluated only

    longer = dataclasses.replace(spec, timesteps=5000)
    assert runs_to_do([longer], tmp_path) == [longer]
    assert not folder.exists()
    (aside,) = tmp_path.glob(f"{spec.name}.incomplete-*")
    assert (aside / "model.zip").is_file()

    shutil.copytree(aside, folder)
    saved = json.loads((folder / "record.json").read_text())
    (folder / "record.json").write_text(json.dumps({**saved, "status": "failed"}))
    assert runs_to_do([spec], tmp_path) == [spec]
    assert not folder.exists() and len(list(tmp_path.glob(f"{spec.name}.incomplete-*"))) == 2


@pytest.mark.parametrize(
    "address", ["127.0.0.1:1", "nosuchhost.invalid:6379", "ray://127.0.0.1:1", "127.0.0.1"]
)
def test_a_sweep_refuses_a_ray_address_that_does_not_answer(address, tmp_path):
    """Ray waits minutes on such an address; the sweep stops at once, in one line that names
    it, with exit 2, and writes nothing."""
    out = subprocess.run(
        [sys.executable, str(SCRIPTS / "sweep.py"), "--address", address, "--out", str(tmp_path)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,  # a hang guard: the refusal takes seconds
    )
    assert out.returncode == 2, out.stderr[-3000:]
    assert out.stderr.startswith(f"sweep.py: error: address = {address!r}: "), out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr
    assert not any(tmp_path.iterdir())


def test_a_ray_address_that_answers_passes_the_probe():
    with socket.create_server(("127.0.0.1", 0)) as server:
        probe_address(f"127.0.0.1:{server.getsockname()[1]}")
        probe_address(f"ray://localhost:{server.getsockname()[1]}")
    probe_address("auto")  # Ray's own: not probed here


def test_a_finished_run_is_evaluated_only_in_a_condition_or_set_it_lacks(tmp_path):
    """A condition added after a run finished, or a set of matches: running it again
    evaluates that condition (or set) only and keeps the others and the run's record."""
    spec = RunSpec("newton_adaptive", 0, None, matches=1, throws=2)
    first = run_one(spec, str(tmp_path))
    folder = tmp_path / spec.name
    tuning, test = (folder / EVAL_SETS[name].file for name in ("tuning", "test"))
    evaluation = json.loads(tuning.read_text())
    held = json.loads(test.read_text())
    assert list(evaluation) == list(held) == list(MATCH_CONDITIONS)
    assert evaluation["realistic"] != held["realistic"]  # other matches
    dropped = "held-out: realistic x1.5"
    kept = {name: v for name, v in evaluation.items() if name != dropped}
    tuning.write_text(json.dumps(kept))
    test.unlink()
    assert missing_conditions(folder, "throw") == {
        "tuning": [dropped],
        "test": list(MATCH_CONDITIONS),
    }
    assert runs_to_do([spec], tmp_path) == [spec]
    assert folder.is_dir() and not list(tmp_path.glob("*.incomplete-*"))  # not moved aside

    again = run_one(spec, str(tmp_path))
    after = json.loads(tuning.read_text())
    assert after[dropped] == evaluation[dropped]  # the same held-out matches, thrown again
    assert {name: after[name] for name in kept} == kept
    assert json.loads(test.read_text()) == held
    assert [(a["set"], a["conditions"]) for a in again["added"]] == [
        ("tuning", [dropped]),
        ("test", list(MATCH_CONDITIONS)),
    ]
    assert again["spec"] == first["spec"] and again["train_seconds"] == first["train_seconds"]
    assert missing_conditions(folder, "throw") == {}
    assert runs_to_do([spec], tmp_path) == []


def test_the_match_report_from_the_shipped_sweep_is_reproducible(tmp_path, monkeypatch):
    """The published report's sweep (agents.sweep.PUBLISHED_SWEEP: every run's settings and
    throws) rebuilds to the same tables twice, with five training seeds per learned method,
    each seed's value beside the IQM, and the long matches plotted. rliable's bootstrap draws from NumPy's global generator, which the report
    does not seed: the points and the per-seed values are the same, the intervals only close
    (here with 200 resamples, not the published report's 50,000, to keep the test short)."""
    from agents import match_report as report

    monkeypatch.setattr(report, "REPS", 200)
    monkeypatch.setattr(report, "PROFILE_REPS", 50)
    sweep = ROOT / "sweeps" / PUBLISHED_SWEEP
    first = report.match_report(sweep, tmp_path / "a")
    second = report.match_report(sweep, tmp_path / "b")

    def tables(text: str) -> list[str]:  # the cells without their intervals
        return [re.sub(r" \[[^]]*\]", "", line) for line in text.splitlines() if "|" in line]

    assert tables(first) == tables(second)
    learned = [line for line in first.splitlines() if line.startswith("| learned ")]
    assert learned and all("| 5 |" in line for line in learned)
    # each seed's value in every condition of both tasks (not in the all-conditions rows)
    sections = [part.split("\n", 1) for part in first.split("\n### ")[1:]]
    per_condition = [(title, body) for title, body in sections if "| learned " in body]
    assert len(per_condition) == 2 * (len(MATCH_CONDITIONS) + 1)
    for title, body in per_condition:
        rows = [line for line in body.splitlines() if line.startswith("| learned ")]
        assert all(("s4: " in row) != title.startswith("All conditions") for row in rows)
    assert "### held-out: realistic x2.5" in first and "realistic x2 " not in first
    assert "over seeds" in first and "over matches" in first
    for task in ("throw", "basket"):
        assert (tmp_path / "a" / f"match_profile_{task}.png").stat().st_size > 0
        assert (tmp_path / "a" / f"match_by_throw_{task}.png").stat().st_size > 0
        assert (tmp_path / "a" / f"match_by_throw_long_{task}.png").stat().st_size > 0


@pytest.mark.parametrize("base", ["static", "newton"])
def test_the_correction_cost_charges_the_agents_own_action(base):
    """correction_cost: the same throws, each reward less the cost times the squared agent
    action (clipped to [-1, 1]; with base="newton" the residual, not the classical part)."""
    plain = gym.make("ThrowArmMatch-v0", preset="hard", base=base)
    costly = gym.make("ThrowArmMatch-v0", preset="hard", base=base, correction_cost=0.3)
    plain.reset(seed=4)
    costly.reset(seed=4)
    for action in ([0.5, -0.5, 0.0], [2.0, 0.0, -0.2], [0.0, 0.0, 0.0]):
        _, r_plain, *_, info = plain.step(np.array(action))
        _, r_costly, *_, info_c = costly.step(np.array(action))
        assert info_c["landing_error"] == info["landing_error"]
        a = np.clip(action, -1, 1)
        assert float(r_plain) - float(r_costly) == pytest.approx(0.3 * float(a @ a), abs=1e-12)
        assert info_c["reward_correction"] == pytest.approx(-0.3 * float(a @ a), abs=1e-12)
    with pytest.raises(ValueError, match="correction_cost"):
        gym.make("ThrowArmMatch-v0", correction_cost=-0.1)


@pytest.mark.parametrize("base", ["static", "newton"])
def test_a_residual_scale_of_s_throws_s_times_the_action(base):
    """residual_scale=0.1 with action a is residual_scale=1 with action 0.1 a (clipped to [-1,
    1] first): the same landings, throw after throw of a hard match."""
    scaled = gym.make("ThrowArmMatch-v0", preset="hard", base=base, residual_scale=0.1)
    plain = gym.make("ThrowArmMatch-v0", preset="hard", base=base)
    scaled.reset(seed=6)
    plain.reset(seed=6)
    for action in ([0.5, -0.5, 0.3], [3.0, 0.0, -1.0], [-0.2, 0.9, 0.0]):
        *_, info_s = scaled.step(np.array(action))
        *_, info_p = plain.step(0.1 * np.clip(action, -1, 1))
        assert info_s["landing_error"] == pytest.approx(info_p["landing_error"], abs=1e-12)
    with pytest.raises(ValueError, match="residual_scale"):
        gym.make("ThrowArmMatch-v0", residual_scale=0.0)


@pytest.mark.parametrize("base", ["static", "newton"])
def test_a_residual_gate_scales_the_action_by_the_largest_miss_so_far(base):
    """residual_gate=g: throw k of a match throws as the ungated env with the action times
    min(1, e_max / g), e_max the largest landing error of throws 1..k-1 (0 on the first
    throw: the base's throw whatever the action), throw after throw of a hard match."""
    g = 0.004
    gated = gym.make("ThrowArmMatch-v0", preset="hard", base=base, residual_gate=g)
    plain = gym.make("ThrowArmMatch-v0", preset="hard", base=base)
    gated.reset(seed=6)
    plain.reset(seed=6)
    worst = 0.0
    factors = []
    for action in ([1.0, -1.0, 1.0], [3.0, 0.0, -1.0], [-0.2, 0.9, 0.0], [0.5, 0.5, 0.5]):
        factor = min(1.0, worst / g)
        *_, info_g = gated.step(np.array(action))
        *_, info_p = plain.step(factor * np.clip(action, -1, 1))
        assert info_g["residual_gate"] == pytest.approx(factor, abs=1e-12)
        assert info_g["landing_error"] == pytest.approx(info_p["landing_error"], abs=1e-12)
        worst = max(worst, float(info_g["landing_error"]))
        factors.append(factor)
    assert factors[0] == 0.0 and any(0.0 < f < 1.0 for f in factors)  # partly open once
    with pytest.raises(ValueError, match="residual_gate"):
        gym.make("ThrowArmMatch-v0", residual_gate=-0.001)


def test_a_match_models_record_names_the_method_it_plays_as():
    from agents.sweep import NEWTON_RESIDUAL_GATE, NEWTON_RESIDUAL_SCALE, match_method_of

    assert match_method_of({}, "sac") == "learned_adaptive"
    assert match_method_of({"preset": "hard"}, "ppo_lstm") == "learned_adaptive_lstm"
    basket = {"task": "basket", "base": "newton", "residual_scale": NEWTON_RESIDUAL_SCALE}
    assert match_method_of(basket, "sac") == "learned_newton_residual_basket"
    gated = {**basket, "residual_gate": NEWTON_RESIDUAL_GATE}
    assert match_method_of(gated, "sac") == "learned_newton_residual_gated_basket"
    held = {**gated, "base": "arc_hold"}
    assert match_method_of(held, "sac") == "learned_arc_hold_residual_gated_basket"
    with pytest.raises(ConfigError, match=r"residual_scale=1.0, .*: no learned match method"):
        match_method_of({"task": "basket", "base": "newton"}, "sac")  # not the method's scale
    with pytest.raises(
        ConfigError, match=r"task='basket', base='nope'.*bases \['arc_hold', 'newton', 'static'\]"
    ):
        match_method_of({"task": "basket", "base": "nope"}, "sac")
    # no learned method trains with each release's errors in its observation: refused, not
    # played in a match without them
    with pytest.raises(ConfigError, match=r"release_state=True: no learned match method"):
        match_method_of({"release_state": True}, "sac")


@pytest.mark.parametrize("base", ["static", "newton"])
def test_a_match_models_history_is_read_from_its_observation(base: str) -> None:
    """match_history: the past throws a model's observation holds, with the release entries
    counted when the match had them (and refused as another layout when it did not)."""
    from types import SimpleNamespace

    from agents.sweep import match_history

    for history in (2, 3, 5):
        for release in (False, True):
            env = gym.make("ThrowArmMatch-v0", history=history, base=base, release_state=release)
            model = SimpleNamespace(observation_space=env.observation_space)
            assert match_history(model, base, release) == history
            env.close()
    env = gym.make("ThrowArmMatch-v0", history=3, base=base, release_state=True)
    with pytest.raises(ConfigError, match="release_state=False"):
        match_history(SimpleNamespace(observation_space=env.observation_space), base)
    env.close()


def test_the_report_iqm_is_rliables():
    """The report's vectorised IQM (agents.match_report.iqm) against rliable's own, per column
    and over a whole matrix, for every number of runs from 1 to 11."""
    from rliable import metrics

    from agents.match_report import iqm

    rng = np.random.default_rng(0)
    for runs in range(1, 12):
        x = rng.normal(size=(runs, 7))
        columns = [metrics.aggregate_iqm(x[:, j]) for j in range(7)]
        np.testing.assert_allclose(iqm(x, axis=0), columns, rtol=1e-12)
        assert iqm(x.ravel(), axis=0) == pytest.approx(metrics.aggregate_iqm(x), rel=1e-12)


def test_the_match_renders_what_it_declares_and_refuses_the_rest():
    with pytest.raises(ConfigError, match=r"render_mode = 'human': ThrowArmMatch-v0 renders"):
        ThrowArmMatchEnv(render_mode="human")
    with (
        pytest.warns(UserWarning, match="not in the possible render_modes"),  # Gymnasium's
        pytest.raises(ConfigError, match="render_mode = 'depth_array'"),
    ):
        gym.make("ThrowArmMatch-v0", render_mode="depth_array")
    env: Any = gym.make("ThrowArmMatch-v0", throws=2, render_mode="rgb_array", width=64, height=48)
    assert env.unwrapped.metadata["render_modes"] == ["rgb_array"]
    env.reset(seed=0)
    env.step(np.zeros(3))
    assert env.render().shape == (48, 64, 3)
    frames: Any = gym.make(
        "ThrowArmMatch-v0", throws=2, render_mode="rgb_array_list", width=64, height=48
    )
    frames.reset(seed=0)
    frames.step(np.zeros(3))
    assert len(frames.render()) >= 1


def test_a_one_throw_match_has_no_degenerate_bound():
    env = ThrowArmMatchEnv(throws=1)
    space: Any = env.observation_space
    assert np.all(space.low < space.high)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught if "minimum values are equal" in str(w.message)] == []


@pytest.mark.parametrize("preset", [None, (), 3, [None]])
def test_a_preset_that_is_not_names_gets_a_clear_error(preset):
    with pytest.raises(ConfigError, match=rf"preset = {re.escape(repr(preset))}: give a preset"):
        ThrowArmMatchEnv(preset=preset)


def test_the_newton_policy_refuses_what_it_cannot_read():
    env = gym.make("ThrowArmMatch-v0", throws=3)
    policy = NewtonAdaptivePolicy(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"env = 'ThrowArm-v0' is not a ThrowArmMatch-v0 env"):
        NewtonAdaptivePolicy("ThrowArm-v0")
    with pytest.raises(ConfigError, match="is not a ThrowArmMatch-v0 env"):
        NewtonAdaptivePolicy(gym.make("ThrowArm-v0"))
    with pytest.raises(ValueError, match=r"scatter = 0.0: must be > 0"):
        NewtonAdaptivePolicy(env, scatter=0.0)
    with pytest.raises(ValueError, match=rf"observation has shape \(4,\).*shape \({obs.size},\)"):
        policy(obs[:4])
    with pytest.raises(ValueError, match=r"observation has shape \(2, 3, 4\)"):
        policy.predict(np.zeros((2, 3, 4)))
    bad = obs.copy()
    names = _names(env)
    bad[names["past0/offset_x_cm"]] = np.nan
    with pytest.raises(
        ValueError, match=rf"non-finite entries at \[{names['past0/offset_x_cm']}\]"
    ):
        policy(bad)
    assert np.all(np.isfinite(policy(obs)))


def test_a_match_with_a_short_swing_limit_releases_every_throw_or_is_refused():
    """max_swing_time = 0.62 s: the baseline releases every throw of every robot of the
    match's presets inside the limit (its plans leave the release lag of the presets), or the
    match is refused at construction; it never truncates a throw unreleased in silence."""
    with pytest.raises(ConfigError, match=r"max_swing_time = 0.62 s the plans must release by"):
        ThrowArmMatchEnv(max_swing_time=0.62, preset=("realistic", "hard"))
    env = gym.make(
        "ThrowArmMatch-v0",
        max_swing_time=0.62,
        preset=("realistic", "hard"),
        target_distance_range=(0.30, 0.40),
    )
    for seed in range(4):
        env.reset(seed=seed)
        terminated = False
        while not terminated:
            _, _, terminated, _, info = env.step(np.zeros(3))
            assert "release_time" in info, (seed, info["throw"], info["perturbation"])
            assert info["release_time"] < 0.62


def test_a_recurrent_policy_plays_matches_with_its_memory_reset_at_each(tmp_path):
    """learned_adaptive_lstm (sb3-contrib's RecurrentPPO): a tiny training past its first
    rollout (a gradient step), then held-out matches, with the LSTM state carried from throw
    to throw and reset at each match: a match played after another equals it played first."""
    method = METHODS["learned_adaptive_lstm"]
    spec = RunSpec("learned_adaptive_lstm", 0, 150, matches=1, throws=2, n_envs=1)
    config = dataclasses.replace(
        train_config(spec, tmp_path / spec.name), eval_freq=150, eval_episodes=1
    )
    record = train(config, argv=[])
    assert record.status == "finished"
    model = load_model(tmp_path / spec.name / "model.zip")
    assert type(model).__name__ == "RecurrentPPO" and model._n_updates > 0
    evaluation = evaluate_run(method, tmp_path / spec.name / "model.zip", 2, 3, ["realistic"])
    assert len(evaluation["realistic"]["error"]) == 2
    env = gym.make("ThrowArmMatch-v0", preset="realistic", throws=3, history=4)  # trained: 5
    play = _player(method, model, env, None)
    after_another = (play(7), play(8))[1]
    assert play(8) == after_another  # no memory carried over from match 7
