# --conf-file of the studies of the small tasks (tune.sh with CONF=benchmarks/tuning/small-tasks.yml): gymnasium's
# envs in a DummyVecEnv, as their hyperparams/gr2po.yml entries ship; running observation normalisation for the
# continuous ones (as the locomotion studies). Optuna's sampler (zoo_plugins/hyperparams_opt.py) sets everything
# else, the group size included; n_timesteps is a placeholder the zoo requires (tune.sh's budget replaces it).
CartPole-v1:
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  normalize_observations: false  # raw observations, as the study's 40 trials ran (before normalize_observations)
Pendulum-v1: &continuous
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
InvertedPendulum-v5: *continuous
InvertedDoublePendulum-v5: *continuous
