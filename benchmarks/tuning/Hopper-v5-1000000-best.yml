# study gr2po-Hopper-v5-1000000: trial 38 of 42 (15 complete, 25 pruned), best mean eval reward 2361.21
advantage_clip: 1.0
batch_size: 4096
clip_range: 0.3
ent_coef: 0.006504182594442559
gamma: 0.9998909892739297
learning_rate: 0.0005004462888267876
n_envs: 4
n_epochs: 5
n_steps: 1024
policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.701729960684933)
target_kl: 0.1

