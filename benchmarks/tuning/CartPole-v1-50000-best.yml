# study gr2po-CartPole-v1-50000: trial 14 of 40 (25 complete, 15 pruned), best mean eval reward 500.00
advantage_clip: 5.0
batch_size: 64
clip_range: 0.1
ent_coef: 0.0020881827860652863
gamma: 0.9986709854643212
learning_rate: 0.00014193536882623102
n_envs: 4
n_epochs: 10
n_steps: 512
policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.3606505795691555)
target_kl: null

