# RecurrentPPO (sb3-contrib) hyperparameters in RL Baselines3 Zoo format, keyed by env id.
#   python scripts/train.py --env ThrowArmMatch-v0 --algo ppo_lstm
#   python -m rl_zoo3.train --algo ppo_lstm --env ThrowArmMatch-v0 --gym-packages agents -conf agents/hyperparams/ppo_lstm.yml
ThrowArmMatch-v0:
  # A policy that reads its misses through its own memory: an LSTM over the match's
  # observations (which carry the past throws as well), reset at every match. The robot mixture
  # and the budget are SAC's (sac.yml): 10,000 throws, 2,000 matches of 5. n_steps 100 per env:
  # 20 whole matches per env and rollout; gamma 0.5 as SAC's.
  n_timesteps: 10000
  n_envs: 2
  policy: 'MlpLstmPolicy'
  env_kwargs: {preset: [nominal, realistic, hard], correction_cost: 0.1}
  monitor_kwargs: dict(info_keywords=('is_success', 'landing_error'))
  learning_rate: !!float 3e-4
  n_steps: 100
  batch_size: 100
  n_epochs: 10
  gamma: 0.5
  gae_lambda: 0.95
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=64, log_std_init=-1.0)"
