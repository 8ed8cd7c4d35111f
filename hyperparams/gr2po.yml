# GR2PO hyperparameters for RL Baselines3 Zoo (python -m rl_zoo3.train --algo gr2po --env ENV).
#
# TUNED entries come from Optuna studies run with benchmarks/tuning/tune.sh (TPE sampler, median
# pruner, sampler seed 0, the zoo's own evaluation: 4 evaluations x 10 episodes per trial) on the
# project's 2-core CPU machine. All trials are in benchmarks/tuning/gr2po-ENV-BUDGET-trials.csv;
# each env's report CSV and best trial (converted by the zoo converter) are next to them. Budgets
# are SMALL (the "tuned at" line): these values are the best found at that budget, n_timesteps is
# that budget, and they have not been validated on longer runs or on held-out seeds.
# Studies ran without VecNormalize.
# NOT TUNED entries say what they were derived from.
# None of the entries below is validated: each says so on the line above its name. A validated entry
# will state its n_timesteps as the budget it was validated at and its mean +- std on >= 3 fresh seeds.

default:
  # not tuned: GR2PO's constructor defaults, smaller rollouts
  n_envs: 16
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_steps: 64
  batch_size: 256

# tuned at 20k transitions, 16 trials (8 complete, 8 pruned); best trial 5: eval 500.0 (the maximum)
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
CartPole-v1:
  n_envs: 8
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0018728574852125367
  clip_range: 0.4
  advantage_clip: 2.0
  ent_coef: 2.1427023420364567e-07
  target_kl: 0.1
  gamma: 0.9952134173452422
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.385)"

# tuned at 150k transitions, 16 trials (10 complete, 6 pruned); best trial 13: eval -137.1
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Pendulum-v1:
  n_envs: 8
  n_timesteps: !!float 1.5e5
  policy: 'MlpPolicy'
  n_steps: 256
  batch_size: 1024
  n_epochs: 20
  learning_rate: 0.00022217879646398107
  clip_range: 0.1
  advantage_clip: 1.0
  ent_coef: 3.6080951572955263e-06
  target_kl: 0.1
  gamma: 0.9998056343843269
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=0.386)"

# tuned at 50k transitions, 16 trials (8 complete, 8 pruned); best trial 1: eval 1000.0 (the maximum)
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
InvertedPendulum-v5:
  n_envs: 8
  n_timesteps: !!float 5e4
  policy: 'MlpPolicy'
  n_steps: 512
  batch_size: 1024
  n_epochs: 10
  learning_rate: 0.0028075134263740196
  clip_range: 0.4
  advantage_clip: 2.0
  ent_coef: 4.5946332062881026e-08
  target_kl: 0.1
  gamma: 0.9998171590661542
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.488)"

# tuned at 100k transitions, 12 trials (8 complete, 4 pruned); best trial 9: eval 6669.5
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
InvertedDoublePendulum-v5:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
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

# tuned at 150k transitions, 14 trials (7 complete, 7 pruned); best trial 5: eval 629.8
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Hopper-v5:
  n_envs: 8
  n_timesteps: !!float 1.5e5
  policy: 'MlpPolicy'
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0018728574852125367
  clip_range: 0.4
  advantage_clip: 2.0
  ent_coef: 2.1427023420364567e-07
  target_kl: 0.1
  gamma: 0.9952134173452422
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.385)"

# tuned at 100k transitions, 10 trials (9 complete, 1 pruned); best trial 7: eval -0.1. GR2PO did
# NOT learn to run at this budget (random policy: about -290; the best trial stands still): these
# are the best of a weak study, not a recommendation.
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
HalfCheetah-v5:
  n_envs: 64
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_steps: 256
  batch_size: 4096
  n_epochs: 1
  learning_rate: 0.0005452240308293152
  clip_range: 0.2
  advantage_clip: 5.0
  ent_coef: 9.968931759977126e-05
  target_kl: 0.1
  gamma: 0.9998887862637554
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.817)"

# tuned at 150k transitions, 10 trials (8 complete, 2 pruned); best trial 1: eval 321.3
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Walker2d-v5:
  n_envs: 8
  n_timesteps: !!float 1.5e5
  policy: 'MlpPolicy'
  n_steps: 512
  batch_size: 1024
  n_epochs: 10
  learning_rate: 0.0028075134263740196
  clip_range: 0.4
  advantage_clip: 2.0
  ent_coef: 4.5946332062881026e-08
  target_kl: 0.1
  gamma: 0.9998171590661542
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.488)"

# tuned at 100k transitions, 8 trials (7 complete, 1 pruned); best trial 7: eval -37.4
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Pusher-v5:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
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

# tuned at 100k transitions, 6 trials (6 complete); best trial 5: eval 997.7. Caution: Ant-v5's
# healthy reward alone gives about 1000 for surviving 1000 steps, and this trial's tiny learning
# rate with 1 epoch barely moves the initial policy: the study found "don't fall", not locomotion.
# NOT VALIDATED on fresh seeds: the winner of a small study whose first trials were TPE's seed-0 start-up
# (identical across studies); the issue on learning re-tunes it at real budgets.
Ant-v5:
  n_envs: 64
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_steps: 512
  batch_size: 32768
  n_epochs: 1
  learning_rate: 1.0837723410493378e-05
  clip_range: 0.2
  advantage_clip: 5.0
  ent_coef: 8.523942334024772e-07
  target_kl: null
  gamma: 0.9906038898326197
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=0.460)"

# NOT TUNED (too slow to tune meaningfully on 2 cores): Walker2d-v5's tuned values, the closest
# tuned task (bipedal), with 16 envs, VecNormalize and the zoo's usual 10M budget. Nothing measured.
# NOT VALIDATED: not tuned at all (above); nothing measured.
Humanoid-v5:
  n_envs: 16
  n_timesteps: !!float 1e7
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 512
  batch_size: 2048
  n_epochs: 10
  learning_rate: 0.0028075134263740196
  clip_range: 0.4
  advantage_clip: 2.0
  ent_coef: 4.5946332062881026e-08
  target_kl: 0.1
  gamma: 0.9998171590661542
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.488)"
