# study gr2po-InvertedDoublePendulum-v5-100000: trial 9 of 12 (8 complete, 4 pruned), best mean eval reward 6669.49
advantage_clip: 2.0
batch_size: 1024
clip_range: 0.4
ent_coef: 9.547639450398764e-05
gamma: 0.9948275467880092
learning_rate: 0.0008701874998466321
n_envs: 8
n_epochs: 10
n_steps: 256
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-1.634)
target_kl: 0.1

