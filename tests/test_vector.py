"""The native vector env (throw_env.vector): arm i is the single env seeded with seed + i, to the
bit, on every registered id, with perturbations, across autoresets and with threads (all but the
hand's position and velocity in the observation, which its batched kinematics give to 1e-12);
and its Gymnasium surface (make_vec, spaces, the vector checker's conventions, bad input)."""

import copy
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_same_obs

import throw_env
from baselines.evaluation import play_episode
from baselines.policy import AnalyticThrowPolicy
from throw_env.errors import ConfigError
from throw_env.held_swings import chain_of
from throw_env.perturbations import Perturbation
from throw_env.vector import ThrowArmVectorEnv

gym.register_envs(throw_env)

ENV_IDS = ("ThrowArm-v0", "ThrowArmBasket-v0")
#: Info entries compared as arrays; the rest (dicts, lists, flights) by their own equality.
_SKIP = {"flight", "perturbation", "touches"}
#: Info entries a wrapper of gym.make adds, not the env: RL Zoo's gym patch (``rl_zoo3``,
#: imported by other tests in the same process) replaces Gymnasium's TimeLimit with one that
#: writes ``TimeLimit.truncated`` at the step limit.
_WRAPPER_KEYS = {"TimeLimit.truncated"}


def _make(env_id: str, num_envs: int, **kwargs: Any) -> ThrowArmVectorEnv:
    """``gym.make_vec`` of a registered id, checked to be the native vector env."""
    vec = gym.make_vec(env_id, num_envs=num_envs, **kwargs).unwrapped
    assert isinstance(vec, ThrowArmVectorEnv)
    return vec


def _roll(vec: Any, policy: Any, seed: int, steps: int) -> dict[str, list]:
    """``steps`` vector steps with the baseline (autoresets included), everything recorded."""
    obs, _ = vec.reset(seed=seed)
    log: dict[str, list] = {"obs": [obs], "actions": [], "rewards": [], "ends": [], "infos": []}
    for _ in range(steps):
        actions, _ = policy.predict(obs)
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        for key, value in (
            ("obs", obs),
            ("actions", actions),
            ("rewards", rewards),
            ("ends", terminated | truncated),
            ("infos", infos),
        ):
            log[key].append(value)
    return log


def _replay_arm(
    env_id: str, kwargs: dict[str, Any], log: dict[str, list], i: int, seed: int
) -> int:
    """Replay arm ``i``'s actions on a single env made by ``gym.make`` and check every step's
    observation, reward, end and info against the vector env's; returns the resets seen."""
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=seed + i)
    assert_same_obs(obs, log["obs"][0][i])
    resets = 0
    for k, actions in enumerate(log["actions"]):
        if k > 0 and log["ends"][k - 1][i]:  # next-step autoreset: this step resets arm i
            obs, info = env.reset()
            resets += 1
            assert log["rewards"][k][i] == 0.0 and not log["ends"][k][i]
            assert log["infos"][k]["target"][i].tolist() == info["target"].tolist()
        else:
            obs, reward, terminated, truncated, info = env.step(actions[i])
            assert reward == log["rewards"][k][i], (i, k)
            assert (terminated or truncated) == log["ends"][k][i], (i, k)
            infos = log["infos"][k]
            for key, value in info.items():
                if key in _WRAPPER_KEYS:
                    continue
                assert infos[f"_{key}"][i], (key, i, k)
                if key in _SKIP:
                    continue
                np.testing.assert_array_equal(np.asarray(infos[key][i]), np.asarray(value))
            if "flight" in info:
                np.testing.assert_array_equal(infos["flight"][i].points, info["flight"].points)
            if "perturbation" in info:
                assert {
                    name: infos["perturbation"][name][i] for name in info["perturbation"]
                } == info["perturbation"]
        assert_same_obs(obs, log["obs"][k + 1][i], msg=f"arm {i} step {k}")
    env.close()
    return resets


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("num_threads", [1, 2])
def test_each_arm_is_the_single_env_with_its_seed_across_autoresets(
    env_id: str, num_threads: int
) -> None:
    kwargs: dict[str, Any] = {"preset": "hard"}
    vec = _make(env_id, 4, num_threads=num_threads, **kwargs)
    policy = AnalyticThrowPolicy(vec.envs[0])
    log = _roll(vec, policy, seed=7, steps=400)  # two throws and more per arm
    vec.close()
    resets = [_replay_arm(env_id, kwargs, log, i, seed=7) for i in range(4)]
    assert min(resets) >= 1  # every arm went through an autoreset


class _NeverRelease:
    """Random torques, the grip never opened: every swing runs to its time-out."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def predict(self, obs: np.ndarray) -> tuple[np.ndarray, None]:
        actions = self.rng.uniform(-1.0, 1.0, (len(obs), 3))
        actions[:, 2] = -1.0
        return actions, None


def test_a_swing_that_times_out_is_the_single_envs() -> None:
    """The held step that reaches the swing's time limit is not the common one: the arm's own
    code takes it again from the state before it (throw_env.held_swings). Every arm's
    episode, through its time-out and the autoreset after it, is the single env's."""
    kwargs: dict[str, Any] = {"preset": "realistic"}
    vec = _make("ThrowArm-v0", 3, **kwargs)
    log = _roll(vec, _NeverRelease(4), seed=11, steps=vec.envs[0].horizon + 3)
    vec.close()
    assert all(log["ends"][-4])  # all three swings ended at the horizon, together
    assert not any(log["infos"][-4]["released"])
    resets = [_replay_arm("ThrowArm-v0", kwargs, log, i, seed=11) for i in range(3)]
    assert resets == [1, 1, 1]


@pytest.mark.parametrize("num_threads", [1, 2])
def test_an_arm_that_blows_up_is_the_single_envs(num_threads: int) -> None:
    """A held step that blows up is not the common one: the arm's own code takes it again from
    the state before it and ends the episode as the single env does (truncated, unstable),
    while the other arms swing on. Arm 1's joints get a negative damping mid-swing, in its live
    model and in the single env's alike."""
    vec = _make("ThrowArm-v0", 3, preset="hard", num_threads=num_threads)
    single: Any = gym.make("ThrowArm-v0", preset="hard")
    policy = AnalyticThrowPolicy(vec.envs[0])
    obs, _ = vec.reset(seed=5)
    obs_1, _ = single.reset(seed=6)
    for k in range(40):
        if k == 3:  # past the start, so the blow-up meets a held step of the rollout
            for model in (vec.envs[1].model, single.unwrapped.model):
                model.dof_damping[list(single.unwrapped.physics.arm_dofs)] = -80.0
        actions, _ = policy.predict(obs)
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        obs_1, reward, end, cut, info = single.step(actions[1])
        assert_same_obs(obs[1], obs_1, msg=f"step {k}")
        assert rewards[1] == reward and (terminated[1], truncated[1]) == (end, cut)
        if end or cut:
            break
    vec.close()
    assert cut and info["unstable"] and infos["unstable"][1]
    assert not (terminated[0] or truncated[0] or terminated[2] or truncated[2])


def test_a_release_beside_the_rim_is_the_single_envs() -> None:
    """The basket's first free physics step chooses between one step and substeps from the
    contact list its data holds (ContactStepper.near). After held steps taken by rollout, the
    arm's data must hold the contacts the single env's last physics step left: here the grip
    opens at the start of a control step (nominal: no release delay) with the ball within the
    rim's contact gap, and the throw (its touches, landing and reward) is the single env's."""
    options = {"basket_distance": 0.25}
    vec = _make("ThrowArmBasket-v0", 2)
    single: Any = gym.make("ThrowArmBasket-v0").unwrapped
    vec.reset(seed=3, options=options)
    obs, _ = single.reset(seed=3, options=options)
    target = np.array([0.12, 0.0])  # a PD swing that brings the held ball beside the rim
    released_near = False
    for _ in range(200):
        q, qd = obs[0:2], obs[2:4]
        near = single.physics._stepper.near(single.data)
        action = np.array([*np.clip(0.6 * (target - q) - 0.08 * qd, -1, 1), 1.0 if near else -1.0])
        released_near |= near
        _, rewards, terminated, truncated, infos = vec.step(np.stack([action, [0.0, 0.0, -1.0]]))
        obs, reward, end, cut, info = single.step(action)
        if end or cut:
            break
    vec.close()
    assert released_near and (terminated[0] or truncated[0])
    assert rewards[0] == reward
    assert infos["touches"][0] == info["touches"] and any(t[1] == "rim" for t in info["touches"])
    np.testing.assert_array_equal(infos["landing_point"][0], info["landing_point"])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_batched_baseline_throws_as_the_single_baseline(env_id: str) -> None:
    """The baseline's batched path (NumPy over the arms) against its one-env path, each on its
    own env: the same landing to 1e-9 m (NumPy's cos and sin may differ in the last bit)."""
    n, seed = 6, 300
    vec = _make(env_id, n, preset="realistic")
    policy = AnalyticThrowPolicy(vec)  # the vector env itself: its arms' settings, its size
    obs, _ = vec.reset(seed=seed)
    finals: dict[int, dict[str, Any]] = {}
    while len(finals) < n:
        actions, _ = policy.predict(obs)
        obs, _, terminated, truncated, infos = vec.step(actions)
        for j in np.flatnonzero(terminated | truncated).tolist():
            finals.setdefault(
                j, {k: v[j] for k, v in infos.items() if k[0] != "_" and k not in _SKIP}
            )
    vec.close()
    for i in range(n):
        env = gym.make(env_id, preset="realistic")
        single = AnalyticThrowPolicy(env)
        obs, _ = env.reset(seed=seed + i)
        info = play_episode(env, single, obs).info
        assert info["release_time"] == finals[i]["release_time"]
        np.testing.assert_allclose(finals[i]["landing_point"], info["landing_point"], atol=1e-9)
        if env_id == "ThrowArmBasket-v0":
            assert finals[i]["outcome"] == info["outcome"]


def test_per_arm_reset_options_and_a_reset_mask() -> None:
    vec = _make("ThrowArm-v0", 3, preset="realistic")
    ranges = vec.envs[0].perturbation_ranges
    robots = [Perturbation.sample(ranges, np.random.default_rng(s)) for s in range(3)]
    targets = np.array([[0.30, 0.10], [0.35, 0.20], [0.40, 0.25]])
    obs, infos = vec.reset(seed=0, options={"target": targets, "perturbation": robots})
    np.testing.assert_array_equal(obs[:, 8:10], targets)
    assert [env.perturbation for env in vec.envs] == robots
    obs, _ = vec.reset(options={"target": (0.33, 0.15)})  # one target for all
    np.testing.assert_array_equal(obs[:, 8:10], [[0.33, 0.15]] * 3)
    before = obs.copy()
    vec.step(np.zeros((3, 3), np.float32))
    obs, infos = vec.reset(options={"reset_mask": np.array([False, True, False])})
    assert infos["_target"].tolist() == [False, True, False]
    assert obs[0, 10] > 0 and obs[1, 10] == 0.0 and obs[2, 10] > 0  # only arm 1 restarted
    assert not np.array_equal(obs[0], before[0])
    basket = gym.make_vec("ThrowArmBasket-v0", num_envs=2)
    obs, _ = basket.reset(seed=0, options={"basket_distance": [0.32, 0.36]})
    assert obs[:, 8].tolist() == [0.32, 0.36]


def test_spaces_and_the_time_limit_of_make_vec() -> None:
    vec = _make("ThrowArm-v0", 5)
    assert vec.observation_space.shape == (5, 12) and vec.action_space.shape == (5, 3)
    assert vec.single_observation_space == gym.make("ThrowArm-v0").observation_space
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert vec.max_episode_steps == throw_env.SWING_STEPS
    obs, _ = vec.reset(seed=1)
    assert vec.observation_space.contains(obs)
    with pytest.warns(UserWarning, match="max_episode_steps=200"):
        gym.make_vec("ThrowArm-v0", num_envs=2, max_episode_steps=10)


def test_bad_input_names_the_value() -> None:
    with pytest.raises(ConfigError, match="num_envs"):
        gym.make_vec("ThrowArm-v0", num_envs=0)
    with pytest.raises(ConfigError, match="num_threads = 3 is more than num_envs = 2"):
        gym.make_vec("ThrowArm-v0", num_envs=2, num_threads=3)
    with pytest.raises(ConfigError, match="render_mode = 'human'"):
        gym.make_vec("ThrowArm-v0", num_envs=2, render_mode="human")
    with pytest.raises(ValueError, match="preset"):
        gym.make_vec("ThrowArm-v0", num_envs=2, preset="nope")
    with pytest.raises(ConfigError, match="autoreset_mode = 'SameStep': ThrowArmVectorEnv"):
        gym.make_vec("ThrowArm-v0", num_envs=2, autoreset_mode="SameStep")
    vec = gym.make_vec("ThrowArm-v0", num_envs=2)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 3)))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\): expected \(2, 3\)"):
        vec.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"actions\[1\] = \[0.0, nan, 0.0\] is not finite"):
        vec.step(np.array([[0.0, 0.0, 0.0], [0.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match="2 robots for 2 arms|3 robots for 2 arms"):
        vec.reset(options={"perturbation": [{}, {}, {}]})
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": [True]})


def test_an_env_with_its_own_actuation_is_refused_and_an_ended_arm_is_not_stepped() -> None:
    """The vector env runs the servo bus and the physics steps itself: an env whose step or
    actuation is its own would be skipped, so it is refused; and step_arms on an arm whose
    episode has ended raises before any arm moves."""
    from throw_env.physics import ThrowArmPhysics
    from throw_env.throw_arm_v0 import ThrowArmEnv

    class OwnPhysics(ThrowArmPhysics):
        def actuate(self, tau_command: Any, release_command: bool, rng: Any) -> Any:
            return super().actuate(tau_command, release_command, rng)

    class OwnEnv(ThrowArmEnv):
        _physics_class = OwnPhysics

    class OwnStep(ThrowArmPhysics):  # a held step the vector env's rollout would skip
        def step(self, ctrl: Any, n_steps: int, kinematics: bool = True) -> None:
            super().step(ctrl, n_steps, kinematics)

    class OwnStepEnv(ThrowArmEnv):
        _physics_class = OwnStep

    with pytest.raises(ConfigError, match="OwnPhysics overrides ThrowArmPhysics.actuate"):
        ThrowArmVectorEnv(2, OwnEnv)

    class OwnArmState(ThrowArmPhysics):  # an observation the held steps would not compute
        def arm_state(self, out: np.ndarray) -> None:
            super().arm_state(out)

    class OwnArmStateEnv(ThrowArmEnv):
        _physics_class = OwnArmState

    with pytest.raises(ConfigError, match="OwnStep overrides ThrowArmPhysics.step"):
        ThrowArmVectorEnv(2, OwnStepEnv)
    with pytest.raises(ConfigError, match="OwnArmState overrides ThrowArmPhysics.arm_state"):
        ThrowArmVectorEnv(2, OwnArmStateEnv)
    vec = _make("ThrowArm-v0", 2)
    policy = AnalyticThrowPolicy(vec)
    obs, _ = vec.reset(seed=0)
    ended = np.zeros(2, dtype=bool)
    while not ended[0]:
        obs, _, terminated, truncated, _ = vec.step(policy.predict(obs)[0])
        ended |= terminated | truncated
    time_of_arm_1 = vec.envs[1].data.time
    with pytest.raises(RuntimeError, match="after the episode ended"):
        vec.step_arms(vec.check_actions(np.zeros((2, 3))), [1, 0])
    assert vec.envs[1].data.time == time_of_arm_1  # nothing moved


def test_the_batched_kinematics_refuse_an_arm_they_do_not_describe() -> None:
    """The held steps' hand kinematics are the planar chain of arm.xml: a model whose forearm
    is rotated in its parent is refused by name, not given a wrong hand."""
    env = gym.make("ThrowArm-v0")
    model = copy.copy(env.unwrapped.model)  # type: ignore[attr-defined]
    forearm = model.body("forearm")
    forearm.quat[:] = (np.cos(0.1), 0.0, np.sin(0.1), 0.0)
    with pytest.raises(ConfigError, match="body 'forearm' is rotated"):
        chain_of(model)
    env.close()
