# study gr2po-Ant-v5-100000: trial 5 of 6 (6 complete, 0 pruned), best mean eval reward 997.72
advantage_clip: 5.0
batch_size: 32768
clip_range: 0.2
ent_coef: 8.523942334024772e-07
gamma: 0.9906038898326197
learning_rate: 1.0837723410493378e-05
n_envs: 64
n_epochs: 1
n_steps: 512
policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=0.460)
target_kl: null

