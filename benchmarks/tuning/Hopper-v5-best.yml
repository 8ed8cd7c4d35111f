# study gr2po-Hopper-v5-150000: trial 5 of 14 (7 complete, 7 pruned), best mean eval reward 629.75
advantage_clip: 2.0
batch_size: 256
clip_range: 0.4
ent_coef: 2.1427023420364567e-07
gamma: 0.9952134173452422
learning_rate: 0.0018728574852125367
n_envs: 8
n_epochs: 10
n_steps: 128
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.385)
target_kl: 0.1

