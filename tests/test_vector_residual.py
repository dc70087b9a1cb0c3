"""The release residual's native vector env (agents.vector_residual) against the single residual
env, and the SB3 VecEnv over native vector envs against SB3's own DummyVecEnv (observations to
the bit but the hand's, tests/conftest.py: assert_same_obs)."""

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_same_obs
from stable_baselines3.common.vec_env import DummyVecEnv

import agents
from agents.vector_residual import ReleaseResidualVectorEnv, SB3VecEnv

gym.register_envs(agents)


@pytest.mark.parametrize(
    "env_id", ["ThrowArmReleaseResidual-v0", "ThrowArmBasketReleaseResidual-v0"]
)
def test_each_arm_throws_as_the_single_residual_env(env_id: str) -> None:
    n, seed = 4, 50
    vec = gym.make_vec(env_id, num_envs=n, preset="realistic", num_threads=2)
    assert isinstance(vec.unwrapped, ReleaseResidualVectorEnv)
    obs, _ = vec.reset(seed=seed)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (n, 3)), np.zeros((n, 3))]  # a correction, then none
    steps = [vec.step(a) for a in actions]
    vec.close()
    for i in range(n):
        env = gym.make(env_id, preset="realistic")
        context, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(context, obs[i])
        for a, (next_obs, rewards, terminated, truncated, infos) in zip(
            actions, steps, strict=True
        ):
            assert terminated[i] and not truncated[i]
            last, reward, _, _, info = env.step(a[i])
            final = infos["final_info"]
            np.testing.assert_array_equal(last, infos["final_obs"][i])
            np.testing.assert_allclose(final["landing_point"][i], info["landing_point"], atol=1e-9)
            assert reward == pytest.approx(rewards[i], abs=1e-9)
            assert final["inner_steps"][i] == info["inner_steps"]
            assert final["correction"][i] == info["correction"]
            if "outcome" in info:
                assert final["outcome"][i] == info["outcome"]
            context, _ = env.reset()  # the vector env resets in the same step
            np.testing.assert_array_equal(context, next_obs[i])


def _sb3_steps(venv: Any, actions: np.ndarray) -> list[tuple[Any, ...]]:
    venv.seed(3)
    out: list[tuple[Any, ...]] = [(venv.reset(),)]
    for a in actions:
        obs, rewards, dones, infos = venv.step(a)
        ends = [
            (i, info["terminal_observation"], info["TimeLimit.truncated"])
            for i, info in enumerate(infos)
            if dones[i]
        ]
        out.append((obs, rewards, dones, ends))
    return out


def test_the_sb3_adapter_steps_as_dummy_vec_env() -> None:
    """SB3VecEnv over the native ThrowArm-v0 vector env against DummyVecEnv over gym.make envs:
    the same observations, rewards, dones and terminal observations through several episode
    ends (SB3's same-step reset from Gymnasium's next-step autoreset)."""
    n = 3
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (260, n, 3)).astype(np.float32)
    actions[:, :, 2] = np.where(rng.uniform(size=(260, n)) < 0.05, 1.0, -1.0)  # some releases
    native = SB3VecEnv(gym.make_vec("ThrowArm-v0", num_envs=n, preset="realistic"))
    dummy = DummyVecEnv([lambda: gym.make("ThrowArm-v0", preset="realistic")] * n)
    got, want = _sb3_steps(native, actions), _sb3_steps(dummy, actions)
    native.close()
    dummy.close()
    assert_same_obs(got[0][0], want[0][0])
    ends = 0
    for (obs, rewards, dones, end), (obs2, rewards2, dones2, end2) in zip(
        got[1:], want[1:], strict=True
    ):
        assert_same_obs(obs, obs2)
        np.testing.assert_array_equal(rewards, rewards2)
        np.testing.assert_array_equal(dones, dones2)
        assert [(i, t) for i, _, t in end] == [(i, t) for i, _, t in end2]
        for (_, terminal, _), (_, terminal2, _) in zip(end, end2, strict=True):
            assert_same_obs(terminal, terminal2)
        ends += len(end)
    assert ends >= 2 * n  # every arm finished episodes on the way


@pytest.mark.parametrize(
    "settings",
    [
        {"task": "throw", "throws": 3},
        # with each past throw's release errors, before the base's entries
        {
            "task": "throw",
            "throws": 3,
            "base": "newton",
            "residual_gate": 0.002,
            "release_state": True,
        },
        {
            "task": "basket",
            "throws": 2,
            "preset": ["nominal", "hard"],
            "reward": "points",
            "correction_cost": 0.1,
        },
        # a damped arm, whose arcs lag the plan's: the arc hold's delays come from each arm's
        # own plans
        {
            "task": "basket",
            "throws": 3,
            "preset": "nominal",
            "perturbations": {"damping": (0.15, 0.15)},
            "base": "arc_hold",
            "residual_gate": 0.001,
        },
    ],
)
def test_each_match_is_the_single_match_env_with_its_seed(settings: dict[str, Any]) -> None:
    """A vector of matches against gym.make("ThrowArmMatch-v0") seeded seed + i, through the
    ends of matches (next-step autoreset: a new robot, drawn by the match's own RNG)."""
    n, seed, steps = 3, 5, 7
    vec = gym.make_vec("ThrowArmMatch-v0", num_envs=n, **settings)
    first, _ = vec.reset(seed=seed)
    rng = np.random.default_rng(0)
    log = []
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (n, 3))
        log.append((actions, *vec.step(actions)))
    vec.close()
    for i in range(n):
        env = gym.make("ThrowArmMatch-v0", **settings)
        obs, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs, first[i])
        ended = False
        for actions, obs_v, rewards, terminated, truncated, infos in log:
            if ended:  # the step after a match's end starts the next match
                obs, info = env.reset()
                assert rewards[i] == 0.0 and not terminated[i]
                assert info["match_preset"] == infos["match_preset"][i]
            else:
                obs, reward, term, trunc, info = env.step(actions[i])
                assert reward == pytest.approx(rewards[i], abs=1e-9)
                assert (term, trunc) == (terminated[i], truncated[i])
                np.testing.assert_allclose(
                    infos["landing_point"][i], info["landing_point"], atol=1e-9
                )
                assert infos["throw"][i] == info["throw"]
                for key in ("residual_gate", "release_hold", "release_lag"):
                    if key in info:
                        assert infos[key][i] == pytest.approx(info[key], abs=1e-12), key
            np.testing.assert_allclose(obs, obs_v[i], atol=1e-6)  # offsets in cm: 1e-9 m
            ended = bool(terminated[i] or truncated[i])
