# --conf-file of the studies at real budgets (tune.sh with CONF=benchmarks/tuning/envpool.yml): the
# four locomotion tasks on EnvPool with running observation normalisation, as the benchmark's
# gr2po/default configuration. Optuna's sampler (zoo_plugins/hyperparams_opt.py) sets everything else,
# the group size included.
Hopper-v5: &locomotion
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  envpool: true
  normalize: "{'norm_obs': True, 'norm_reward': False}"
Walker2d-v5: *locomotion
HalfCheetah-v5: *locomotion
Ant-v5: *locomotion
