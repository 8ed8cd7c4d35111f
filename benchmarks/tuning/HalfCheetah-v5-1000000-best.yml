# study gr2po-HalfCheetah-v5-1000000: best trial 35 of 42 (24 complete, 16 pruned), mean eval reward 4205.74
advantage_clip: 2.0
batch_size: 128
clip_range: 0.4
ent_coef: 1.092923671626822e-08
gamma: 0.9788395407658974
learning_rate: 8.80444060359161e-05
n_envs: 16
n_epochs: 20
n_steps: 512
policy_kwargs: dict(net_arch=[256, 256, 128], activation_fn=nn.Tanh, log_std_init=-1.650562374833181)
target_kl: 0.1

