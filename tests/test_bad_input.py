"""Bad input to the analytic model raises ValueError naming the value and what is allowed."""

import math

import numpy as np
import pytest

from baselines import dynamics, kinematics
from baselines.arm_params import ArmParams


@pytest.fixture
def params(mjmodel) -> ArmParams:
    return ArmParams.from_mjmodel(mjmodel)


def test_point_out_of_reach(params):
    with pytest.raises(ValueError, match=r"out of reach.*annulus is \[0\.0396, 0\.2204\]"):
        kinematics.inverse_kinematics(params, [0.5, 0.0])
    with pytest.raises(ValueError, match="out of reach"):
        kinematics.inverse_kinematics(params, [0.01, 0.0])


def test_unknown_elbow_branch(params):
    with pytest.raises(ValueError, match="elbow = 'up'"):
        kinematics.inverse_kinematics(params, [0.1, 0.1], elbow="up")


@pytest.mark.parametrize("q2", [0.0, 1e-3, math.pi, math.pi - 0.01])
def test_joint_velocity_near_singularity(params, q2):
    with pytest.raises(ValueError, match="singularity"):
        kinematics.joint_velocity(params, [0.3, q2], [1.0, 0.0])


@pytest.mark.parametrize(
    "q, message",
    [
        ([np.nan, 0.0], "q = \\[nan, 0.0\\]: every entry must be finite"),
        ([np.inf, 0.0], "every entry must be finite"),
        ([0.0, 0.0, 0.0], r"q has shape \(3,\): expected \(2,\)"),
        ("abc", "q = 'abc'"),
    ],
)
def test_bad_q(params, q, message):
    for fn in (
        lambda: kinematics.forward_kinematics(params, q),
        lambda: kinematics.jacobian(params, q),
        lambda: dynamics.mass_matrix(params, q),
        lambda: dynamics.gravity_vector(params, q),
    ):
        with pytest.raises(ValueError, match=message):
            fn()


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("m1", -0.1, "ArmParams.m1 = -0.1: must be > 0"),
        ("l2", 0.0, "ArmParams.l2 = 0.0: must be > 0"),
        ("I1", -1e-5, "ArmParams.I1 = -1e-05: must be >= 0"),
        ("lc1", float("nan"), "ArmParams.lc1 = nan: must be a finite number"),
    ],
)
def test_non_physical_params(params, field, value, message):
    kwargs = {**params.__dict__, field: value}
    with pytest.raises(ValueError, match=message):
        ArmParams(**kwargs)


def test_negative_payload(params):
    with pytest.raises(ValueError, match="payload mass = -1"):
        params.with_payload(-1)
