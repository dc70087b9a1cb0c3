"""ThrowArm's simulator side: the MuJoCo model, the Gymnasium env and rollout recording.

Importing the package registers ``ThrowArm-v0`` (and the residual envs of ``agents``)::

    import gymnasium as gym
    import throw_env  # noqa: F401

    env = gym.make("ThrowArm-v0", preset="realistic")
"""

from gymnasium.envs.registration import register, registry

from throw_env.assets import MODEL_PATH
from throw_env.perturbations import PRESETS
from throw_env.throw_arm_v0 import ThrowArmEnv

__all__ = ["MODEL_PATH", "PRESETS", "RerunRecorder", "ThrowArmEnv"]

if "ThrowArm-v0" not in registry:
    register(id="ThrowArm-v0", entry_point="throw_env.throw_arm_v0:ThrowArmEnv")
# The residual envs live in `agents` (they wrap the baseline). Their entry points are strings,
# resolved only by gym.make, so importing throw_env does not import agents; registering them
# here lets RL Zoo build them with `--gym-packages throw_env`.
if "ThrowArmResidual-v0" not in registry:
    register(id="ThrowArmResidual-v0", entry_point="agents.residual:make_torque_residual_env")
if "ThrowArmReleaseResidual-v0" not in registry:
    register(
        id="ThrowArmReleaseResidual-v0", entry_point="agents.residual:make_release_residual_env"
    )


def __getattr__(name: str):
    """``throw_env.RerunRecorder`` on first use: rerun takes ~0.5 s to import, and subprocess
    workers that only simulate should not pay for it."""
    if name == "RerunRecorder":
        from throw_env.recording import RerunRecorder

        return RerunRecorder
    raise AttributeError(f"module 'throw_env' has no attribute {name!r}")
