"""ThrowArm's simulator side: the MuJoCo model, the Gymnasium env and rollout recording.

Importing the package registers ``ThrowArm-v0``::

    import gymnasium as gym
    import throw_env  # noqa: F401

    env = gym.make("ThrowArm-v0", preset="realistic")
"""

from gymnasium.envs.registration import register, registry

from throw_env.assets import MODEL_PATH
from throw_env.perturbations import PRESETS
from throw_env.throw_arm_v0 import ThrowArmEnv

__all__ = ["MODEL_PATH", "PRESETS", "ThrowArmEnv"]

if "ThrowArm-v0" not in registry:
    register(id="ThrowArm-v0", entry_point="throw_env.throw_arm_v0:ThrowArmEnv")
