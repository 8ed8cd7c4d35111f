# study gr2po-Swimmer-v5-150000: trial 11 of 12 (7 complete, 5 pruned), best mean eval reward 39.70
advantage_clip: 1.0
batch_size: 2048
clip_range: 0.1
ent_coef: 1.4186250509019025e-07
gamma: 0.9588271102639405
learning_rate: 0.0015427147948359338
n_envs: 8
n_epochs: 1
n_steps: 512
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.Tanh, log_std_init=-0.649)
target_kl: 0.1

