"""ThrowArm's simulator side: the MuJoCo model, its physics, the Gymnasium env and recording.

Importing the package registers ``ThrowArm-v0`` (a tennis ball at a target point) and
``ThrowArmBasket-v0`` (a table tennis ball into a HuroCup basket)::

    import gymnasium as gym
    import throw_env

    gym.register_envs(throw_env)
    env = gym.make("ThrowArm-v0", preset="realistic")
    envs = gym.make_vec("ThrowArm-v0", num_envs=64, preset="realistic")  # throw_env.vector

``gym.make("throw_env:ThrowArm-v0")`` imports it for you (the form subprocess workers need).
Envs built on top of these (residual learners over a controller, say) belong to the packages
that define them and register themselves there.
"""

from typing import Any

from gymnasium.envs.registration import register, registry

from throw_env.assets import MODEL_PATH
from throw_env.perturbations import PRESETS
from throw_env.physics import ThrowArmPhysics
from throw_env.throw_arm_basket_v0 import ThrowArmBasketEnv
from throw_env.throw_arm_v0 import ThrowArmEnv

__all__ = [
    "MODEL_PATH",
    "PRESETS",
    "RerunRecorder",
    "ThrowArmBasketEnv",
    "ThrowArmEnv",
    "ThrowArmPhysics",
]

#: Registered horizons, control steps: the default swing of 0.8 s at 250 Hz.
SWING_STEPS = 200

for _env_id, _entry_point, _vector_entry_point in (
    ("ThrowArm-v0", "throw_env.throw_arm_v0:ThrowArmEnv", "throw_env.vector:make_throw_arm"),
    (
        "ThrowArmBasket-v0",
        "throw_env.throw_arm_basket_v0:ThrowArmBasketEnv",
        "throw_env.vector:make_basket",
    ),
):
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point=_entry_point,
            vector_entry_point=_vector_entry_point,
            max_episode_steps=SWING_STEPS,
        )


def __getattr__(name: str) -> Any:
    """``throw_env.RerunRecorder`` on first use: rerun takes ~0.5 s to import, and subprocess
    workers that only simulate should not pay for it."""
    if name == "RerunRecorder":
        from throw_env.recording import RerunRecorder

        return RerunRecorder
    raise AttributeError(f"module 'throw_env' has no attribute {name!r}")
