# study gr2po-Walker2d-v5-1000000: trial 37 of 40 (23 complete, 17 pruned), best mean eval reward 412.70
advantage_clip: 1.0
batch_size: 128
clip_range: 0.1
ent_coef: 8.078447776053429e-08
gamma: 0.998771196637145
learning_rate: 0.0008262207420006513
n_envs: 8
n_epochs: 5
n_steps: 64
policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.5124061621120546)
target_kl: 0.05

