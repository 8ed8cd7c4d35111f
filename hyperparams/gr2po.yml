# placeholder, replaced by tuned entries
default:
  n_envs: 16
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_steps: 64
  batch_size: 256
CartPole-v1:
  n_envs: 16
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  n_steps: 64
  batch_size: 256
