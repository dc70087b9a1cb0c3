"""Properties of the analytic model that hold for any physical parameters (hypothesis)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines import dynamics, kinematics
from baselines.arm_params import ArmParams

angles = st.floats(-math.pi, math.pi)
speeds = st.floats(-20.0, 20.0)


@st.composite
def arm_params(draw) -> ArmParams:
    """Physical arms: inertias between a thin rod's 1/12 m l^2 and a tenth of it."""
    l1 = draw(st.floats(0.05, 1.0))
    l2 = draw(st.floats(0.05, 1.0))
    m1 = draw(st.floats(0.05, 5.0))
    m2 = draw(st.floats(0.05, 5.0))
    return ArmParams(
        l1=l1,
        l2=l2,
        m1=m1,
        m2=m2,
        lc1=draw(st.floats(0.0, 1.0)) * l1,
        lc2=draw(st.floats(0.0, 1.0)) * l2,
        I1=draw(st.floats(0.1, 1.0)) * m1 * l1**2 / 12,
        I2=draw(st.floats(0.1, 1.0)) * m2 * l2**2 / 12,
    )


@given(arm_params(), st.floats(0.001, 0.999), angles, st.sampled_from(["positive", "negative"]))
def test_fk_of_ik_is_identity_on_both_branches(params, radius_fraction, angle, elbow):
    r_min, r_max = params.reach
    r = r_min + radius_fraction * (r_max - r_min)
    p = np.array([r * math.cos(angle), r * math.sin(angle)])
    q = kinematics.inverse_kinematics(params, p, elbow=elbow)
    assert (q[1] >= 0) if elbow == "positive" else (q[1] <= 0)
    np.testing.assert_allclose(kinematics.forward_kinematics(params, q), p, atol=1e-9 * r_max)


@given(arm_params(), angles, angles)
def test_jacobian_equals_finite_differences(params, q1, q2):
    q = np.array([q1, q2])
    eps = 1e-6
    numeric = np.column_stack(
        [
            (
                kinematics.forward_kinematics(params, q + eps * e)
                - kinematics.forward_kinematics(params, q - eps * e)
            )
            / (2 * eps)
            for e in np.eye(2)
        ]
    )
    np.testing.assert_allclose(kinematics.jacobian(params, q), numeric, atol=1e-8)


@given(arm_params(), angles, angles, speeds, speeds)
def test_jacobian_dot_equals_finite_differences(params, q1, q2, qd1, qd2):
    q, qd = np.array([q1, q2]), np.array([qd1, qd2])
    eps = 1e-6
    numeric = (
        kinematics.jacobian(params, q + eps * qd) - kinematics.jacobian(params, q - eps * qd)
    ) / (2 * eps)
    np.testing.assert_allclose(kinematics.jacobian_dot(params, q, qd), numeric, atol=1e-6)


@given(arm_params(), angles, st.floats(0.1, 3.0), speeds, speeds)
def test_joint_velocity_inverts_the_jacobian(params, q1, q2, vx, vz):
    q = np.array([q1, q2])
    v = np.array([vx, vz])
    qd = kinematics.joint_velocity(params, q, v)
    np.testing.assert_allclose(
        kinematics.jacobian(params, q) @ qd, v, atol=1e-9 * (1 + abs(v).max())
    )


@given(arm_params(), angles, angles)
def test_mass_matrix_is_symmetric_positive_definite(params, q1, q2):
    m = dynamics.mass_matrix(params, np.array([q1, q2]))
    assert m[0, 1] == m[1, 0]
    assert np.all(np.linalg.eigvalsh(m) > 0)


@given(arm_params(), angles, angles, speeds, speeds)
def test_mdot_minus_2c_is_skew_symmetric(params, q1, q2, qd1, qd2):
    q, qd = np.array([q1, q2]), np.array([qd1, qd2])
    eps = 1e-6
    m_dot = (
        dynamics.mass_matrix(params, q + eps * qd) - dynamics.mass_matrix(params, q - eps * qd)
    ) / (2 * eps)
    n = m_dot - 2 * dynamics.coriolis_matrix(params, q, qd)
    scale = 1e-6 * (1 + np.abs(m_dot).max())
    np.testing.assert_allclose(n, -n.T, atol=scale)


@given(arm_params(), angles, angles)
def test_inverse_dynamics_with_unit_accelerations_gives_mass_matrix(params, q1, q2):
    """Modern Robotics' cross-check: ID(q, 0, e_i) - G(q) is column i of M(q)."""
    q = np.array([q1, q2])
    g = dynamics.gravity_vector(params, q)
    cols = [dynamics.inverse_dynamics(params, q, np.zeros(2), e) - g for e in np.eye(2)]
    np.testing.assert_allclose(np.column_stack(cols), dynamics.mass_matrix(params, q), atol=1e-12)


@st.composite
def shipped_arm_variants(draw) -> ArmParams:
    """The shipped arm's parameters, each scaled by 0.5-2 (mass and inertia errors)."""
    import mujoco

    from throw_env.assets import MODEL_PATH

    base = ArmParams.from_mjmodel(mujoco.MjModel.from_xml_path(str(MODEL_PATH)))
    factor = st.floats(0.5, 2.0)
    return base.scaled(m1=draw(factor), m2=draw(factor), I1=draw(factor), I2=draw(factor))


@settings(max_examples=6, deadline=None)
@given(shipped_arm_variants(), angles, angles, speeds, speeds)
def test_energy_is_conserved_with_zero_torque(params, q1, q2, qd1, qd2):
    """RK4 on forward_dynamics with tau = 0 for 2 s: energy drifts by <= 1e-6 relative.

    Energy is measured from the lowest potential (arm hanging straight down) so that it is
    positive and the relative drift is meaningful. The step, 0.1 ms, is 1/300 of the shortest
    period of motion at these speeds.
    """
    q, qd = np.array([q1, q2]), np.array([qd1, qd2])
    v_min = -((params.m1 * params.lc1 + params.m2 * params.l1) + params.m2 * params.lc2) * params.g
    e0 = dynamics.total_energy(params, q, qd) - v_min
    tau = np.zeros(2)

    def f(x):
        return np.concatenate([x[2:], dynamics.forward_dynamics(params, x[:2], x[2:], tau)])

    x = np.concatenate([q, qd])
    h = 1e-4
    for _ in range(int(round(2.0 / h))):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    e1 = dynamics.total_energy(params, x[:2], x[2:]) - v_min
    assert abs(e1 - e0) <= 1e-6 * e0
