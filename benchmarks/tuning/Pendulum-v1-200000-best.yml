# study gr2po-Pendulum-v1-200000: trial 27 of 40 (22 complete, 18 pruned), best mean eval reward -138.66
advantage_clip: 2.0
batch_size: 512
clip_range: 0.2
ent_coef: 0.0011859500374723946
gamma: 0.9991006810226418
learning_rate: 0.0010129787552386094
n_envs: 8
n_epochs: 5
n_steps: 256
policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-0.01870599596846717)
target_kl: null

