"""ThrowArm-v0 against the Gymnasium and SB3 contracts, and the physics of the release."""

import inspect
import re
import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import throw_env
from throw_env.throw_arm_v0 import THROWABLE_DISTANCE, ThrowArmEnv

G = 9.81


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


def test_gymnasium_check_env_passes_without_warnings():
    env = gym.make("ThrowArm-v0").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(ThrowArmEnv(), warn=True)


def test_make_by_module_path_in_a_fresh_process():
    code = (
        "import gymnasium as gym, sys\n"
        "env = gym.make('throw_env:ThrowArm-v0', preset='realistic')\n"
        "assert 'throw_env' in sys.modules\n"
        "print(env.reset(seed=0)[0].shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(12,)"


def test_dt_and_control_rate():
    env = gym.make("ThrowArm-v0").unwrapped
    assert env.dt == pytest.approx(env.model.opt.timestep * env.frame_skip)
    assert 1.0 / env.dt >= 200  # control rate
    assert 1.0 / env.model.opt.timestep >= 1000  # physics rate
    assert env.metadata["render_fps"] == round(1 / env.dt)


def _episode_digest(seed, preset="realistic"):
    env = gym.make("ThrowArm-v0", preset=preset)
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    parts = [obs.tobytes(), repr(sorted(info["perturbation"].items())).encode()]
    for k in range(400):
        a = rng.uniform(-0.2, 0.2, 3)
        a[2] = 1.0 if k > 40 else -1.0
        obs, reward, terminated, truncated, info = env.step(a)
        parts += [obs.tobytes(), np.float64(reward).tobytes()]
        parts += [repr(v).encode() for _, v in sorted(info.items())]
        if terminated or truncated:
            break
    import hashlib

    return hashlib.sha256(b"".join(parts)).hexdigest()


def test_same_seed_same_episode_also_in_a_fresh_process():
    here = _episode_digest(7)
    assert here == _episode_digest(7)
    code = (
        "import sys; sys.path.insert(0, 'tests')\n"
        "from test_env import _episode_digest\n"
        "print(_episode_digest(7))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == here


def test_different_seeds_give_different_targets_and_perturbations():
    env = gym.make("ThrowArm-v0", preset="realistic")
    draws = [env.reset(seed=s)[1] for s in range(5)]
    targets = {tuple(np.round(d["target"], 9)) for d in draws}
    masses = {d["perturbation"]["ball_mass_scale"] for d in draws}
    assert len(targets) == 5 and len(masses) == 5
    lo, hi = env.unwrapped.target_ranges
    for d in draws:
        assert lo[0] <= d["target"][0] <= lo[1] and hi[0] <= d["target"][1] <= hi[1]


def test_perturbations_reach_the_simulator_not_the_observation():
    env = gym.make("ThrowArm-v0", preset="realistic").unwrapped
    _, info = env.reset(seed=3)
    p = info["perturbation"]
    dof = env.model.joint("elbow").dofadr[0]
    assert env.model.dof_damping[dof] == pytest.approx(p["damping"][1])
    assert env.model.opt.density == pytest.approx(1.2)
    nominal = mujoco.MjModel.from_xml_path(env.fullpath)
    ball = nominal.body("ball").id
    assert env.model.body_mass[ball] == pytest.approx(
        nominal.body_mass[ball] * p["ball_mass_scale"]
    )
    assert env.observation_space.shape == (12,)
    _, info = env.reset(seed=4)  # a new draw starts again from the nominal values
    p = info["perturbation"]
    arm = [nominal.body("upper_arm").id, nominal.body("forearm").id]
    for i, body in enumerate(arm):
        scale = p["link_mass_scale"][i]
        assert env.model.body_mass[body] == pytest.approx(nominal.body_mass[body] * scale)
        np.testing.assert_allclose(env.model.body_inertia[body], nominal.body_inertia[body] * scale)
        assert env.model.body_ipos[body, 0] == pytest.approx(
            nominal.body_ipos[body, 0] + p["com_offset"][i]
        )
    assert env.model.body_mass[ball] == pytest.approx(
        nominal.body_mass[ball] * p["ball_mass_scale"]
    )
    env.reset(seed=5, options=None)
    nominal_env = gym.make("ThrowArm-v0").unwrapped
    nominal_env.reset(seed=5)
    np.testing.assert_array_equal(nominal_env.model.body_mass, nominal.body_mass)


def test_faithful_release_ball_moves_with_the_hand():
    """At release the ball's velocity equals the hand's within 1 %, its position within 1 mm.

    The arm follows joint-speed ramps with a PD law, fast swings like a throw's.
    """
    env = gym.make("ThrowArm-v0").unwrapped
    for rates in [(4.0, 1.0), (6.0, -2.0), (-5.0, -1.0)]:
        obs, _ = env.reset(seed=1, options={"target": (0.45, 0.15)})
        q0 = obs[:2].copy()
        for k in range(36):  # stop mid-swing, at 0.144 s of a 0.15 s ramp
            t = k * env.dt
            q_ref = q0 + np.array(rates) * min(t, 0.15)
            qd_ref = np.array(rates) * (t < 0.15)
            tau = 5.0 * (q_ref - obs[:2]) + 0.2 * (qd_ref - obs[2:4])
            obs, *_ = env.step(np.array([*(tau / env.torque_limit), -1.0]))
        ball_p, ball_v = env.ball_state()
        hand_p, hand_v = env.hand_state()
        assert np.linalg.norm(hand_v) > 0.5, hand_v  # a real swing, not a standstill
        assert np.linalg.norm(ball_v - hand_v) <= 0.01 * np.linalg.norm(hand_v)
        assert np.linalg.norm(ball_p - hand_p) <= 1e-3


def test_scripted_throw_lands_where_ballistics_says():
    """Nominal: the landing point agrees to 1 mm with drag-free ballistics from the logged
    release state, computed here independently of the env."""
    env = gym.make("ThrowArm-v0")
    for release_step, torques in [(60, (0.06, 0.02)), (45, (0.08, 0.0))]:
        _, _, infos, terminated = _swing_and_release(
            env, release_step=release_step, torques=torques
        )
        info = infos[-1]
        assert terminated and np.isfinite(info["landing_error"])
        (x0, z0), (vx, vz) = info["release_position"], info["release_velocity"]
        target_z = info["target"][1]
        apex = z0 + max(vz, 0.0) ** 2 / (2 * G)
        level = target_z if apex >= target_z else env.unwrapped.model.geom("ball").size[0]
        t = (vz + np.sqrt(vz**2 + 2 * G * (z0 - level))) / G
        expected = np.array([x0 + vx * t, level])
        assert np.linalg.norm(info["landing_point"] - expected) <= 1e-3
        err = np.linalg.norm(expected - info["target"])
        assert info["landing_error"] == pytest.approx(err, abs=1e-3)
        assert info["is_success"] == (info["landing_error"] <= 0.05)


def test_final_info_and_reward_terms():
    env = gym.make("ThrowArm-v0")
    _, rewards, infos, _ = _swing_and_release(env)
    for reward, info in zip(rewards, infos[1:], strict=True):
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert reward == pytest.approx(sum(terms))
    final = infos[-1]
    for key in (
        "target",
        "release_position",
        "release_velocity",
        "landing_point",
        "landing_error",
        "is_success",
        "release_time",
        "peak_torque",
    ):
        assert key in final
    assert final["reward_landing"] == pytest.approx(-10.0 * final["landing_error"])
    assert final["release_time"] == pytest.approx(60 * env.unwrapped.dt)


def test_no_release_is_truncated_with_a_penalty():
    env = gym.make("ThrowArm-v0")
    env.reset(seed=0)
    steps = 0
    while True:
        _, reward, terminated, truncated, info = env.step(np.array([0.0, 0.0, -1.0]))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 200
    assert info["reward_no_release"] == -10.0 and not info["is_success"]


def test_release_stays_released_and_flight_can_take_steps():
    env = gym.make("ThrowArm-v0", flight_in_one_step=False)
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


def test_nan_action_raises_naming_the_action():
    env = gym.make("ThrowArm-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action = \[nan, 0.0, 0.0\] is not finite"):
        env.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"expected \(3,\)"):
        env.step(np.zeros(2))


def test_action_outside_the_box_is_clipped():
    a = gym.make("ThrowArm-v0").unwrapped
    b = gym.make("ThrowArm-v0").unwrapped
    a.reset(seed=0)
    b.reset(seed=0)
    oa, *_ = a.step(np.array([5.0, -7.0, -3.0]))
    ob, *_ = b.step(np.array([1.0, -1.0, -1.0]))
    np.testing.assert_array_equal(oa, ob)


def test_unknown_preset_or_keyword_lists_the_valid_ones():
    with pytest.raises(
        ValueError,
        match=r"unknown preset 'windy'; valid presets: \['hard', 'nominal', 'realistic'\]",
    ):
        gym.make("ThrowArm-v0", preset="windy")
    with pytest.raises(
        ValueError, match=r"unknown keyword argument\(s\) \['gravity'\]; valid: .*preset"
    ):
        gym.make("ThrowArm-v0", gravity=3)
    with pytest.raises(ValueError, match=r"unknown perturbation 'wind'; valid perturbations"):
        gym.make("ThrowArm-v0", perturbations={"wind": (0, 1)})
    with pytest.raises(ValueError, match="scales must be > 0"):
        gym.make("ThrowArm-v0", perturbations={"ball_mass_scale": (0.0, 1.0)})


def test_user_ranges_override_the_preset():
    env = gym.make("ThrowArm-v0", preset="realistic", perturbations={"ball_mass_scale": 1.5})
    _, info = env.reset(seed=0)
    assert info["perturbation"]["ball_mass_scale"] == 1.5
    assert info["perturbation"]["delay_steps"] == 1  # the rest of the preset stays


def test_unthrowable_target_range_raises_naming_the_throwable_range():
    with pytest.raises(ValueError, match=r"throwable range is \[0.2, 0.575\] m"):
        gym.make("ThrowArm-v0", target_distance_range=(0.3, 2.0))
    env = gym.make("ThrowArm-v0")
    with pytest.raises(ValueError, match="not throwable"):
        env.reset(options={"target": (3.0, 0.1)})
    assert THROWABLE_DISTANCE[0] < THROWABLE_DISTANCE[1]


def test_unstable_simulation_truncates_with_a_flag():
    env = gym.make("ThrowArm-v0", perturbations={"damping": 1e5})
    env.reset(seed=0)
    for _ in range(200):
        obs, _, terminated, truncated, info = env.step(np.array([1.0, 1.0, -1.0]))
        if terminated or truncated:
            break
    assert truncated and info["unstable"]
    assert np.all(np.isfinite(obs))


def test_documented_defaults_are_the_code_defaults():
    doc = ThrowArmEnv.__doc__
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


def test_rgb_array_frame_is_rendered_headless():
    env = gym.make("ThrowArm-v0", render_mode="rgb_array", width=320, height=240)
    env.reset(seed=0)
    try:
        frame = env.render()
    except (ImportError, RuntimeError, AttributeError) as exc:
        if "egl" in str(exc).lower() or "gl" in type(exc).__module__.lower():
            pytest.skip(f"headless rendering unavailable here: {exc}")  # no Mesa EGL
        raise
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not blank
    env.close()


def test_runs_under_sb3_subproc_vec_env_and_gymnasium_async():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # Worker processes start fresh: the module-qualified id imports throw_env there.
    vec = make_vec_env("throw_env:ThrowArm-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    obs = vec.reset()
    for _ in range(5):
        obs, _, _, _ = vec.step(np.zeros((2, 3), dtype=np.float32))
    assert obs.shape == (2, 12)
    vec.close()
    envs = gym.make_vec("throw_env:ThrowArm-v0", num_envs=2, vectorization_mode="async")
    obs, _ = envs.reset(seed=0)
    obs, *_ = envs.step(np.zeros((2, 3), dtype=np.float32))
    assert obs.shape == (2, 12)
    envs.close()


def test_servo_model_limits_delays_and_noises_the_torque():
    env = gym.make("ThrowArm-v0").unwrapped
    stall, no_load = env.torque_limit[0], env.no_load_speed[0]
    low, high = env.available_torque(np.array([0.5 * no_load, -0.5 * no_load]))
    np.testing.assert_allclose(high, [0.5 * stall, stall])  # motoring falls, braking does not
    np.testing.assert_allclose(low, [-stall, -0.5 * stall])
    low, high = env.available_torque(np.array([2 * no_load, 0.0]))
    assert high[0] == 0.0 and low[0] == -stall
    # One step of delay: the first step applies zero torque, the second the first command.
    env = gym.make("ThrowArm-v0", perturbations={"delay_steps": 1}).unwrapped
    env.reset(seed=0)
    env.step(np.array([0.1, -0.1, -1.0]))
    np.testing.assert_array_equal(env.data.ctrl[:2], 0.0)
    env.step(np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(env.data.ctrl[:2], [0.1 * stall, -0.1 * stall])

    # Noise: zero-mean, with the drawn std, reproducible from the seed.
    # Noise, at a standstill (where the torque-speed limit does not bind): zero mean, the
    # drawn std, reproducible from the seed.
    def noise(seed):
        env = gym.make("ThrowArm-v0", perturbations={"torque_noise": 0.01}).unwrapped
        env.reset(seed=seed)
        command = np.array([0.4, -0.4])
        return np.array([env._servo_torque(command) - command for _ in range(2000)])

    n = noise(0)
    assert np.abs(n.mean(axis=0)).max() < 0.1 * 0.01 * stall
    np.testing.assert_allclose(n.std(axis=0), 0.01 * stall, rtol=0.1)
    np.testing.assert_array_equal(n, noise(0))
    # Saturation is counted: full torque at a standstill is fine, then the limit bites.
    env = gym.make("ThrowArm-v0").unwrapped
    env.reset(seed=0)
    for _ in range(30):
        *_, info = env.step(np.array([1.0, -1.0, -1.0]))
    assert env._saturated_steps > 0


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
    low, high = available_torque(qd, 8.3, 9.215)
    scalar = np.array([torque_bounds(float(w), 8.3, 9.215) for w in qd])
    np.testing.assert_array_equal(low, scalar[:, 0])
    np.testing.assert_array_equal(high, scalar[:, 1])
