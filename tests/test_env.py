"""ThrowArm-v0 against the Gymnasium and SB3 contracts, and the physics of the release."""

import copy
import hashlib
import inspect
import pickle
import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.mujoco.utils import check_mujoco_reset_state
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.utils.env_match import check_environments_match

import throw_env
from throw_env.throw_arm_v0 import ThrowArmEnv

G = 9.81
TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent


def _swing_and_release(env, seed=0, target=(0.45, 0.15), release_step=60, torques=(0.06, 0.02)):
    """A scripted throw: constant normalised torques, release at ``release_step``."""
    obs, info = env.reset(seed=seed, options={"target": target})
    infos, rewards, observations = [info], [], [obs]
    for k in range(1000):
        a = np.array([torques[0], torques[1], 1.0 if k >= release_step else -1.0])
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            return observations, rewards, infos, terminated
    raise AssertionError("episode did not end")


@pytest.mark.parametrize("env_id", ["ThrowArm-v0", "ThrowArmBasket-v0"])
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)


@pytest.mark.parametrize("preset", ["nominal", "realistic"])
def test_reset_restores_the_whole_state(preset):
    """Gymnasium's check: a reset after a step gives the state of the first reset (the model
    is rewritten at every reset, so this is not a given)."""
    env: Any = gym.make("ThrowArm-v0", preset=preset).unwrapped
    check_mujoco_reset_state(env)


def test_make_by_module_path_in_a_fresh_process():
    code = (
        "import gymnasium as gym, sys\n"
        "env = gym.make('throw_env:ThrowArm-v0', preset='realistic')\n"
        "assert 'throw_env' in sys.modules\n"
        "print(env.reset(seed=0)[0].shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(12,)"


def _episode_digest(seed, preset="realistic"):
    env = gym.make("ThrowArm-v0", preset=preset)
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    parts = [obs.tobytes(), repr(sorted(info["perturbation"].items())).encode()]
    for k in range(400):
        a = rng.uniform(-0.2, 0.2, 3)
        a[2] = 1.0 if k > 40 else -1.0
        obs, reward, terminated, truncated, info = env.step(a)
        parts += [obs.tobytes(), np.float64(reward).tobytes()]
        parts += [repr(v).encode() for _, v in sorted(info.items())]
        if terminated or truncated:
            break
    return hashlib.sha256(b"".join(parts)).hexdigest()


def test_same_seed_same_episode_also_in_a_fresh_process():
    here = _episode_digest(7)
    assert here == _episode_digest(7)
    code = (
        f"import sys; sys.path.insert(0, {str(TESTS)!r})\n"
        "from test_env import _episode_digest\n"
        "print(_episode_digest(7))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == here


def test_different_seeds_give_different_targets_and_perturbations():
    env: Any = gym.make("ThrowArm-v0", preset="realistic")
    draws = [env.reset(seed=s)[1] for s in range(5)]
    targets = {tuple(np.round(d["target"], 9)) for d in draws}
    masses = {d["perturbation"]["ball_mass_scale"] for d in draws}
    assert len(targets) == 5 and len(masses) == 5
    (x_lo, x_hi), (z_lo, z_hi) = env.unwrapped.target_ranges
    for d in draws:
        assert x_lo <= d["target"][0] <= x_hi and z_lo <= d["target"][1] <= z_hi


def test_perturbations_reach_the_simulator_not_the_observation():
    env: Any = gym.make("ThrowArm-v0", preset="realistic").unwrapped
    nominal = env.physics.nominal_model
    ball = nominal.body("ball").id
    arm = [nominal.body("upper_arm").id, nominal.body("forearm").id]
    dof = env.model.joint("elbow").dofadr[0]
    for seed in (3, 4):  # a new draw starts again from the nominal values
        _, info = env.reset(seed=seed)
        p = info["perturbation"]
        assert env.model.dof_damping[dof] == pytest.approx(p["damping"][1])
        assert env.model.opt.density == pytest.approx(1.2)
        assert env.model.body_mass[ball] == pytest.approx(
            nominal.body_mass[ball] * p["ball_mass_scale"]
        )
        for i, body in enumerate(arm):
            scale = p["link_mass_scale"][i]
            assert env.model.body_mass[body] == pytest.approx(nominal.body_mass[body] * scale)
            np.testing.assert_allclose(
                env.model.body_inertia[body], nominal.body_inertia[body] * scale
            )
            assert env.model.body_ipos[body, 0] == pytest.approx(
                nominal.body_ipos[body, 0] + p["com_offset"][i]
            )
    assert env.observation_space.shape == (12,)
    # the nominal copy that the controller reads is the compiled file, untouched
    fresh = mujoco.MjModel.from_xml_path(env.fullpath)
    np.testing.assert_array_equal(nominal.body_mass, fresh.body_mass)


def test_faithful_release_ball_moves_with_the_hand():
    """At release the ball's velocity equals the hand's within 1 %, its position within 1 mm.

    The arm follows joint-speed ramps with a PD law, fast swings like a throw's.
    """
    env: Any = gym.make("ThrowArm-v0").unwrapped
    physics = env.physics
    for rates in [(4.0, 1.0), (6.0, -2.0), (-5.0, -1.0)]:
        obs, _ = env.reset(seed=1, options={"target": (0.45, 0.15)})
        q0 = obs[:2].copy()
        for k in range(36):  # stop mid-swing, at 0.144 s of a 0.15 s ramp
            t = k * env.dt
            q_ref = q0 + np.array(rates) * min(t, 0.15)
            qd_ref = np.array(rates) * (t < 0.15)
            tau = 5.0 * (q_ref - obs[:2]) + 0.2 * (qd_ref - obs[2:4])
            obs, *_ = env.step(np.array([*(tau / physics.torque_limit), -1.0]))
        ball_p, ball_v = physics.ball_state()
        hand_p, hand_v = physics.hand_state()
        assert np.linalg.norm(hand_v) > 0.5, hand_v  # a real swing, not a standstill
        assert np.linalg.norm(ball_v - hand_v) <= 0.01 * np.linalg.norm(hand_v)
        assert np.linalg.norm(ball_p - hand_p) <= 1e-3


def test_scripted_throw_lands_where_ballistics_says():
    """Nominal: the landing point agrees to 1 mm with drag-free ballistics from the logged
    release state, computed here independently of the env."""
    env: Any = gym.make("ThrowArm-v0")
    for release_step, torques in [(60, (0.06, 0.02)), (45, (0.08, 0.0))]:
        _, _, infos, terminated = _swing_and_release(
            env, release_step=release_step, torques=torques
        )
        info = infos[-1]
        assert terminated and np.isfinite(info["landing_error"])
        (x0, z0), (vx, vz) = info["release_position"], info["release_velocity"]
        target_z = info["target"][1]
        apex = z0 + max(vz, 0.0) ** 2 / (2 * G)
        level = target_z if apex >= target_z else env.unwrapped.physics.ball_radius
        t = (vz + np.sqrt(vz**2 + 2 * G * (z0 - level))) / G
        expected = np.array([x0 + vx * t, level])
        assert np.linalg.norm(info["landing_point"] - expected) <= 1e-3
        err = np.linalg.norm(expected - info["target"])
        assert info["landing_error"] == pytest.approx(err, abs=1e-3)
        assert info["is_success"] == (info["landing_error"] <= 0.05)


def test_final_info_and_reward_terms():
    env: Any = gym.make("ThrowArm-v0")
    _, rewards, infos, _ = _swing_and_release(env)
    for reward, info in zip(rewards, infos[1:], strict=True):
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert reward == pytest.approx(sum(terms))
    final = infos[-1]
    assert final["reward_landing"] == pytest.approx(-10.0 * final["landing_error"])
    assert final["release_time"] == pytest.approx(60 * env.unwrapped.dt)
    flight = final["flight"]
    np.testing.assert_array_equal(flight.points[-1], final["landing_point"])
    assert flight.times[0] == final["release_time"] and np.all(np.diff(flight.times) > 0)
    np.testing.assert_allclose(flight.points[0], final["release_position"])


def test_two_identical_no_release_episodes_compare_equal():
    """No NaN placeholders: Gymnasium's data_equivalence calls the final infos equal, and
    check_environments_match passes over random actions (releases and landings included)."""
    finals = []
    for _ in range(2):
        env = gym.make("ThrowArm-v0")
        env.reset(seed=0)
        while True:
            _, _, terminated, truncated, info = env.step(np.array([0.0, 0.0, -1.0]))
            if terminated or truncated:
                finals.append(info)
                break
    assert "release_time" not in finals[0] and "landing_point" not in finals[0]
    assert data_equivalence(finals[0], finals[1])
    check_environments_match(gym.make("ThrowArm-v0"), gym.make("ThrowArm-v0"), num_steps=300)


def test_no_release_is_truncated_with_a_penalty_at_the_registered_horizon():
    env: Any = gym.make("ThrowArm-v0")
    assert env.spec.max_episode_steps == env.unwrapped.horizon == 200
    env.reset(seed=0)
    steps = 0
    while True:
        _, reward, terminated, truncated, info = env.step(np.array([0.0, 0.0, -1.0]))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 200
    assert info["reward_no_release"] == -10.0 and not info["is_success"]


def test_an_env_longer_than_its_registered_time_limit_says_what_to_pass():
    env: Any = gym.make("ThrowArm-v0", flight_in_one_step=False)
    assert env.unwrapped.horizon == 950
    with pytest.warns(UserWarning, match="pass max_episode_steps=950 to gym.make"):
        env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=1)  # once
        ThrowArmEnv(flight_in_one_step=False).reset(seed=0)  # no TimeLimit: nothing to say


def test_a_time_limit_passed_to_make_that_covers_the_episodes_does_not_warn():
    """The check reads the TimeLimit gym.make applied (max_episode_steps, else the
    registered one), not the registry."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("ThrowArm-v0", frame_skip=1, max_episode_steps=800)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        gym.make("agents:ThrowArmResidual-v0", frame_skip=1, max_episode_steps=800).reset(seed=0)
    short = gym.make("ThrowArm-v0", frame_skip=1, max_episode_steps=500)
    with pytest.warns(UserWarning, match=r"TimeLimit of 500 steps.*max_episode_steps=800"):
        short.reset(seed=0)
    registered = gym.make("agents:ThrowArmResidual-v0", frame_skip=2)
    with pytest.warns(UserWarning, match=r"TimeLimit of 200 steps.*max_episode_steps=400"):
        registered.reset(seed=0)


@pytest.mark.parametrize("frame_skip", [1, 2, 3])
def test_gymnasium_frame_skip_check_passes(frame_skip):
    """Gymnasium's own ``test_frame_skip`` (tests/envs/mujoco/test_mujoco_v5.py): make with
    another frame_skip, run the checker on the unwrapped env, no warning at all."""
    env = gym.make("ThrowArm-v0", frame_skip=frame_skip)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
        env.close()
    assert [str(w.message) for w in caught] == []


def test_the_match_has_a_time_limit_covering_its_longest_match():
    import agents
    from agents.match import ThrowArmMatchEnv

    gym.register_envs(agents)
    env: Any = gym.make("ThrowArmMatch-v0", throws=2)
    assert env.spec.max_episode_steps == agents.MAX_THROWS
    timed = gym.wrappers.TimeAwareObservation(env)
    obs, _ = timed.reset(seed=0)
    assert obs.shape == (env.observation_space.shape[0] + 1,)
    _, _, terminated, truncated, _ = timed.step(np.zeros(3))
    _, _, terminated, truncated, _ = timed.step(np.zeros(3))
    assert terminated and not truncated  # the match ended by itself, not by the limit
    with pytest.raises(ValueError, match=f"throws = {agents.MAX_THROWS + 1}: must be <= "):
        ThrowArmMatchEnv(throws=agents.MAX_THROWS + 1)


@pytest.mark.parametrize(
    "env_id",
    [
        "ThrowArmResidual-v0",
        "ThrowArmReleaseResidual-v0",
        "ThrowArmBasketResidual-v0",
        "ThrowArmBasketReleaseResidual-v0",
    ],
)
def test_residual_envs_take_their_base_envs_render_modes(env_id):
    import agents

    gym.register_envs(agents)
    env = gym.make(env_id, render_mode="rgb_array_list", width=64, height=48)
    env.reset(seed=0)
    env.step(env.action_space.sample() * 0)
    frames: Any = env.render()
    assert len(frames) >= 1 and frames[-1].shape == (48, 64, 3)
    env.close()


def test_envs_are_registered_by_gym_register_envs_not_by_unused_imports():
    """``gym.register_envs(pkg)`` says why a package is imported; an ``import pkg  # noqa:
    F401`` hides it. ``gym.make("throw_env:...")`` still imports the package by itself."""
    pending = {"agents/record.py"}
    found = []
    for path in sorted(ROOT.glob("*/*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel.split("/")[0] in (".venv", "build") or rel in pending:
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if re.match(r"\s*import (agents|throw_env)\s+# noqa: F401", line):
                found.append(f"{rel}:{n}")
    assert found == []
    code = (
        "import gymnasium as gym\n"
        "gym.make('throw_env:ThrowArm-v0').reset(seed=0)\n"
        "gym.make('agents:ThrowArmMatch-v0', throws=1).reset(seed=0)\n"
        "print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "ok", out.stderr


def test_time_aware_observation_and_a_pickled_wrapper_stack():
    env = gym.wrappers.TimeAwareObservation(gym.make("ThrowArm-v0"))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (13,)
    assert env.spec is not None
    rebuilt = gym.make(env.spec)  # the stack, from its spec
    np.testing.assert_array_equal(rebuilt.reset(seed=0)[0], obs)
    plain = gym.make("ThrowArm-v0")
    again = pickle.loads(pickle.dumps(plain))
    assert again.spec.max_episode_steps == 200
    np.testing.assert_array_equal(again.reset(seed=0)[0], plain.reset(seed=0)[0])


def test_release_stays_released_and_flight_can_take_steps():
    env = ThrowArmEnv(flight_in_one_step=False)
    env.reset(seed=0, options={"target": (0.45, 0.15)})
    for _ in range(50):
        env.step(np.array([0.06, 0.02, -1.0]))
    obs, *_ = env.step(np.array([0.0, 0.0, 1.0]))
    assert obs[11] == 1.0
    obs, _, terminated, _, _ = env.step(np.array([0.0, 0.0, -1.0]))  # cannot re-grip
    assert obs[11] == 1.0 and not terminated
    steps = 0
    while not terminated:
        obs, _, terminated, truncated, info = env.step(np.array([0.0, 0.0, -1.0]))
        steps += 1
        assert not truncated
    assert steps > 10 and np.isfinite(info["landing_error"])


def test_stepped_and_one_step_flights_are_the_same_flight():
    """The flight that the releasing step simulates inside equals the one stepped through."""
    results = []
    for one_step in (True, False):
        env = ThrowArmEnv(flight_in_one_step=one_step)
        _, _, infos, _ = _swing_and_release(env)
        results.append(infos[-1])
    np.testing.assert_allclose(results[0]["landing_point"], results[1]["landing_point"], atol=1e-9)
    np.testing.assert_allclose(results[0]["flight"].points, results[1]["flight"].points, atol=1e-9)


def test_unstable_simulation_truncates_with_a_flag():
    env: Any = gym.make("ThrowArm-v0")
    env.reset(seed=0)
    # beyond the perturbations' domain (which refuses it): written into the live model
    env.unwrapped.model.dof_damping[:] = 1e5
    for _ in range(200):
        obs, _, terminated, truncated, info = env.step(np.array([1.0, 1.0, -1.0]))
        if terminated or truncated:
            break
    assert truncated and info["unstable"]
    assert np.all(np.isfinite(obs))


def test_documented_defaults_are_the_code_defaults():
    doc = ThrowArmEnv.__doc__ or ""
    rows = re.findall(r"^\s*\| `(\w+)`\s*\|[^|]*\|\s*([^|]+?)\s*\|", doc, flags=re.M)
    documented = {name: default.strip("` ") for name, default in rows}
    signature = inspect.signature(ThrowArmEnv.__init__).parameters
    assert len(documented) >= 14
    for name, text in documented.items():
        default = signature[name].default
        if name == "xml_file":
            assert default == str(throw_env.MODEL_PATH)
            continue
        expected = eval(text, {})  # the docstring's literal, e.g. "(0.30, 0.55)" or "None"
        assert default == expected, f"{name}: documented {text}, code {default!r}"


def _render_or_skip(env):
    try:
        return env.render()
    except (ImportError, RuntimeError, AttributeError) as exc:
        if "egl" in str(exc).lower() or "gl" in type(exc).__module__.lower():
            pytest.skip(f"headless rendering unavailable here: {exc}")  # no Mesa EGL
        raise


def test_rendering_modes_and_gymnasium_mujoco_keywords():
    env = gym.make("ThrowArm-v0", render_mode="rgb_array", width=320, height=240)
    env.reset(seed=0)
    frame = _render_or_skip(env)
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not blank
    env.close()
    env = gym.make(
        "ThrowArm-v0",
        render_mode="rgbd_tuple",
        width=160,
        height=120,
        camera_id=0,
        max_geom=500,
        visual_options={mujoco.mjtVisFlag.mjVIS_CONTACTPOINT: True},
        default_camera_config={"distance": 2.0},
    )
    env.reset(seed=0)
    rgb, depth = _render_or_skip(env)
    assert rgb.shape == (120, 160, 3) and depth.shape == (120, 160)
    env.close()


def test_runs_under_sb3_subproc_vec_env_and_gymnasium_async():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # Worker processes start fresh: the module-qualified id imports throw_env there.
    vec = make_vec_env("throw_env:ThrowArm-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    obs: Any = vec.reset()
    for _ in range(5):
        obs, _, _, _ = vec.step(np.zeros((2, 3), dtype=np.float32))
    assert obs.shape == (2, 12)
    vec.close()
    envs = gym.make_vec("throw_env:ThrowArm-v0", num_envs=2, vectorization_mode="async")
    obs, _ = envs.reset(seed=0)
    obs, *_ = envs.step(np.zeros((2, 3), dtype=np.float32))
    assert obs.shape == (2, 12)
    envs.close()


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
@pytest.mark.parametrize("env_id", ["ThrowArm-v0", "ThrowArmResidual-v0"])
def test_a_copy_made_mid_episode_continues_it_identically(how, env_id):
    import agents

    gym.register_envs(agents)
    env: Any = gym.make(env_id, preset="realistic")
    env.reset(seed=3)
    n_actions = env.action_space.shape[0]
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.1, 0.1, size=(300, n_actions))
    if n_actions == 3:
        actions[:, 2] = np.where(np.arange(300) > 60, 1.0, -1.0)
    for a in actions[:30]:
        env.step(a)
    twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    for a in actions[30:]:
        out_a, out_b = env.step(a), twin.step(a)
        assert data_equivalence(out_a, out_b, exact=True)
        if out_a[2] or out_a[3]:
            break
    assert out_a[2], "the episode should have landed"


def test_servo_bus_delays_noises_and_limits_the_torque():
    env: Any = gym.make("ThrowArm-v0").unwrapped
    physics = env.physics
    stall, no_load = physics.torque_limit[0], physics.no_load_speed[0]
    low, high = physics.available_torque(np.array([0.5 * no_load, -0.5 * no_load]))
    np.testing.assert_allclose(high, [0.5 * stall, stall])  # motoring falls, braking does not
    np.testing.assert_allclose(low, [-stall, -0.5 * stall])
    low, high = physics.available_torque(np.array([2 * no_load, 0.0]))
    assert high[0] == 0.0 and low[0] == -stall
    # One step of delay: the first step applies zero torque, the second the first command.
    env = gym.make("ThrowArm-v0", perturbations={"delay_steps": 1}).unwrapped
    env.reset(seed=0)
    env.step(np.array([0.1, -0.1, -1.0]))
    np.testing.assert_array_equal(env.physics.applied_torque, 0.0)
    env.step(np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(env.physics.applied_torque, [0.1 * stall, -0.1 * stall])

    # Noise, at a standstill (where the torque-speed limit does not bind): zero mean, the
    # drawn std, reproducible from the seed.
    def noise(seed):
        env: Any = gym.make("ThrowArm-v0", perturbations={"torque_noise": 0.01}).unwrapped
        env.reset(seed=seed)
        command = np.array([0.4, -0.4])
        qd = np.zeros(2)
        return np.array(
            [
                env.physics.bus.transmit(command, False, qd, env.np_random)[0] - command
                for _ in range(2000)
            ]
        )

    n = noise(0)
    assert np.abs(n.mean(axis=0)).max() < 0.1 * 0.01 * stall
    np.testing.assert_allclose(n.std(axis=0), 0.01 * stall, rtol=0.1)
    np.testing.assert_array_equal(n, noise(0))
    # Saturation is counted: full torque at a standstill is fine, then the limit bites.
    env = gym.make("ThrowArm-v0")
    env.reset(seed=0)
    for _ in range(200):
        *_, terminated, truncated, info = env.step(np.array([1.0, -1.0, -1.0]))
        if terminated or truncated:
            break
    assert info["saturated_steps"] > 0


def test_a_delay_range_does_not_shift_the_target_draws():
    fixed = gym.make("ThrowArm-v0", perturbations={"delay_steps": 1})
    ranged = gym.make("ThrowArm-v0", perturbations={"delay_steps": (0, 2)})
    for seed in range(5):
        np.testing.assert_array_equal(
            fixed.reset(seed=seed)[1]["target"], ranged.reset(seed=seed)[1]["target"]
        )


def test_array_and_scalar_servo_limits_are_the_same_formula():
    from throw_env.servo import available_torque, torque_bounds

    qd = np.linspace(-12.0, 12.0, 481)
    low, high = available_torque(qd, 6.9, 7.54)
    scalar = np.array([torque_bounds(float(w), 6.9, 7.54) for w in qd])
    np.testing.assert_array_equal(low, scalar[:, 0])
    np.testing.assert_array_equal(high, scalar[:, 1])


def test_the_batched_torque_clip_is_the_per_arm_clip_to_the_bit():
    from throw_env.servo import clip_torque_pair, clip_torques

    rng = np.random.default_rng(3)
    n = 400
    tau = rng.uniform(-9.0, 9.0, (n, 2))
    qd = rng.uniform(-10.0, 10.0, (n, 2))
    stall = np.repeat(rng.uniform(5.0, 8.0, (n, 1)), 2, axis=1)
    no_load = np.repeat(rng.uniform(6.0, 9.0, (n, 1)), 2, axis=1)
    clipped, any_clipped = clip_torques(tau, qd, stall, no_load)
    rows = [clip_torque_pair(*tau[i], *qd[i], *stall[i], *no_load[i]) for i in range(n)]
    np.testing.assert_array_equal(clipped, [(t1, t2) for t1, t2, _ in rows])
    np.testing.assert_array_equal(any_clipped, [c for _, _, c in rows])
    assert 0 < any_clipped.sum() < n  # both kinds of row were seen
