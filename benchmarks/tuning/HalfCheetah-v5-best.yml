# study gr2po-HalfCheetah-v5-100000: trial 7 of 10 (9 complete, 1 pruned), best mean eval reward -0.12
advantage_clip: 5.0
batch_size: 4096
clip_range: 0.2
ent_coef: 9.968931759977126e-05
gamma: 0.9998887862637554
learning_rate: 0.0005452240308293152
n_envs: 64
n_epochs: 1
n_steps: 256
policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.817)
target_kl: 0.1

