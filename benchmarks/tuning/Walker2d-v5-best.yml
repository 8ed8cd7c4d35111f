# study gr2po-Walker2d-v5-150000: trial 1 of 10 (8 complete, 2 pruned), best mean eval reward 321.33
advantage_clip: 2.0
batch_size: 1024
clip_range: 0.4
ent_coef: 4.5946332062881026e-08
gamma: 0.9998171590661542
learning_rate: 0.0028075134263740196
n_envs: 8
n_epochs: 10
n_steps: 512
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.488)
target_kl: 0.1

