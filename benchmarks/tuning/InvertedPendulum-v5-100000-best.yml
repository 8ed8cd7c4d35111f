# study gr2po-InvertedPendulum-v5-100000: trial 3 of 40 (22 complete, 18 pruned), best mean eval reward 1000.00
advantage_clip: 3.0
batch_size: 256
clip_range: 0.4
ent_coef: 0.0003899906702612826
gamma: 0.9633473803872471
learning_rate: 0.0007396107148275767
n_envs: 32
n_epochs: 5
n_steps: 64
policy_kwargs: dict(net_arch=[256, 256, 128], activation_fn=nn.Tanh, log_std_init=-0.9560262845440457)
target_kl: 0.02

