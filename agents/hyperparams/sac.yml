# SAC hyperparameters in RL Baselines3 Zoo format, keyed by env id.
#   python scripts/train.py --env <id> --algo sac
#   # RL Zoo, from the repository's root (--gym-packages agents registers every ThrowArm env):
#   python -m rl_zoo3.train --algo sac --env <id> --gym-packages agents -conf agents/hyperparams/sac.yml
ThrowArmReleaseResidual-v0:
  # One decision per throw: a contextual bandit. Every episode is one step long.
  n_timesteps: 6000
  n_envs: 2
  policy: 'MlpPolicy'
  env_kwargs: {preset: realistic}
  monitor_kwargs: dict(info_keywords=('is_success', 'landing_error'))
  learning_rate: !!float 1e-3
  buffer_size: 50000
  batch_size: 128
  learning_starts: 200
  train_freq: 1
  gradient_steps: 2
  gamma: 0.9
  policy_kwargs: "dict(net_arch=[64, 64])"

ThrowArmResidual-v0:
  # tracking_weight: a per-step shaping term on the tracking error (agents/residual.py); at
  # 1e-4 it is about -5 per episode for the baseline on the realistic preset, the landing term
  # about -1. ent_coef starts at 0.001: SB3's default 'auto' starts at 1.0, and with per-step
  # rewards of ~0.01 the entropy bonus then swamps the task and the residual's noise grows
  # until it spoils throws (held-out success fell to 0.72: models/archive/).
  n_timesteps: 100000
  n_envs: 2
  policy: 'MlpPolicy'
  env_kwargs: {preset: realistic, tracking_weight: !!float 1e-4}
  monitor_kwargs: dict(info_keywords=('is_success', 'landing_error'))
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 128
  learning_starts: 1000
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  ent_coef: 'auto_0.001'
  policy_kwargs: "dict(net_arch=[64, 64])"

ThrowArm-v0:
  # From scratch: the same budget and network as the per-step residual.
  n_timesteps: 100000
  n_envs: 2
  policy: 'MlpPolicy'
  env_kwargs: {preset: realistic}
  monitor_kwargs: dict(info_keywords=('is_success', 'landing_error'))
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 128
  learning_starts: 1000
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  policy_kwargs: "dict(net_arch=[64, 64])"

ThrowArmBasketReleaseResidual-v0:
  # The basket's per-throw release residual: the same contextual bandit as on ThrowArm-v0.
  # The reward is 1 per cm of distance from the hoop's centre where the ball comes down
  # through the rim's plane, plus 1 for a basket.
  n_timesteps: 6000
  n_envs: 2
  policy: 'MlpPolicy'
  env_kwargs: {preset: realistic}
  monitor_kwargs: dict(info_keywords=('is_success', 'landing_error'))
  learning_rate: !!float 1e-3
  buffer_size: 50000
  batch_size: 128
  learning_starts: 200
  train_freq: 1
  gradient_steps: 2
  gamma: 0.9
  policy_kwargs: "dict(net_arch=[64, 64])"

ThrowArmBasketResidual-v0:
  # The basket's per-step torque residual: as ThrowArmResidual-v0.
  n_timesteps: 100000
  n_envs: 2
  policy: 'MlpPolicy'
  env_kwargs: {preset: realistic, tracking_weight: !!float 1e-4}
  monitor_kwargs: dict(info_keywords=('is_success', 'landing_error'))
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 128
  learning_starts: 1000
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  ent_coef: 'auto_0.001'
  policy_kwargs: "dict(net_arch=[64, 64])"

ThrowArmMatch-v0:
  # The learned adaptive policy: an MLP over the match's history (agents/match.py), trained
  # over a mixture of robots from nominal to hard (one preset drawn per match) so that one
  # policy serves every robot. Each step is a whole throw; a match is 5 of them. gamma 0.5:
  # a correction pays on its own throw, and the next throws see where it landed. 10,000
  # throws (2,000 matches): the budget a five-seed sweep affords on 2 cores in an hour.
  # correction_cost 0.1 per unit of squared action (1 mm of landing error is 0.1): without it
  # the release's speed and angle drift together along throws that land alike (a residual
  # over the classical update put +0.93, +0.92 on a nominal robot's first throw; two seeds,
  # worse than the classical update in every condition: docs/results.md).
  n_timesteps: 10000
  n_envs: 2
  policy: 'MlpPolicy'
  env_kwargs: {preset: [nominal, realistic, hard], correction_cost: 0.1}
  monitor_kwargs: dict(info_keywords=('is_success', 'landing_error'))
  learning_rate: !!float 1e-3
  buffer_size: 50000
  batch_size: 256
  learning_starts: 500
  train_freq: 1
  gradient_steps: 1
  gamma: 0.5
  policy_kwargs: "dict(net_arch=[128, 128])"
