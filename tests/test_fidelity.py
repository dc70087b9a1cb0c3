"""The simulator against its physical sources: the ball's drag, the servo at its supply voltage,
the reflected rotor inertia, the gripper's release through the bus, and swings that stay clear
of the straight-arm singularity."""

import itertools
import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import throw_env
from baselines.arm_params import ArmParams
from baselines.controllers import CARTESIAN_BLEND, CartesianFeedbackLinearization
from baselines.evaluation import rollout
from baselines.planning import ThrowPlanner, nominal_params_with_ball, physics_of
from baselines.policy import AnalyticThrowPolicy
from baselines.throwability import DEFAULT_REGION, ThrowableRegion
from throw_env.servo import torque_bounds
from throw_env.throw_arm_v0 import ThrowArmEnv

AIR_DENSITY = 1.2  # kg/m^3, the realistic preset's
TENNIS_BALL_CD = 0.507  # new tennis balls in free flight (Cross and Lindsey 2014)


def test_the_balls_drag_is_its_measured_drag_coefficient(mjmodel):
    """MuJoCo's ellipsoid drag has no 1/2: at 3 m/s the force equals 1/2 rho Cd A v^2 with the
    tennis ball's free-flight Cd, within 5 %."""
    model = mujoco.MjModel.from_xml_path(str(throw_env.MODEL_PATH))
    model.opt.density = AIR_DENSITY
    data = mujoco.MjData(model)
    grip = model.equality("grip").id
    data.eq_active[grip] = 0
    dof = model.joint("ball").dofadr[0]
    data.qvel[dof : dof + 3] = [3.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    radius = model.geom("ball").size[0]
    expected = 0.5 * AIR_DENSITY * TENNIS_BALL_CD * math.pi * radius**2 * 3.0**2
    drag = -data.qfrc_passive[dof]
    assert drag == pytest.approx(expected, rel=0.05)


def test_drag_alone_makes_the_drag_free_plan_land_a_little_short():
    """The baseline plans in vacuum: with air and nothing else every throw lands short. A tennis
    ball's drag decelerates it by ~0.02 v^2 m/s^2, so over these ~0.2 s flights the loss is
    well under 2 mm, ten times the nominal error (the sensitivity table in docs/results/)."""
    env = gym.make("ThrowArm-v0", perturbations={"air_density": AIR_DENSITY})
    policy = AnalyticThrowPolicy(env)
    for seed in range(5):
        throw = rollout(env, policy, seed)
        short = throw.target[0] - throw.landing_point[0]
        assert 5e-5 < short < 0.002, (seed, short)


def test_the_analytic_model_carries_the_rotor_inertia(mjmodel):
    params = ArmParams.from_mjmodel(mjmodel)
    armature = mjmodel.dof_armature[[mjmodel.joint(j).dofadr[0] for j in ("shoulder", "elbow")]]
    assert (params.Jr1, params.Jr2) == tuple(armature)
    # the rotor dominates the elbow's inertia: the forearm with the ball is 5-50 % of it (the
    # reason it must be modelled; the published analogues put it at 6e-3 to 2e-2 kg m^2)
    held = nominal_params_with_ball(gym.make("ThrowArm-v0"))
    assert 0.05 < (held.m2 * held.lc2**2 + held.I2) / params.Jr2 < 0.5
    assert 6e-3 <= params.Jr2 <= 2e-2


@pytest.mark.parametrize(
    "offset, stall, rpm",
    [(0.0, 6.9, 72), (-0.9, 6.4, 67), (2.8, 8.3, 88)],
    ids=["12V", "11.1V", "14.8V"],
)
def test_the_servo_follows_the_datasheet_at_its_supply_voltage(offset, stall, rpm):
    """ROBOTIS XW540-T140-R e-Manual: 6.9 N m and 72 rev/min at the recommended 12 V (the
    default), 6.4 / 67 at 11.1 V, 8.3 / 88 at 14.8 V."""
    env: Any = gym.make("ThrowArm-v0", perturbations={"supply_voltage_offset": offset}).unwrapped
    env.reset(seed=0)
    bus = env.physics.bus
    np.testing.assert_allclose(bus.stall_torque, stall, rtol=1e-4)
    np.testing.assert_allclose(bus.no_load_speed, rpm * 2 * math.pi / 60, rtol=1e-4)
    # the command scale is the model's (12 V): the joints get what the battery allows
    for _ in range(3):
        env.step(np.array([1.0, 1.0, -1.0]))
    assert env.physics.applied_torque[0] <= stall + 1e-9
    np.testing.assert_allclose(env.physics.torque_limit, 6.9)


def test_a_supply_outside_the_servos_input_range_is_refused():
    with pytest.raises(ValueError, match=r"outside the servo's input range \[10.0, 14.8\] V"):
        gym.make("ThrowArm-v0", perturbations={"supply_voltage_offset": (0.0, 4.0)})


def _scripted_throw(env, actions, release_step):
    env.reset(seed=1, options={"target": (0.40, 0.15)})
    for k, a in enumerate(actions):
        command = np.array([a[0], a[1], 1.0 if k >= release_step else -1.0])
        _, _, terminated, truncated, info = env.step(command)
        if terminated or truncated:
            return info
    raise AssertionError("no landing")


def test_a_delayed_release_lands_where_the_release_one_step_later_lands():
    """The release travels the bus with the torques: a throw on a bus of one step's delay is the
    same throw, step for step, as one without delay whose commands are one step later."""
    rng = np.random.default_rng(3)
    torques = np.clip(np.cumsum(rng.normal(0.0, 0.02, size=(120, 2)), axis=0), -0.2, 0.2)
    delayed = ThrowArmEnv(perturbations={"delay_steps": 1})
    direct = ThrowArmEnv()
    a = _scripted_throw(delayed, torques, release_step=70)
    b = _scripted_throw(direct, np.vstack([np.zeros((1, 2)), torques]), release_step=71)
    np.testing.assert_array_equal(a["landing_point"], b["landing_point"])
    assert a["release_time"] == b["release_time"] == pytest.approx(71 * delayed.dt)


@pytest.mark.parametrize("latency_ms", [0, 1, 3, 6])
def test_the_gripper_opens_its_latency_after_the_command_arrives(latency_ms):
    env = ThrowArmEnv(perturbations={"delay_steps": 1, "release_latency": latency_ms / 1000})
    torques = np.full((120, 2), 0.05)
    info = _scripted_throw(env, torques, release_step=60)
    arrival = 61 * env.dt  # one control step of bus delay
    assert info["release_time"] == pytest.approx(arrival + latency_ms / 1000, abs=1e-9)
    # the ball leaves with the hand's velocity at that instant, mid-step or not
    np.testing.assert_allclose(
        info["release_velocity"], info["hand_velocity_at_release"], rtol=0.01, atol=1e-3
    )


def test_the_jitter_is_drawn_per_throw_around_the_latency():
    env: Any = gym.make(
        "ThrowArm-v0", perturbations={"release_latency": 0.005, "release_jitter": 0.001}
    ).unwrapped
    delays = [(env.reset(seed=s), env.physics.release_delay)[1] for s in range(300)]
    assert np.mean(delays) == pytest.approx(0.005, abs=3e-4)
    assert np.std(delays) == pytest.approx(0.001, rel=0.2)


def _random_targets(n, seed):
    env: Any = gym.make("ThrowArm-v0")
    (x0, x1), (z0, z1) = env.unwrapped.target_ranges
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(x0, x1, n), rng.uniform(z0, z1, n)], axis=1)


def test_no_planned_swing_comes_within_the_singularity_margin():
    """Over 60 random targets and start poses: every joint stays its 0.15 rad margin inside
    its range all along the plan, so |sin q_elbow| >= sin 0.15 everywhere."""
    env = gym.make("ThrowArm-v0")
    planner = ThrowPlanner.from_env(env)
    home = physics_of(env).home_q
    rng = np.random.default_rng(0)
    margin = planner.joint_margin
    for target in _random_targets(60, seed=1):
        q0 = home + rng.uniform(-0.02, 0.02, 2)
        plan = planner.plan(target, q0)
        times = np.arange(0.0, plan.trajectory.end_time, 0.001)
        q, qd, _ = plan.trajectory.sample(times)
        assert q[:, 1].min() >= margin - 1e-9
        assert np.abs(np.sin(q[:, 1])).min() >= math.sin(margin) - 1e-9
        # each joint's swing (wind-up to release) is monotone: no swing back toward a limit
        swing = (times >= plan.trajectory.knots[1].t) & (times <= plan.release_time)
        for j in range(2):
            assert np.all(qd[swing, j] * np.sign(plan.qd_release[j]) >= -1e-9)


@pytest.mark.parametrize("controller", ["joint", "cartesian"])
def test_no_simulated_swing_comes_within_the_singularity_margin(controller):
    """Simulated on the realistic preset over 60 episodes: the elbow stays clear of the
    singularity (within tracking error of the plan's margin), and the Cartesian controller never
    has to hand over to the joint law there (its hand-over at the servo's limit is another
    matter)."""
    env = gym.make("ThrowArm-v0", preset="realistic")
    policy = AnalyticThrowPolicy(env, controller=controller)
    for seed in range(60):
        obs, _ = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                break
        # the plan keeps 0.15 rad; tracking a robot whose rotor inertia is 0.55-1.8 times the
        # model's costs the joint law up to 0.02 rad and the Cartesian law, which holds the hand
        # and not the elbow, up to 0.04: still clear of the hand-over (asin 0.10 = 0.100)
        margin = {"joint": 0.13, "cartesian": 0.11}[controller]
        assert info["min_elbow_angle"] >= margin, (seed, info["min_elbow_angle"])
        assert policy.episode().controller_blend_steps == 0


def test_the_cartesian_controllers_hand_over_is_smooth():
    """Across the blend band the commanded torque changes continuously with the elbow angle."""
    params = nominal_params_with_ball(gym.make("ThrowArm-v0"))
    controller = CartesianFeedbackLinearization(params)
    low, high = CARTESIAN_BLEND
    q2s = np.linspace(math.asin(low) - 0.02, math.asin(high) + 0.02, 2001)
    q_d, qd_d, qdd_d = [-0.9, 0.2], [2.0, -1.0], [10.0, 5.0]
    taus = np.array([controller([-0.9, q2], [2.0, -1.0], q_d, qd_d, qdd_d) for q2 in q2s])
    steps = np.abs(np.diff(taus, axis=0)).max()
    typical = np.abs(np.diff(taus[:100], axis=0)).max() + 1e-12
    assert steps < 50 * typical  # no jump: the largest step is of the size of the smooth ones
    assert controller.cartesian_weight(math.asin(low) - 0.01) == 0.0
    assert controller.cartesian_weight(math.asin(high) + 0.01) == 1.0


def test_the_shipped_region_is_this_planners_and_right_where_sampled():
    env = gym.make("ThrowArm-v0")
    planner = ThrowPlanner.from_env(env)
    assert planner.region is not None, (
        "the shipped map is stale: python scripts/throwability_map.py"
    )
    region = ThrowableRegion.load(DEFAULT_REGION)
    home = physics_of(env).home_q
    rng = np.random.default_rng(5)
    nodes = [(i, j) for i in range(len(region.zs)) for j in range(len(region.xs))]
    for k in rng.choice(len(nodes), 40, replace=False):
        i, j = nodes[k]
        try:
            planner.plan(np.array([region.xs[j], region.zs[i]]), home)
            planned = True
        except ValueError:
            planned = False
        assert planned == region.mask[i, j], (region.xs[j], region.zs[i])


def test_the_default_target_ranges_plan_at_every_corner_under_reset_noise():
    env: Any = gym.make("ThrowArm-v0")
    planner = ThrowPlanner.from_env(env)
    x_range, z_range = env.unwrapped.target_ranges
    assert planner.region is not None and planner.region.covers(x_range, z_range)
    noise = env.unwrapped.reset_noise_scale
    home = physics_of(env).home_q
    for target in itertools.product(x_range, z_range):
        for dq in itertools.product((-noise, noise), repeat=2):
            planner.plan(np.array(target), home + np.array(dq))


def test_a_policy_refuses_target_ranges_beyond_the_region():
    env = gym.make("ThrowArm-v0", target_distance_range=(0.30, 0.70))
    with pytest.raises(ValueError, match="beyond where the arm can throw"):
        AnalyticThrowPolicy(env)


def test_the_cartesian_controller_hands_over_to_the_joint_law_only_where_the_servo_cannot_follow():
    """With the servo's limit the Cartesian torque is unchanged where it fits; where it does not,
    the torque is on the segment from the joint law's torque to it, inside the limit whenever
    some point of that segment is, with the largest Cartesian share that is."""
    params = nominal_params_with_ball(gym.make("ThrowArm-v0"))
    servo = (6.9, 6.9, 7.54, 7.54)
    plain = CartesianFeedbackLinearization(params)
    limited = CartesianFeedbackLinearization(params, servo=servo)
    joint = limited._fallback
    rng = np.random.default_rng(0)
    handed_over = 0
    for _ in range(400):
        q = rng.uniform([-1.5, 0.12], [1.0, 2.5])
        qd = rng.uniform(-6, 6, 2)
        q_d, qd_d = q + rng.uniform(-0.1, 0.1, 2), qd + rng.uniform(-2, 2, 2)
        qdd_d = rng.uniform(-80, 80, 2)
        tau_c = plain(q, qd, q_d, qd_d, qdd_d)
        tau = limited(q, qd, q_d, qd_d, qdd_d)
        bounds = [torque_bounds(float(qd[j]), servo[j], servo[2 + j]) for j in range(2)]
        fits = [lo - 1e-9 <= t <= hi + 1e-9 for t, (lo, hi) in zip(tau, bounds, strict=True)]
        if all(lo <= t <= hi for t, (lo, hi) in zip(tau_c, bounds, strict=True)):
            np.testing.assert_array_equal(tau, tau_c)
            assert limited.servo_share == 1.0
            continue
        handed_over += 1
        tau_j = joint(q, qd, q_d, qd_d, qdd_d)
        share = limited.servo_share
        assert 0.0 <= share < 1.0
        np.testing.assert_allclose(tau, tau_j + share * (tau_c - tau_j), atol=1e-9)
        shares = np.linspace(0.0, 1.0, 201)
        feasible = [
            s
            for s in shares
            if all(
                lo - 1e-9 <= t <= hi + 1e-9
                for t, (lo, hi) in zip(tau_j + s * (tau_c - tau_j), bounds, strict=True)
            )
        ]
        if feasible:
            assert all(fits) and share >= max(feasible) - 1e-9
    assert handed_over > 20  # the draw does reach beyond the servo


def test_the_cartesian_controller_keeps_the_swing_on_robots_with_a_heavy_elbow_rotor():
    """On the hard basket (elbow rotors up to 3.2 times the model's), the Cartesian law alone
    loses whole swings: its torque beyond the servo's, clipped joint by joint, drives the
    shoulder backwards and the ball falls half a metre short (10 of these 40 throws, 55 %
    scored). Handing over to the joint law where the servo cannot follow, none falls short
    (90 % scored; the joint law 97.5 %)."""
    env = gym.make("ThrowArmBasket-v0", preset="hard")
    policy = AnalyticThrowPolicy(env, controller="cartesian", drag_aware=True)
    throws = [rollout(env, policy, seed) for seed in range(40)]
    assert not [t.seed for t in throws if t.outcome == "short"]
    assert sum(t.is_success for t in throws) >= 32
