# study gr2po-Reacher-v5-100000: trial 8 of 12 (11 complete, 1 pruned), best mean eval reward -6.05
advantage_clip: 5.0
batch_size: 512
clip_range: 0.4
ent_coef: 2.526869200609062e-08
gamma: 0.9987631579801891
learning_rate: 0.0002592542510628944
n_envs: 64
n_epochs: 10
n_steps: 32
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-1.158)
target_kl: 0.02

