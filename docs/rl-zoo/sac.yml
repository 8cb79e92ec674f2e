# RL Baselines3 Zoo hyperparameters for smcspo-gym:
#   rl_zoo3 train --algo sac --env PUMA560-v0 --gym-packages smcspo_gym -conf docs/rl-zoo/sac.yml
# PUMA560-v0: residual SAC on top of SMCSPO with the SB3 settings of `smcspo-train`'s default run
# (smcspo_gym.rl.config.default_hyperparameters): 64x64 networks, gamma 0.96, a residual of at most
# 30/15/8 N*m held for 10 control steps, the quadratic reward at 30 mrad. Unlike smcspo-train it
# trains on the paper's reference only (no randomised references or payloads), and the policy's
# output layer does not start at zero, so the untrained policy is not exactly SMCSPO.
PUMA560-v0:
  env_wrapper:
    - smcspo_gym.envs.wrappers.ResidualAction:
        scale: [30.0, 15.0, 8.0]
        hold_steps: 10
  env_kwargs:
    reward_error_scale: 0.03
    reward_shape: quadratic
  n_timesteps: !!float 3e4
  policy: MlpPolicy
  learning_rate: !!float 5e-4
  gamma: 0.96
  buffer_size: 200000
  learning_starts: 2000
  batch_size: 128
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.1
  policy_kwargs: "dict(net_arch=[64, 64])"
