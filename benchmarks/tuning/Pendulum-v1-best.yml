# study gr2po-Pendulum-v1-150000: trial 13 of 16 (10 complete, 6 pruned), best mean eval reward -137.14
advantage_clip: 1.0
batch_size: 1024
clip_range: 0.1
ent_coef: 3.6080951572955263e-06
gamma: 0.9998056343843269
learning_rate: 0.00022217879646398107
n_envs: 8
n_epochs: 20
n_steps: 256
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=0.386)
target_kl: 0.1

