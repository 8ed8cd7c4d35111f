# study gr2po-Ant-v5-1000000: best trial 15 of 43 (32 complete, 8 pruned), mean eval reward 2024.48
advantage_clip: 2.0
batch_size: 512
clip_range: 0.3
ent_coef: 9.960686030738967e-08
gamma: 0.9992343746474676
learning_rate: 0.00015571649482174515
n_envs: 256
n_epochs: 5
n_steps: 64
policy_kwargs: dict(net_arch=[256, 256, 128], activation_fn=nn.ReLU, log_std_init=-1.998056975429603)
target_kl: 0.1

