# study gr2po-Pusher-v5-100000: trial 7 of 8 (7 complete, 1 pruned), best mean eval reward -37.42
advantage_clip: 2.0
batch_size: 256
clip_range: 0.3
ent_coef: 0.002181725444888674
gamma: 0.9998943813187566
learning_rate: 4.667572700589468e-05
n_envs: 8
n_epochs: 10
n_steps: 128
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-1.159)
target_kl: 0.02

