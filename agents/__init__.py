"""Learning on top of the analytic baseline: residual envs, SB3 training, evaluation, reports.

Importing the package registers the residual envs (they wrap the baseline of ``baselines``)
and the match env::

    import gymnasium as gym
    import agents

    gym.register_envs(agents)
    env = gym.make("ThrowArmReleaseResidual-v0", preset="realistic")

``gym.make("agents:ThrowArmReleaseResidual-v0")`` imports it for you (subprocess workers), and
RL Zoo builds them with ``--gym-packages agents``.
"""

from gymnasium.envs.registration import register, registry

import throw_env

#: The most throws a ``ThrowArmMatch-v0`` match may have (``agents.match`` refuses more): its
#: registered time limit, so that ``TimeLimit`` never cuts a match short and
#: ``TimeAwareObservation`` has a horizon to read.
MAX_THROWS = 100

#: Env id -> (entry point, registered horizon in steps).
ENVS = {
    "ThrowArmResidual-v0": ("agents.residual:make_torque_residual_env", throw_env.SWING_STEPS),
    "ThrowArmReleaseResidual-v0": ("agents.residual:make_release_residual_env", 1),
    "ThrowArmBasketResidual-v0": (
        "agents.residual:make_basket_torque_residual_env",
        throw_env.SWING_STEPS,
    ),
    "ThrowArmBasketReleaseResidual-v0": ("agents.residual:make_basket_release_residual_env", 1),
    # A match ends by itself after its throws (5 by default, one step each).
    "ThrowArmMatch-v0": ("agents.match:make_match_env", MAX_THROWS),
}

#: Env id -> the native vector env's entry point (``gym.make_vec``): agents.vector_residual.
VECTOR_ENVS = {
    "ThrowArmReleaseResidual-v0": "agents.vector_residual:make_release_residual",
    "ThrowArmBasketReleaseResidual-v0": "agents.vector_residual:make_basket_release_residual",
    "ThrowArmMatch-v0": "agents.vector_residual:make_match",
}

for _env_id, (_entry_point, _steps) in ENVS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point=_entry_point,
            vector_entry_point=VECTOR_ENVS.get(_env_id),
            max_episode_steps=_steps,
        )
