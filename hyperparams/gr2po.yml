# GR2PO hyperparameters for RL Baselines3 Zoo (python -m rl_zoo3.train --algo gr2po --env ENV).
#
# VALIDATED entries are a benchmark configuration measured by `python -m sb3_gr2po.benchmark run SUITE` on the
# reported seeds 42-46; their comment states the mean +- sample std of those rows (deterministic evaluation, 10
# episodes, frozen normalisation), n_timesteps is that budget, and tests/test_hyperparams.py checks both, and the
# entry against the benchmark's configuration. TUNED and VALIDATED entries are a trial of a 40-trial study
# (benchmarks/tuning/tune.sh: TPE with the study's own seed, median pruner on 10 evaluations, tuning seeds >= 1000)
# chosen among the study's five best on fresh seeds 2000-2002: Hopper-v5, HalfCheetah-v5 and Ant-v5 (1M transitions,
# EnvPool, suite mujoco-1m), CartPole-v1 (50k) and Pendulum-v1 (200k; both on gymnasium's envs, suite small-tasks). The
# other validated entries are the setting their study ran under, which none of its trials beat on the fresh seeds
# (InvertedPendulum-v5: small-tasks; Walker2d-v5: mujoco-1m, the benchmark's gr2po/default). The locomotion entries
# hold on EnvPool (without it the zoo falls back to gymnasium's envs, not measured).
# The entries that say "tuned at" come from early Optuna studies (TPE sampler seed 0, 4 evaluations x 10 episodes
# per trial, 8-16 trials, small budgets, no VecNormalize) and have not been validated on held-out seeds. All trials
# are in benchmarks/tuning/gr2po-ENV-BUDGET-trials.csv, each env's report CSV and best trial (converted by the zoo
# converter) next to them. NOT TUNED entries say what they were derived from.
# Every other entry is NOT VALIDATED and says so on the line above its name.

# NOT VALIDATED: the zoo's fallback for an env without an entry: GR2PO's constructor defaults, on the constructor's
# own group of 4 envs (rounded from the Hopper-v5 study's trial 38 and measured on four MuJoCo tasks at 1M
# transitions: docs/experiments.md, the diagnosis's point 7; not on other tasks).
default:
  n_envs: 4
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

# validated at 50k transitions: eval 492 +- 17 (mean +- sample std over seeds 42-46) as the benchmark's
# gr2po/cartpole-50k-trial-26 (small-tasks: benchmarks/results/small-tasks.csv, docs/benchmark.md). TUNED: trial 26 of
# the study gr2po-CartPole-v1-50000 (benchmarks/tuning/, 50k transitions a trial, 40 trials, gymnasium envs), chosen
# among its five best on fresh seeds 2000-2002 (validation-small: 500 on each; its setting, raw observations, 500, 500, 492).
CartPole-v1:
  n_envs: 8
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  normalize_observations: false  # as its study ran (raw observations)
  n_steps: 512
  batch_size: 64
  n_epochs: 20
  learning_rate: 0.0001765346457814518
  clip_range: 0.4
  advantage_clip: 5.0
  ent_coef: 0.0007037111625323954
  gamma: 0.9735698122163658
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.3712124872894322)"
  target_kl: null  # 0.1.0's default, which its study ran under

# validated at 200k transitions: eval -255 +- 69 (mean +- sample std over seeds 42-46) as the benchmark's
# gr2po/pendulum-200k-trial-37 (small-tasks: benchmarks/results/small-tasks.csv, docs/benchmark.md); RL Zoo's PPO
# there -209 +- 72, the constructor's defaults with raw observations
# (constructor-raw-obs) -1008 +- 57. TUNED: trial 37 of the study
# gr2po-Pendulum-v1-200000 (benchmarks/tuning/, 200k transitions a trial, 40 trials, gymnasium envs, observation
# normalisation), chosen among its five best on fresh seeds 2000-2002 (validation-small: -121, -123, -130).
Pendulum-v1:
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.00035729698912147185
  clip_range: 0.2
  advantage_clip: 2.0
  ent_coef: 4.6625714076713336e-05
  gamma: 0.9995651708015184
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=0.28058563328305386)"
  target_kl: null  # 0.1.0's default, which its study ran under

# validated at 100k transitions: eval 1000 +- 0 (mean +- sample std over seeds 42-46) as the benchmark's
# gr2po/gymnasium-obs-norm (small-tasks: benchmarks/results/small-tasks.csv, docs/benchmark.md): 0.1.0's constructor
# defaults on 16 gymnasium envs with observation normalisation, the setting of the study gr2po-InvertedPendulum-v5-100000
# (benchmarks/tuning/, 40 trials), none of whose five best beat it on fresh seeds 2000-2002 (validation-small). NOT TUNED.
InvertedPendulum-v5:
  n_envs: 16
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  # 0.1.0's constructor defaults, written out (they are no longer the constructor's)
  learning_rate: 3.0e-4
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  clip_range: 0.2
  advantage_clip: 3.0
  ent_coef: 0.0
  target_kl: null

# tuned at 100k transitions, 12 trials (8 complete, 4 pruned); best trial 9: eval 6669.5
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
InvertedDoublePendulum-v5:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize_observations: false  # as its study ran (raw observations)
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  learning_rate: 0.0008701874998466321
  clip_range: 0.4
  advantage_clip: 2.0
  ent_coef: 9.547639450398764e-05
  target_kl: 0.1
  gamma: 0.9948275467880092
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-1.634)"

# tuned at 100k transitions, 12 trials (11 complete, 1 pruned); best trial 8: eval -6.05
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Reacher-v5:
  n_envs: 64
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize_observations: false  # as its study ran (raw observations)
  n_steps: 32
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0002592542510628944
  clip_range: 0.4
  advantage_clip: 5.0
  ent_coef: 2.526869200609062e-08
  target_kl: 0.02
  gamma: 0.9987631579801891
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-1.158)"

# tuned at 150k transitions, 12 trials (7 complete, 5 pruned); best trial 11: eval 39.7
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Swimmer-v5:
  n_envs: 8
  n_timesteps: !!float 1.5e5
  policy: 'MlpPolicy'
  normalize_observations: false  # as its study ran (raw observations)
  n_steps: 512
  batch_size: 2048
  n_epochs: 1
  learning_rate: 0.0015427147948359338
  clip_range: 0.1
  advantage_clip: 1.0
  ent_coef: 1.4186250509019025e-07
  target_kl: 0.1
  gamma: 0.9588271102639405
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.Tanh, log_std_init=-0.649)"

# validated at 1M transitions: eval 1114 +- 333 (mean +- sample std over seeds 42-46) as the benchmark's
# gr2po/hopper-1m-trial-38 (mujoco-1m: benchmarks/results/mujoco-1m.csv, docs/benchmark.md). TUNED: trial 38 of
# the study gr2po-Hopper-v5-1000000 (benchmarks/tuning/, 1M transitions a trial, 40 trials and 2 failed and re-run, on EnvPool), chosen
# among its five best on fresh seeds 2000-2002 (validation-1m: 1051, 2879, 2705; the default there 667).
Hopper-v5:
  n_envs: 4
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  envpool: true
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 1024
  batch_size: 4096
  n_epochs: 5
  learning_rate: 0.0005004462888267876
  clip_range: 0.3
  advantage_clip: 1.0
  ent_coef: 0.006504182594442559
  target_kl: 0.1
  gamma: 0.9998909892739297
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.701729960684933)"

# validated at 1M transitions: eval 3206 +- 297 (mean +- sample std over seeds 42-46) as the benchmark's
# gr2po/halfcheetah-1m-trial-35 (mujoco-1m: benchmarks/results/mujoco-1m.csv, docs/benchmark.md); the default there
# 3131 +- 673 (level: Welch p = 0.83), PPO on the same sampler 3196 +- 1929, RL Zoo's PPO 6208 +- 424. TUNED: trial 35
# of the study gr2po-HalfCheetah-v5-1000000 (benchmarks/tuning/, 1M transitions a trial, 40 trials and 2 failed and re-run, on EnvPool),
# chosen among its five best on fresh seeds 2000-2002 (validation-1m: 3749, 3309, 3687; the default there 3037,
# 2303, 3409).
HalfCheetah-v5:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  envpool: true
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 512
  batch_size: 128
  n_epochs: 20
  learning_rate: 8.80444060359161e-05
  clip_range: 0.4
  advantage_clip: 2.0
  ent_coef: 1.092923671626822e-08
  target_kl: 0.1
  gamma: 0.9788395407658974
  policy_kwargs: "dict(net_arch=[256, 256, 128], activation_fn=nn.Tanh, log_std_init=-1.650562374833181)"

# validated at 1M transitions: eval 383 +- 36 (mean +- sample std over seeds 42-46) as the benchmark's
# gr2po/default (mujoco-1m: benchmarks/results/mujoco-1m.csv, docs/benchmark.md): 0.1.0's constructor defaults on
# 16 EnvPool envs with observation normalisation. NOT TUNED: the study gr2po-Walker2d-v5-1000000 (40 trials) found
# nothing better; on fresh seeds 2000-2002 (validation-1m) its five best trials give means of 418, 378, 314, 274 and
# 211, this setting 590 (840, 484, 446). Through the zoo on the fresh seed 3000 (benchmarks/zoo_check.py): 252,
# outside the 95 % prediction interval of the first line (274 to 492): seeds spread more than the five above show.
Walker2d-v5:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  envpool: true
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  # 0.1.0's constructor defaults, written out (they are no longer the constructor's)
  learning_rate: 3.0e-4
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  clip_range: 0.2
  advantage_clip: 3.0
  ent_coef: 0.0
  target_kl: null

# tuned at 100k transitions, 8 trials (7 complete, 1 pruned); best trial 7: eval -37.4
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Pusher-v5:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize_observations: false  # as its study ran (raw observations)
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: 4.667572700589468e-05
  clip_range: 0.3
  advantage_clip: 2.0
  ent_coef: 0.002181725444888674
  target_kl: 0.02
  gamma: 0.9998943813187566
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-1.159)"

# validated at 1M transitions: eval 1292 +- 405 (mean +- sample std over seeds 42-46) as the benchmark's
# gr2po/ant-1m-trial-32 (mujoco-1m: benchmarks/results/mujoco-1m.csv, docs/benchmark.md); the default there
# 1381 +- 152 (level: Welch p = 0.66), PPO on the same sampler 587 +- 195, RL Zoo's PPO 344 +- 66. TUNED:
# trial 32 of the study gr2po-Ant-v5-1000000 (benchmarks/tuning/, 1M transitions a trial, 40 trials and 3 failed and
# re-run, on EnvPool), chosen among its five best and its sixth on fresh seeds 2000-2002 (validation-1m: 1630, 1466, 1342;
# the default there 1253, 1063, 1281).
Ant-v5:
  n_envs: 256
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  envpool: true
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 64
  batch_size: 512
  n_epochs: 5
  learning_rate: 0.0006598426720733428
  clip_range: 0.3
  advantage_clip: 2.0
  ent_coef: 2.2331642142416414e-07
  target_kl: 0.05
  gamma: 0.9948260768109013
  policy_kwargs: "dict(net_arch=[256, 256, 128], activation_fn=nn.ReLU, log_std_init=-1.2248576649508303)"

# NOT TUNED, NOT VALIDATED (too slow to measure on 2 cores): the Walker2d-v5 entry's configuration (once Ant-v5's too)
# (0.1.0's constructor defaults on 16 EnvPool envs with observation normalisation) at the zoo's usual 10M budget.
Humanoid-v5:
  n_envs: 16
  n_timesteps: !!float 1e7
  policy: 'MlpPolicy'
  envpool: true
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  # 0.1.0's constructor defaults, written out (they are no longer the constructor's)
  learning_rate: 3.0e-4
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  clip_range: 0.2
  advantage_clip: 3.0
  ent_coef: 0.0
  target_kl: null

# NOT TUNED, NOT VALIDATED: RL Zoo's PPO settings for Atari games (those GR2PO has: no value function), so that
# `--env PongNoFrameskip-v4` (any Atari id) finds an entry: the zoo reads `atari` before `default` for them.
atari:
  env_wrapper:
    - stable_baselines3.common.atari_wrappers.AtariWrapper
  frame_stack: 4
  policy: 'CnnPolicy'
  n_envs: 8
  n_steps: 128
  n_epochs: 4
  batch_size: 256
  n_timesteps: !!float 1e7
  learning_rate: lin_2.5e-4
  clip_range: lin_0.1
  ent_coef: 0.01
  gamma: 0.99
