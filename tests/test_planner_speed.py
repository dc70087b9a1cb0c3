"""The planner's fast paths return the plans of the straightforward formulas they replace: the
release search over every configuration and angle at once (with hopeless configurations
skipped), the vectorised trajectory sampling and the vectorised inverse dynamics, a trajectory's
segments built at once, the ball's flight written out, and the policy's table of references."""

import math

import gymnasium as gym
import numpy as np
import pytest

import throw_env
from baselines import flight
from baselines.dynamics import inverse_dynamics_batch, inverse_dynamics_terms
from baselines.planning import (
    ReleaseCorrection,
    ThrowPlanner,
    min_speed_angle,
    physics_of,
    projectile_speed,
)
from baselines.policy import _TIME, AnalyticThrowPolicy
from baselines.trajectory import quintic_coefficients
from throw_env import ballistics

gym.register_envs(throw_env)


def _reference_candidates(planner, target, q_start):
    """The release search as first written: every (configuration, angle) in full arrays."""
    target = np.asarray(target, float)
    dx = target[0] - planner._grid_p[:, 0]
    dz = target[1] - planner._grid_p[:, 1]
    if planner.mode == "fixed_angle":
        angles = np.full((len(dx), 1), float(planner.release_angle))
    elif planner.mode == "min_speed":
        angles = min_speed_angle(dx, dz)[:, None]
    else:
        angles = np.broadcast_to(planner._angle_grid, (len(dx), len(planner._angle_grid)))
    speed = projectile_speed(dx[:, None], dz[:, None], angles, planner.params.g)
    vel = np.stack([speed * np.cos(angles), speed * np.sin(angles)], axis=-1)
    jinv = planner._grid_jinv[:, None]
    qd = jinv[..., 0] * vel[..., 0:1] + jinv[..., 1] * vel[..., 1:2]
    util = np.max(np.abs(qd) / planner.limits.no_load_speed, axis=-1)
    lim, m = planner.limits, planner.joint_margin
    q_w = np.clip(
        planner._grid_q[:, None, :] - 0.5 * qd * planner.swing_time, lim.q_low + m, lim.q_high - m
    )
    peak = 1.875 * np.abs(q_w - q_start) / (planner.speed_fraction * lim.no_load_speed)
    windup = np.maximum(planner.windup_time, np.max(peak, axis=-1))
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(util) & (util <= planner.speed_fraction)
    ok &= windup + planner.swing_time <= planner.max_release_time + 1e-9
    objective = speed if planner.mode == "min_speed" else util
    idx = np.argwhere(ok)
    order = np.argsort(objective[ok], kind="stable")
    for i, k in idx[order]:
        yield float(objective[i, k]), int(i), float(angles[i, k]), float(speed[i, k])


def _describe(plan):
    return (
        plan.release_position.tolist(), plan.release_velocity.tolist(), plan.q_release.tolist(),
        plan.qd_release.tolist(), plan.release_time, plan.correction,
        [(k.t, k.q.tolist(), k.qd.tolist(), k.qdd.tolist()) for k in plan.trajectory.knots],
    )  # fmt: skip


@pytest.mark.parametrize(
    "mode, kwargs, n",
    [("least_effort", {}, 200), ("min_speed", {}, 30), ("fixed_angle", {"release_angle": 0.5}, 30)],
)
def test_the_fast_planner_returns_the_reference_plans(mode, kwargs, n):
    env = throw_env.ThrowArmEnv()
    fast = ThrowPlanner.from_env(env, mode=mode, **kwargs)
    slow = ThrowPlanner.from_env(env, mode=mode, **kwargs)
    slow._candidates = lambda target, q_start: _reference_candidates(slow, target, q_start)  # type: ignore[method-assign]
    home = physics_of(env).home_q
    rng = np.random.default_rng(1)
    planned = 0
    for k in range(n):
        target = np.array([rng.uniform(0.0, 0.8), rng.uniform(0.03, 0.6)])
        q0 = home + rng.uniform(-0.02, 0.02, 2)
        correction = None
        if k % 3 == 0:
            correction = ReleaseCorrection(
                1 + rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.016, 0.016)
            )
        results = []
        for planner in (fast, slow):
            try:
                results.append(_describe(planner.plan(target, q0, correction=correction)))
            except ValueError as exc:
                results.append(str(exc))
        assert results[0] == results[1], (target, q0)
        planned += not isinstance(results[0], str)
    assert planned > n // 4


def test_vectorised_sampling_and_inverse_dynamics_equal_the_scalar_forms():
    env = throw_env.ThrowArmEnv()
    planner = ThrowPlanner.from_env(env)
    plan = planner.plan(np.array([0.4, 0.2]), physics_of(env).home_q)
    traj = plan.trajectory
    times = np.concatenate([[-0.1], np.linspace(0.0, traj.end_time, 777), [traj.end_time + 0.1]])
    q, qd, qdd = traj.sample(times)
    for k, t in enumerate(times):
        ref = traj.evaluate(float(t))
        assert q[k].tolist() == ref[0] and qd[k].tolist() == ref[1] and qdd[k].tolist() == ref[2]
    tau = inverse_dynamics_batch(planner.params, q, qd, qdd)
    scalar = np.array(
        [inverse_dynamics_terms(planner.params, *q[k], *qd[k], *qdd[k]) for k in range(len(q))]
    )
    np.testing.assert_allclose(tau, scalar, rtol=1e-13, atol=1e-13)


def test_the_segments_quintics_at_once_equal_each_segments_own():
    env = throw_env.ThrowArmEnv()
    planner = ThrowPlanner.from_env(env)
    rng = np.random.default_rng(3)
    for _ in range(20):
        target = np.array([rng.uniform(0.2, 0.4), rng.uniform(0.05, 0.3)])
        traj = planner.plan(target, physics_of(env).home_q + rng.uniform(-0.02, 0.02, 2)).trajectory
        knots = traj.knots
        for c, a, b in zip(traj._coeff_array, knots, knots[1:], strict=False):
            own = quintic_coefficients(b.t - a.t, a.q, a.qd, a.qdd, b.q, b.qd, b.qdd)
            assert c.tobytes() == own.tobytes()
        # and one joint's segment on its own (scalar ends), as a late joint's swing is built
        a, b = knots[1], knots[2]
        for j in range(2):
            own = quintic_coefficients(
                b.t - a.t, a.q[j], a.qd[j], a.qdd[j], b.q[j], b.qd[j], b.qdd[j]
            )
            assert traj._coeff_array[1, :, j].tobytes() == own.tobytes()


def _reference_crossing(ball, position, velocity, spin, height):
    """BallFlight.crossing as first written: RK4 over a right-hand side function."""
    m, r = ball.mass, ball.radius
    area, volume = math.pi * r * r, 4.0 / 3.0 * math.pi * r**3
    kd = ball.density * ball.blunt_drag * area / m
    ks = 6.0 * math.pi * ball.viscosity * r / m
    kl = (ball.magnus - 0.5) * ball.density * volume / m
    kw = ball.density * ball.angular_drag * (8.0 * math.pi / 15.0) * r**5 / ball.inertia
    kv = 8.0 * math.pi * ball.viscosity * r**3 / ball.inertia

    def f(vx, vz, w):
        speed = math.sqrt(vx * vx + vz * vz)
        ax = -kd * speed * vx - ks * vx + kl * w * vz
        az = -ball.g - kd * speed * vz - ks * vz - kl * w * vx
        return ax, az, -kw * abs(w) * w - kv * w

    (x, z), (vx, vz), w = position, velocity, spin
    h, t = flight.STEP, 0.0
    for _ in range(int(flight.MAX_FLIGHT_TIME / h)):
        a1 = f(vx, vz, w)
        a2 = f(vx + 0.5 * h * a1[0], vz + 0.5 * h * a1[1], w + 0.5 * h * a1[2])
        a3 = f(vx + 0.5 * h * a2[0], vz + 0.5 * h * a2[1], w + 0.5 * h * a2[2])
        a4 = f(vx + h * a3[0], vz + h * a3[1], w + h * a3[2])
        x1 = x + h / 6.0 * (6.0 * vx + h * (a1[0] + a2[0] + a3[0]))
        z1 = z + h / 6.0 * (6.0 * vz + h * (a1[1] + a2[1] + a3[1]))
        vx1 = vx + h / 6.0 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
        vz1 = vz + h / 6.0 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
        w = w + h / 6.0 * (a1[2] + 2 * a2[2] + 2 * a3[2] + a4[2])
        if vz1 < 0.0 and z1 < height <= z:
            s = ballistics.hermite_root(z, vz, z1, vz1, h, height)
            xs = ballistics.hermite(x, vx, x1, vx1, h, s)
            return xs, t + s * h, (vx + s * (vx1 - vx), vz + s * (vz1 - vz))
        x, z, vx, vz, t = x1, z1, vx1, vz1, t + h
    return None


def test_the_written_out_flight_is_the_rk4_of_its_right_hand_side():
    ball = flight.BallFlight.from_mjmodel(throw_env.ThrowArmBasketEnv().physics.nominal_model)
    assert not ball.in_vacuum
    rng = np.random.default_rng(4)
    landed = 0
    for _ in range(40):
        args = (
            (rng.uniform(-0.1, 0.3), rng.uniform(0.1, 0.5)),
            (rng.uniform(0.5, 4.0), rng.uniform(-1.0, 4.0)),
            rng.uniform(-60.0, 60.0),
            rng.uniform(0.0, 0.6),
        )
        fast = ball.crossing(*args)
        assert fast == _reference_crossing(ball, *args)
        landed += fast is not None
    assert landed > 20


def test_the_policys_reference_table_is_the_env_clocks_and_the_plans():
    env = throw_env.ThrowArmEnv()
    policy = AnalyticThrowPolicy(env)
    obs, _ = env.reset(seed=5)
    episode = policy.start_episode(obs)
    # the clock as the env's advances: frame_skip additions of the timestep per control step
    physics = env.physics
    t, lead = 0.0, policy.feedforward_lead * policy.dt
    for k, time in enumerate(episode.reference_times.tolist()):
        assert time == t
        q, qd, _ = episode.plan.trajectory.evaluate(t)
        _, _, qdd = episode.plan.trajectory.evaluate(t + lead)
        assert episode.reference_table[k].tolist() == [q, qd, qdd]
        for _ in range(physics.frame_skip):
            t += float(physics.model.opt.timestep)
    # and they are the times the env's observations show, to the bit
    for k in range(1, len(episode.reference_times)):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            break
        assert obs[_TIME] == episode.reference_times[k]
    assert k > 100 and (terminated or truncated)
