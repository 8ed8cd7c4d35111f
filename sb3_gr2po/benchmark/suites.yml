# Suites and named configurations of `python -m sb3_gr2po.benchmark`.
#
# A *configuration* is (algo, config name) -> how the run is built: the sampler (EnvPool or
# gymnasium), the group size / number of envs, the observation/reward normalisation and the
# constructor's keyword arguments. `hyperparams: {}` means the constructor's own defaults: the
# runner resolves every default and hashes the result (`config_hash`), so a row made before a
# default changed is recognisable as stale. `zoo: ppo` reads RL Zoo's published entry for the task;
# `trial: {file, number}` a tuning trial's hyperparameters from its study's committed CSV.
#
# A *suite* is a grid: every env x every (algo, config, seeds) entry x the budget (`budget:` transitions a
# run, or `{env: transitions}` for tasks of different sizes); an entry with `envs: [...]` runs on those of
# the suite's envs only (a trial tuned on one task).
# `figures: {name: {title, entries: {algo/config: label}, reference: algo/config, at: [...]}}` draws groups of entries
# (one per ablation), each with a table of their final returns, instead of one figure of all entries; with
# `reference` (optional) the table gives each other entry's Welch p against it; `at: [transitions, ...]`
# (optional, below the budget) repeats the table at those points, read off the curves.
# `compare: [[algo/config, algo/config], ...]`: pairs of entries the report tests against each other on
# every task they share (Welch's t-test on the final eval returns).
# `paper: {source, results: [{env, algo, config, train: [mean, std], eval: [mean, std]}]}`: what the paper
# reports for some of the suite's cells; the report sets the suite's rows beside them.
# Reported seeds are 42-46 (as the paper). No tuning runs on them (tuning uses seeds >= 1000); the constructor's
# defaults were switched after one candidate's rows on them (docs/experiments.md, "Not a held-out test").
# A row's key is (env, algo, config, seed, budget in transitions, config_hash): a suite's evaluation protocol
# (`evaluations`, `eval_episodes`) is not in it, nor is `wall_clock_s` (the runner checks the seconds of a
# wall-clock suite's rows, and refuses a CSV of other seconds). Give a new protocol a suite of its own, with its
# own CSV, rather than edit one with rows.

configs:
  gr2po:
    default:
      # The diagnosis's reference (issue 9): the constructor's defaults of 0.1.0, before trial 38 replaced them
      # (`shipped` below is the constructor's defaults now), on the paper's sampler with running observation
      # normalisation (frozen for evaluation). No reward normalisation: the per-index z-score (eq. 5) makes the
      # advantages invariant to the reward scale. Its values are written out (the anchor `defaults-0-1`), so
      # it, the configurations built on it and their rows keep their meaning (and hash) when the constructor's
      # defaults change; batch_size 1024 is what batch_size=None gave its 256 x 16 rollout.
      sampler: envpool
      n_envs: 16
      normalize: {norm_obs: true, norm_reward: false}
      hyperparams: &defaults-0-1
        learning_rate: 3.0e-4
        n_steps: 256
        batch_size: 1024
        n_epochs: 10
        gamma: 0.99
        clip_range: 0.2
        advantage_clip: 3.0
        ent_coef: 0.0
        target_kl: null
    shipped:
      # The constructor's defaults as they ship (hyperparams: {} follows them) on the paper's sampler, with
      # the group the constructor builds from an env id (n_envs=4) and the actor's own observation
      # normalisation (normalize_observations="auto", no VecNormalize): GR2PO("MlpPolicy", "Hopper-v5")
      # stepped by EnvPool.
      sampler: envpool
      n_envs: 4
      hyperparams: {}
    paper:
      # The paper's setting as far as the paper states it: EnvPool and the 256-256-128 actor of its
      # Table II (Ant, Walker2d). It gives no N, T, learning rate, epochs or minibatch: the
      # constructor's defaults, with a group of 64 envs (its GPU runs stepped large groups).
      like: [gr2po, default]
      n_envs: 64
      hyperparams: {policy_kwargs: "dict(net_arch=[256, 256, 128])"}
    paper-std-1:
      # gr2po/paper with SB3's initial action noise, std 1 (log_std_init=0, the constructor's default before the
      # relative 0.37 of each dimension's half-range, chosen at 1M transitions). At 20M transitions gr2po/paper stood
      # at 502 on Walker2d, flat since 4M, its action std down to 0.04-0.05, against the paper's 5,024 at 80M
      # (issue 9, item 0); the paper gives no initial std.
      like: [gr2po, paper]
      hyperparams: {policy_kwargs: "dict(net_arch=[256, 256, 128], log_std_init=0.0)"}
    paper-ent-0.01:
      # gr2po/paper with an entropy bonus (eq. (8)'s beta, for which the paper gives no value): with std 1 instead of
      # 0.37 the noise still collapsed (0.066 at 19M) and the return stayed flat (443 at 18M), so the next question is
      # whether a bonus that holds the noise up lets the policy keep improving (issue 9, item 0)
      like: [gr2po, paper]
      hyperparams: {ent_coef: 0.01}
    issue-walker2d:
      # Issue 9's own Walker2d setting as the issue states it: EnvPool, N = 64, T = 512, minibatch 4,096, a 256-256
      # actor, observation normalisation, lr 3e-4, 10 epochs and SB3's initial std 1 (the constructor's default then).
      # The issue reports eval 4,691 +- 184 at 10M (training return 1,767) from a run that is not committed; the
      # paper settings above stay near 500 to 20M. This re-runs the claim from a committed command (issue 9, item 0).
      like: [gr2po, default]
      n_envs: 64
      hyperparams: {n_steps: 512, batch_size: 4096, policy_kwargs: "dict(net_arch=[256, 256], log_std_init=0.0)"}
    paper-T-512-minibatch-4096:
      # gr2po/paper with the issue's update size: T = 512 and minibatches of 4,096 (8 an update of 32,768 transitions,
      # 80 optimizer steps with 10 epochs: one per 410 transitions) instead of T = 256 and the constructor's 1,024 (16
      # of 16,384, 160 steps: one per 102). Everything else is gr2po/paper's, whose action std fell from 0.37 to 0.046
      # at 20M, while the issue's setting kept it at 0.78 to 10M (issue 9, item 0).
      like: [gr2po, paper]
      hyperparams: {n_steps: 512, batch_size: 4096}
    paper-T-512-minibatch-4096-std-1:
      # paper-T-512-minibatch-4096 with SB3's initial std 1: it differs from gr2po/issue-walker2d only in the actor's
      # third layer (the paper's 128 units), so with it the three runs tell apart update size, initial noise and actor.
      like: [gr2po, paper-T-512-minibatch-4096]
      hyperparams: {policy_kwargs: "dict(net_arch=[256, 256, 128], log_std_init=0.0)"}
    paper-minibatch-4096:
      # gr2po/paper with minibatches of 4,096 and its own T = 256 (4 an update, 40 optimizer steps per 16,384
      # transitions): the issue's rate of optimizer steps per transition without its longer rollout, whose zero tail
      # (eq. (3)) cuts a smaller share of the returns; with paper-T-512-minibatch-4096 it separates the two.
      like: [gr2po, paper]
      hyperparams: {batch_size: 4096}
    # Diagnosis (issue 9): one change each from gr2po/default, named for what it changes. Not the
    # paper's method unless said; run on tuning seeds (suite diagnosis-1m), never on the reported ones.
    ppo-like-update:
      # PPO same-sampler's update schedule (T = 128, minibatch 64: 320 optimizer steps per 2,048
      # transitions, 16x the default's 40 per 4,096): isolates what the critic adds.
      like: [gr2po, default]
      hyperparams: {n_steps: 128, batch_size: 64}
    minibatch-256:
      like: [gr2po, default]
      hyperparams: {batch_size: 256}
    T-128:
      like: [gr2po, default]
      hyperparams: {n_steps: 128}
    T-1024:
      # a longer rollout: a smaller share of zero-tailed (near-immediate-reward) returns per rollout
      like: [gr2po, default]
      hyperparams: {n_steps: 1024}
    N-64:
      like: [gr2po, default]
      n_envs: 64
    gamma-0.97:
      like: [gr2po, default]
      hyperparams: {gamma: 0.97}
    lr-1e-3:
      like: [gr2po, default]
      hyperparams: {learning_rate: 0.001}
    epochs-20:
      like: [gr2po, default]
      hyperparams: {n_epochs: 20}
    ent-0.01:
      like: [gr2po, default]
      hyperparams: {ent_coef: 0.01}
    group-by-episode-step:
      # not the paper's grouping (an option): the group is the transitions at the same step of their episodes
      like: [gr2po, default]
      hyperparams: {group_by: episode_step, n_steps: 1024}
    # The rest of issue 9's list (item 1), each one change from gr2po/default as it ships now:
    N-256:
      # a large group (EnvPool steps it cheaply): 16x the transitions a rollout, 1/16 the updates
      like: [gr2po, default]
      n_envs: 256
    N-1024-T-64:
      # the largest group, with T = 64 so that an update sees as many transitions as N-256's (65,536)
      like: [gr2po, default]
      n_envs: 1024
      hyperparams: {n_steps: 64}
    paper-actor:
      # the paper's 256-256-128 actor (its Table II for Ant and Walker2d) at N = 16
      like: [gr2po, default]
      hyperparams: {policy_kwargs: "dict(net_arch=[256, 256, 128])"}
    no-obs-norm:
      # no observation normalisation at all (neither VecNormalize nor the actor's own)
      like: [gr2po, default]
      normalize: null
      hyperparams: {normalize_observations: false}
    policy-obs-norm:
      # no VecNormalize: the actor normalises its own observations (NormalizingFlattenExtractor, an option
      # beyond the paper), with the statistics updated after each update instead of at every step
      like: [gr2po, default]
      normalize: null
      hyperparams: {policy_kwargs: "dict(features_extractor_class=NormalizingFlattenExtractor)"}
    obs-and-reward-norm:
      # VecNormalize's reward scaling too (the per-index z-score should make it irrelevant: a check)
      like: [gr2po, default]
      normalize: {norm_obs: true, norm_reward: true}
    lr-linear:
      # the learning rate decays linearly to 0 over the budget (RL Zoo's lin_ schedule)
      like: [gr2po, default]
      hyperparams: {learning_rate: lin_3e-4}
    target-kl-0.02:
      # the paper's KL early stop (off by default, as SB3's PPO)
      like: [gr2po, default]
      hyperparams: {target_kl: 0.02}
    # T against gamma: the zero tail of eq. (3) makes the last ~1/(1-gamma) steps of a rollout
    # near-immediate-reward advantages; with gamma-0.97, T-1024 and the default this is a 2x3 grid.
    gamma-0.999:
      like: [gr2po, default]
      hyperparams: {gamma: 0.999}
    T-1024-gamma-0.97:
      like: [gr2po, default]
      hyperparams: {n_steps: 1024, gamma: 0.97}
    T-1024-gamma-0.999:
      like: [gr2po, default]
      hyperparams: {n_steps: 1024, gamma: 0.999}
    lookahead-256:
      # not the paper's method (an option): every trained return sums at least 256 rewards
      like: [gr2po, default]
      hyperparams: {return_lookahead: 256}
    log-std-1:
      # less initial exploration noise (std 0.37 instead of 1; on these tasks' [-1, 1] actions the same
      # as the default since it became log_std_init=None, measured here before it did): on Ant-v5 the control cost of
      # std-1 actions (2.07 a step, benchmarks/results/action_cost.json) outweighs the healthy reward (0.99), so the MC return
      # teaches the default to end its episodes early
      like: [gr2po, default]
      hyperparams: {policy_kwargs: "dict(log_std_init=-1.0)"}
    log-std-0.5:
      # between the two (std 0.61)
      like: [gr2po, default]
      hyperparams: {policy_kwargs: "dict(log_std_init=-0.5)"}
    log-std-1.5:
      # past the trend (std 0.22): HalfCheetah and Ant improved at each step from 0 to -0.5 to -1
      like: [gr2po, default]
      hyperparams: {policy_kwargs: "dict(log_std_init=-1.5)"}
    log-std-1-T-1024:
      # less initial noise and a longer rollout (T-1024 was the best single change on Hopper)
      like: [gr2po, default]
      hyperparams: {n_steps: 1024, policy_kwargs: "dict(log_std_init=-1.0)"}
    lookahead-256-log-std-1:
      like: [gr2po, default]
      hyperparams: {return_lookahead: 256, policy_kwargs: "dict(log_std_init=-1.0)"}
    state-baseline:
      # not the paper's method (an option that adds a critic): the returns minus a regression of the
      # return on the state, fitted on earlier rollouts, before the per-index z-score
      like: [gr2po, default]
      hyperparams: {state_baseline: true}
    state-baseline-log-std-1:
      like: [gr2po, default]
      hyperparams: {state_baseline: true, policy_kwargs: "dict(log_std_init=-1.0)"}
    state-baseline-gae:
      # and GAE(0.95) with the fitted baseline as V_t (advantage_estimator gae_state): PPO's advantage
      # with a critic fitted on Monte-Carlo returns, z-scored per rollout index
      like: [gr2po, default]
      hyperparams: {state_baseline: true, advantage_estimator: gae_state}
    state-baseline-gae-ppo-like-update:
      # the fitted baseline with GAE and PPO same-sampler's schedule (T = 128, minibatch 64), so the
      # regressor is also fitted as often as PPO's critic: what is left of the difference to PPO is the
      # critic's targets (Monte-Carlo, zero tail) and the per-index z-score
      like: [gr2po, default]
      hyperparams: {state_baseline: true, advantage_estimator: gae_state, n_steps: 128, batch_size: 64}
    state-baseline-gae-rollout-norm:
      # and one z-score over the whole rollout instead of one per rollout index (group_by rollout):
      # PPO's advantage normalisation, per rollout
      like: [gr2po, default]
      hyperparams: {state_baseline: true, advantage_estimator: gae_state, group_by: rollout}
    state-baseline-minibatch-256:
      # with cleaner advantages, more optimizer steps per transition (160 per rollout instead of 40)
      like: [gr2po, default]
      hyperparams: {state_baseline: true, batch_size: 256}
    state-baseline-ppo-like-update:
      # and PPO same-sampler's schedule (T = 128, minibatch 64: 16x the default's steps per transition)
      like: [gr2po, default]
      hyperparams: {state_baseline: true, n_steps: 128, batch_size: 64}
    # Ablations (issue 13): config names state the one value changed from gr2po/shipped (the constructor's
    # defaults as they ship: N = 4, T = 1,024, one minibatch of 4,096, 5 epochs, clip 0.3, target_kl 0.1).
    # Group size at a fixed transition budget; the rule that keeps the update comparable: T = 1,024, 5 epochs and
    # minibatches of 4,096 (batch_size=None caps at 4,096) for every N, so every N makes at most the same number
    # of optimizer steps per transition (5 per 4,096; the shipped KL stop, target_kl 0.1, may end an update early,
    # and more likely the longer update of a larger N) and each update sees 1,024 N transitions: a larger group
    # averages each baseline over more returns and updates less often.
    "n_envs=8": {like: [gr2po, shipped], n_envs: 8}
    "n_envs=32": {like: [gr2po, shipped], n_envs: 32}
    "n_envs=128": {like: [gr2po, shipped], n_envs: 128}
    "n_envs=512": {like: [gr2po, shipped], n_envs: 512}
    # Return estimation: the paper's three signals (its return estimator is gr2po/shipped), the GAE
    # variant in both readings.
    "estimator=reward": {like: [gr2po, shipped], hyperparams: {advantage_estimator: reward}}
    "estimator=gae_group": {like: [gr2po, shipped], hyperparams: {advantage_estimator: gae_group}}
    "estimator=gae_group_index": {like: [gr2po, shipped], hyperparams: {advantage_estimator: gae_group_index}}
    # Ratio clipping, all with the shipped KL early stop (target_kl 0.1), which the no-clipping run needs;
    # epsilon = 0.3 is gr2po/shipped itself.
    "clip_range=0.1": {like: [gr2po, shipped], hyperparams: {clip_range: 0.1}}
    "clip_range=0.2": {like: [gr2po, shipped], hyperparams: {clip_range: 0.2}}
    "clip_range=none": {like: [gr2po, shipped], hyperparams: {clip_range: null}}
    # Rollout length T at the shipped N = 4: not among the paper's ablations, run for "Choosing N, T and eps"
    # (docs/experiments.md). One change from what ships, as a user makes it: batch_size=None takes the whole rollout up
    # to 4,096, so T = 256 updates on one minibatch of 1,024 (4x the shipped updates, each of 5 steps: 4x the
    # steps per transition) and T = 4,096 on four of 4,096 (a quarter of the updates, the shipped 5 steps per
    # 4,096 transitions). Each return is cut at the rollout's end (no bootstrap), so T also bounds how far ahead
    # a return sees.
    "n_steps=256": {like: [gr2po, shipped], hyperparams: {n_steps: 256}}
    "n_steps=4096": {like: [gr2po, shipped], hyperparams: {n_steps: 4096}}
    # The return-estimation ablation first run on 0.1.0's default (gr2po/default: N = 16, T = 256, gamma 0.99),
    # kept with its rows: the same comparison on a second base.
    "v0.1-estimator=reward": {like: [gr2po, default], hyperparams: {advantage_estimator: reward}}
    "v0.1-estimator=gae_group": {like: [gr2po, default], hyperparams: {advantage_estimator: gae_group}}
    "v0.1-estimator=gae_group_index": {like: [gr2po, default], hyperparams: {advantage_estimator: gae_group_index}}
    # One change each from the shipped default, toward what the Hopper study's best trials share (below):
    gamma-0.9995:
      # a horizon beyond the rollout: with T = 256 the return is nearly the undiscounted rest of the rollout
      like: [gr2po, default]
      hyperparams: {gamma: 0.9995}
    N-4:
      # a group of 4 (the search space's smallest): 1,024 transitions an update, 4x the updates of N = 16
      like: [gr2po, default]
      n_envs: 4
    advantage-clip-1:
      # truncation of eq. (6) at 1 instead of 3: most advantages of a small group are then +-1
      like: [gr2po, default]
      hyperparams: {advantage_clip: 1.0}
    study-consensus:
      # Not a trial: one candidate default for all four tasks (issue 9, item 3), on tuning seeds, drawn
      # from the Hopper study's five best trials when this was written (32, 23, 28, 3 and 10 of
      # benchmarks/tuning/gr2po-Hopper-v5-1000000-trials.csv, before 38 and 41 finished). All five have
      # N = 4, 5 epochs, advantage clip 1, a tanh actor and gamma 0.9989-0.9999 (here 0.9995) and the paper's
      # 256-256-128 actor; four of them ratio clip 0.3; T, lr, minibatches and target_kl vary (here near
      # trial 32's: T = 512, 2 minibatches, lr 1e-4, target_kl 0.05). The initial noise as shipped.
      like: [gr2po, default]
      n_envs: 4
      hyperparams:
        n_steps: 512
        batch_size: 1024
        n_epochs: 5
        learning_rate: 0.0001
        clip_range: 0.3
        advantage_clip: 1.0
        gamma: 0.9995
        target_kl: 0.05
        policy_kwargs: "dict(net_arch=[256, 256, 128], activation_fn=nn.Tanh)"
    # study-consensus with a larger group: on seed 1000 N = 4 alone took HalfCheetah from 2,851 to 773 and
    # study-consensus reached -233 there, while the Walker2d study's five best all had N = 8. The minibatch
    # stays 1,024, so the optimizer steps per transition stay study-consensus's (T = 512: 2, 4 and 8
    # minibatches an update for N = 4, 8 and 16, with 4x, 2x and 1x the updates).
    study-consensus-N-8:
      like: [gr2po, study-consensus]
      n_envs: 8
    study-consensus-N-16:
      like: [gr2po, study-consensus]
      n_envs: 16
    # Validation of tuning results (issue 9): trials of the 1M studies, run by validation-1m on fresh seeds
    # (2000-2002) before one may become a yml entry; `trial:` reads a trial's hyperparameters, as the zoo
    # ran them, from its study's committed CSV (benchmarks/tuning/gr2po-ENV-1000000-trials.csv).
    # Hopper (40 trials counted: 15 complete, 25 pruned; 2 failed by the heartbeat and re-run): the study's
    # five best complete trials, 38 (2,361 on its tuning seed), 32 (2,345), 41 (1,050), 23 (1,019) and 28
    # (948); 3 (766), the sixth, was queued before 41 finished and is kept.
    hopper-1m-trial-23: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Hopper-v5-1000000-trials.csv, number: 23}}
    hopper-1m-trial-28: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Hopper-v5-1000000-trials.csv, number: 28}}
    hopper-1m-trial-3: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Hopper-v5-1000000-trials.csv, number: 3}}
    hopper-1m-trial-41: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Hopper-v5-1000000-trials.csv, number: 41}}
    hopper-1m-trial-38: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Hopper-v5-1000000-trials.csv, number: 38}}
    # Walker2d (40 trials: 23 complete, 17 pruned): the study's five best complete trials, 37 (413 on its
    # tuning seed), 5 (407), 23 (393), 22 (388) and 26 (353).
    walker2d-1m-trial-37: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Walker2d-v5-1000000-trials.csv, number: 37}}
    walker2d-1m-trial-5: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Walker2d-v5-1000000-trials.csv, number: 5}}
    walker2d-1m-trial-23: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Walker2d-v5-1000000-trials.csv, number: 23}}
    walker2d-1m-trial-22: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Walker2d-v5-1000000-trials.csv, number: 22}}
    walker2d-1m-trial-26: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Walker2d-v5-1000000-trials.csv, number: 26}}
    # HalfCheetah (42 trials: 24 complete, 16 pruned, 2 failed by the heartbeat after kills): its five best
    # complete trials, 35 (4,206 on its tuning seed), 30 (3,776), 41 (3,554), 28 (3,495) and 38 (3,426); all
    # five have ratio clip 0.4, advantage clip 2, 20 epochs, target_kl 0.1, gamma 0.979-0.990, a tanh
    # actor and an initial std of 0.19-0.35 (the default's 0.37; the study's setting reached 3,131 on 42-46).
    halfcheetah-1m-trial-35: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-HalfCheetah-v5-1000000-trials.csv, number: 35}}
    halfcheetah-1m-trial-30: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-HalfCheetah-v5-1000000-trials.csv, number: 30}}
    halfcheetah-1m-trial-41: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-HalfCheetah-v5-1000000-trials.csv, number: 41}}
    halfcheetah-1m-trial-28: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-HalfCheetah-v5-1000000-trials.csv, number: 28}}
    halfcheetah-1m-trial-38: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-HalfCheetah-v5-1000000-trials.csv, number: 38}}
    # Ant (43 trials: 32 complete, 8 pruned, 3 failed by the heartbeat and re-run): the study's five best complete
    # trials, 15 (2,024 on its tuning seed), 32 (1,787), 42 (1,757), 39 (1,628) and 35 (1,586); 20 (1,546), the sixth,
    # was queued while the study ran, before 42 and 39 finished, and is kept.
    ant-1m-trial-15: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Ant-v5-1000000-trials.csv, number: 15}}
    ant-1m-trial-20: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Ant-v5-1000000-trials.csv, number: 20}}
    ant-1m-trial-32: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Ant-v5-1000000-trials.csv, number: 32}}
    ant-1m-trial-42: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Ant-v5-1000000-trials.csv, number: 42}}
    ant-1m-trial-39: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Ant-v5-1000000-trials.csv, number: 39}}
    ant-1m-trial-35: {like: [gr2po, default], trial: {file: ../../benchmarks/tuning/gr2po-Ant-v5-1000000-trials.csv, number: 35}}
    hopper-1m-trial-32:
      # gr2po-Hopper-v5-1000000, trial 32: 2,345 on the zoo's evaluation of the tuning seed. Typed from the
      # CSV before `trial:` existed (its log_std_init differs from the trial's in the 16th digit); its
      # validation rows were made with these values.
      like: [gr2po, default]
      n_envs: 4
      hyperparams:
        n_steps: 512
        batch_size: 1024
        n_epochs: 5
        learning_rate: 7.638209911231906e-05
        clip_range: 0.3
        advantage_clip: 1.0
        ent_coef: 9.193085955431386e-05
        target_kl: 0.05
        gamma: 0.9998882549305712
        policy_kwargs: "dict(net_arch=[256, 256, 128], activation_fn=nn.Tanh, log_std_init=-0.9279070956821984)"
    # Small tasks (40-trial studies with benchmarks/tuning/small-tasks.yml: gymnasium envs, as their yml entries
    # ship; observation normalisation for the continuous tasks), run by validation-small on fresh seeds.
    gymnasium-obs-norm:
      # 0.1.0's constructor defaults on 16 gymnasium envs with running observation normalisation: the continuous
      # small tasks' studies' setting, under the trials' hyperparameters
      sampler: gymnasium
      n_envs: 16
      normalize: {norm_obs: true, norm_reward: false}
      hyperparams: *defaults-0-1  # the studies ran under 0.1.0's defaults
    # CartPole-v1 at 50k (25 complete, 15 pruned): six trials reached the maximum 500 on the tuning seed; the five
    # with the highest mean of their 10 intermediate evaluations, 26, 14, 32, 18 and 28.
    cartpole-50k-trial-26: {like: [gr2po, constructor-raw-obs], trial: {file: ../../benchmarks/tuning/gr2po-CartPole-v1-50000-trials.csv, number: 26}}
    cartpole-50k-trial-14: {like: [gr2po, constructor-raw-obs], trial: {file: ../../benchmarks/tuning/gr2po-CartPole-v1-50000-trials.csv, number: 14}}
    cartpole-50k-trial-32: {like: [gr2po, constructor-raw-obs], trial: {file: ../../benchmarks/tuning/gr2po-CartPole-v1-50000-trials.csv, number: 32}}
    cartpole-50k-trial-18: {like: [gr2po, constructor-raw-obs], trial: {file: ../../benchmarks/tuning/gr2po-CartPole-v1-50000-trials.csv, number: 18}}
    cartpole-50k-trial-28: {like: [gr2po, constructor-raw-obs], trial: {file: ../../benchmarks/tuning/gr2po-CartPole-v1-50000-trials.csv, number: 28}}
    # InvertedPendulum-v5 at 100k (22 complete, 18 pruned): 14 trials reached the maximum 1,000; the five with the
    # highest mean of their 10 intermediate evaluations, 30, 39, 14, 20 and 38.
    invertedpendulum-100k-trial-30: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-InvertedPendulum-v5-100000-trials.csv, number: 30}}
    invertedpendulum-100k-trial-39: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-InvertedPendulum-v5-100000-trials.csv, number: 39}}
    invertedpendulum-100k-trial-14: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-InvertedPendulum-v5-100000-trials.csv, number: 14}}
    invertedpendulum-100k-trial-20: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-InvertedPendulum-v5-100000-trials.csv, number: 20}}
    invertedpendulum-100k-trial-38: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-InvertedPendulum-v5-100000-trials.csv, number: 38}}
    # Pendulum-v1 at 200k (22 complete, 18 pruned): its five best complete trials, 27 (-139 on its tuning seed),
    # 26 (-149), 13 (-158), 37 (-179) and 34 (-220).
    pendulum-200k-trial-27: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-Pendulum-v1-200000-trials.csv, number: 27}}
    pendulum-200k-trial-26: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-Pendulum-v1-200000-trials.csv, number: 26}}
    pendulum-200k-trial-13: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-Pendulum-v1-200000-trials.csv, number: 13}}
    pendulum-200k-trial-37: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-Pendulum-v1-200000-trials.csv, number: 37}}
    pendulum-200k-trial-34: {like: [gr2po, gymnasium-obs-norm], trial: {file: ../../benchmarks/tuning/gr2po-Pendulum-v1-200000-trials.csv, number: 34}}
    constructor-defaults:
      # What a user gets from GR2PO("MlpPolicy", "Hopper-v5"): the constructor's defaults (hyperparams: {}
      # follows them), its own DummyVecEnv of n_envs=4 gymnasium envs, no VecNormalize (the bar of issue 9,
      # item 3); the actor normalises its observations itself (normalize_observations="auto"). Its rows made
      # under 0.1.0's defaults carry the name of the configuration that reproduces them, constructor-0.1
      # (benchmarks/relabel_rows.py).
      sampler: gymnasium
      n_envs: 4
      hyperparams: {}
    constructor-0.1:
      # GR2PO("MlpPolicy", env_id) under 0.1.0's defaults (the anchor defaults-0-1 of gr2po/default), n_envs=16,
      # with the actor's own observation normalisation
      sampler: gymnasium
      n_envs: 16
      hyperparams: *defaults-0-1
    constructor-raw-obs:
      # 0.1.0's constructor defaults before normalize_observations (raw observations): the CartPole study's
      # setting, and what constructor-defaults' earliest rows ran (the same configuration hash)
      like: [gr2po, constructor-0.1]
      hyperparams: {normalize_observations: false}
    constructor-policy-obs-norm:
      # GR2PO("MlpPolicy", env_id, policy_kwargs=dict(features_extractor_class=NormalizingFlattenExtractor)):
      # 0.1.0's constructor defaults with the actor's own observation normalisation (a candidate for item 3)
      like: [gr2po, constructor-0.1]
      hyperparams: {policy_kwargs: "dict(features_extractor_class=NormalizingFlattenExtractor)"}
    # Candidate constructor defaults for item 3, as a user would construct them (gymnasium, the actor's own
    # observation normalisation): the Hopper study's best trial on fresh seeds (38: N = 4, T = 1,024, one
    # minibatch, 5 epochs, lr 5e-4, gamma 0.99989, advantage clip 1, ratio clip 0.3, target_kl 0.1, an entropy
    # bonus of 0.0065, initial std 0.50, a 64-64 tanh actor), which on EnvPool reached Walker2d 502,
    # HalfCheetah 1,815 and Ant 777 on seeds 1000-1002 (hopper-1m-trial-38), all above PPO's constructor defaults
    # there; and the same with the constructor's group of 16 (T = 256: the same 4,096 transitions an update).
    constructor-hopper-trial-38:
      like: [gr2po, constructor-defaults]
      trial: {file: ../../benchmarks/tuning/gr2po-Hopper-v5-1000000-trials.csv, number: 38}
    constructor-hopper-trial-38-N-16:
      like: [gr2po, constructor-hopper-trial-38]
      n_envs: 16
      hyperparams: {n_steps: 256}
    # N = 16 with trial 38's T = 1,024: with gamma 0.99989 the zero tail of eq. (3) caps the return's horizon at
    # the rollout's end, so T = 256 (above) may be what lost Hopper, not N. Minibatches of 4,096 (4 an update, 61
    # updates in 1M) keep trial 38's optimizer steps per transition (N = 4: one minibatch, 244 updates).
    constructor-hopper-trial-38-N-16-T-1024:
      like: [gr2po, constructor-hopper-trial-38]
      n_envs: 16
    constructor-std-0.5:
      # the constructor's defaults with trial 38's initial noise, an std of 0.50 (log 0.5; the half-range of MuJoCo's
      # actions is 1, so this is 0.50 of it, where the defaults start at exp(-1) = 0.37): the candidate for item 3
      # that the tuning seeds of candidates-1m point to, on Hopper and Walker2d where the defaults missed their bar
      like: [gr2po, constructor-defaults]
      hyperparams: {policy_kwargs: "dict(log_std_init=-0.6931471805599453)"}
    constructor-lr-linear:
      # the constructor's defaults with the learning rate decaying linearly to 0 over the budget (the zoo's lin_): a
      # candidate for item 3 on Hopper and Walker2d, where runs lose what they learned late (fresh seed 3003 on
      # Hopper stands from 400k to 700k, then falls to 397 by 1M), on tuning seeds
      like: [gr2po, constructor-defaults]
      hyperparams: {learning_rate: lin_5e-4}
    paper-humanoid:
      # The paper's Humanoid actor (512-512-256-128, its Table II), EnvPool, a large group.
      like: [gr2po, default]
      n_envs: 256
      hyperparams: {policy_kwargs: "dict(net_arch=[512, 512, 256, 128])"}
  grpo:
    default:
      # The paper's GRPO baseline: GR2PO's headline configuration with the immediate reward
      # z-scored per rollout index, everything else equal.
      like: [gr2po, default]
      hyperparams: {advantage_estimator: reward}
    shipped:
      # the paper's GRPO baseline under the constructor's defaults as they ship (gr2po/shipped, EnvPool, N = 4)
      like: [gr2po, shipped]
      hyperparams: {advantage_estimator: reward}
    paper:
      # the same for gr2po/paper
      like: [gr2po, paper]
      hyperparams: {advantage_estimator: reward, policy_kwargs: "dict(net_arch=[256, 256, 128])"}
  ppo:
    same-sampler:
      # SB3's PPO on gr2po/default's sampler, group size, network and normalisation (written out, as PPO takes none
      # of GR2PO's hyperparameters); PPO's usual rollout size (n_steps * n_envs = 2048, SB3's default) and
      # minibatch (64, SB3's default).
      sampler: envpool
      n_envs: 16
      normalize: {norm_obs: true, norm_reward: false}
      hyperparams:
        n_steps: 128
        batch_size: 64
        policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]))"
    sb3-defaults:
      # PPO("MlpPolicy", make_vec_env(env_id, n_envs=16)): SB3's defaults (n_steps 2048, minibatch 64,
      # 10 epochs), no normalisation; the side of issue 9's bar for the constructor's defaults.
      sampler: gymnasium
      n_envs: 16
    zoo:
      # RL Zoo's published PPO entry for the task (the -v4 entry for a -v5 task where the zoo has
      # no -v5 one), on the zoo's sampler: gymnasium envs in a DummyVecEnv.
      zoo: ppo
  sac:
    zoo:
      zoo: sac
  random:
    uniform:
      # Uniformly random actions: the low end of the normalised score.
      sampler: gymnasium
      n_envs: 1

suites:
  smoke:
    description: "The runner's own end-to-end check (run by the test suite): seconds, not evidence."
    envs: [Pendulum-v1]
    budget: 20000
    evaluations: 4
    checkpoints: 4
    eval_episodes: 10
    runs:
      - {algo: gr2po, config: default, seeds: [42, 43]}
      - {algo: ppo, config: same-sampler, seeds: [42, 43]}

  mujoco-1m:
    description: "GR2PO against its GRPO baseline and PPO at 1M transitions on four MuJoCo tasks."
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
    budget: 1000000
    runs:
      - {algo: random, config: uniform, seeds: [42, 43, 44, 45, 46]}
      - {algo: gr2po, config: default, seeds: [42, 43, 44, 45, 46]}
      - {algo: grpo, config: default, seeds: [42, 43, 44, 45, 46]}
      - {algo: ppo, config: same-sampler, seeds: [42, 43, 44, 45, 46]}
      - {algo: ppo, config: zoo, seeds: [42, 43, 44]}
      # the studies' trials chosen on validation-1m's fresh seeds, reported here on the benchmark's 42-46
      - {algo: gr2po, config: hopper-1m-trial-38, seeds: [42, 43, 44, 45, 46], envs: [Hopper-v5]}
      - {algo: gr2po, config: halfcheetah-1m-trial-35, seeds: [42, 43, 44, 45, 46], envs: [HalfCheetah-v5]}
      - {algo: gr2po, config: ant-1m-trial-32, seeds: [42, 43, 44, 45, 46], envs: [Ant-v5]}
      # the constructor's defaults as they ship (item 7), on EnvPool with the constructor's N = 4, and GRPO under them
      - {algo: gr2po, config: shipped, seeds: [42, 43, 44, 45, 46]}
      - {algo: grpo, config: shipped, seeds: [42, 43, 44, 45, 46]}
    # Normalised score: 0 = uniformly random actions, 1 = PPO on the same sampler, per task.
    normalize: {low: [random, uniform], high: [ppo, same-sampler]}
    compare:  # Welch's t-test per task: the headline against PPO and GRPO, each shipped trial against the default
      - [gr2po/default, ppo/same-sampler]
      - [gr2po/default, grpo/default]
      - [gr2po/hopper-1m-trial-38, gr2po/default]
      - [gr2po/halfcheetah-1m-trial-35, gr2po/default]
      - [gr2po/ant-1m-trial-32, gr2po/default]
      - [gr2po/shipped, ppo/same-sampler]
      - [gr2po/shipped, grpo/shipped]
      - [gr2po/shipped, gr2po/default]

  defaults-1m:
    description: >-
      The constructors' defaults as a user first meets them (issue 9, item 3):
      GR2PO("MlpPolicy", env_id).learn(1_000_000) (its own 4 gymnasium envs) against PPO("MlpPolicy",
      make_vec_env(env_id, n_envs=16)).learn(1_000_000), neither with VecNormalize (GR2PO's actor normalises
      its own observations: normalize_observations="auto"), 5 seeds. For reference: the Hopper study's trial 38
      as a constructor (the candidate the defaults were rounded from, its initial std 0.50 where the defaults
      keep 0.37), 0.1.0's constructor defaults (16 envs) on the seeds they were run on, and those before
      normalize_observations (raw observations) on seed 42.
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
    budget: 1000000
    runs:
      - {algo: gr2po, config: constructor-defaults, seeds: [42, 43, 44, 45, 46]}
      - {algo: ppo, config: sb3-defaults, seeds: [42, 43, 44, 45, 46]}
      - {algo: gr2po, config: constructor-hopper-trial-38, seeds: [42, 43, 44, 45, 46]}
      - {algo: gr2po, config: constructor-0.1, seeds: [42, 43, 44]}
      # the candidate the tuning seeds point to (candidates-1m: trial 38 against the defaults on 1000-1004), on seeds
      # no choice has seen, against PPO's defaults above: it replaces the defaults only if it clears their bar here
      - {algo: gr2po, config: constructor-std-0.5, seeds: [3005, 3006, 3007, 3008, 3009]}
      - {algo: gr2po, config: constructor-raw-obs, seeds: [42]}
    compare:
      - [gr2po/constructor-defaults, ppo/sb3-defaults]
      - [gr2po/constructor-hopper-trial-38, ppo/sb3-defaults]
      - [gr2po/constructor-0.1, ppo/sb3-defaults]
      - [gr2po/constructor-defaults, gr2po/constructor-hopper-trial-38]
      - [gr2po/constructor-std-0.5, ppo/sb3-defaults]

  validation-1m:
    description: >-
      Tuning results on fresh seeds (2000-2002, neither tuning nor reported ones), at the budget they
      were tuned at, before they may ship (issue 9, item 4).
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
    budget: 1000000
    runs:
      - {algo: gr2po, config: default, seeds: [2000, 2001, 2002]}  # what a trial must beat to ship
      - {algo: gr2po, config: hopper-1m-trial-32, seeds: [2000, 2001, 2002], envs: [Hopper-v5]}
      - {algo: gr2po, config: hopper-1m-trial-23, seeds: [2000, 2001, 2002], envs: [Hopper-v5]}
      - {algo: gr2po, config: hopper-1m-trial-28, seeds: [2000, 2001, 2002], envs: [Hopper-v5]}
      - {algo: gr2po, config: hopper-1m-trial-3, seeds: [2000, 2001, 2002], envs: [Hopper-v5]}
      - {algo: gr2po, config: hopper-1m-trial-38, seeds: [2000, 2001, 2002], envs: [Hopper-v5]}
      - {algo: gr2po, config: hopper-1m-trial-41, seeds: [2000, 2001, 2002], envs: [Hopper-v5]}
      - {algo: gr2po, config: walker2d-1m-trial-37, seeds: [2000, 2001, 2002], envs: [Walker2d-v5]}
      - {algo: gr2po, config: walker2d-1m-trial-5, seeds: [2000, 2001, 2002], envs: [Walker2d-v5]}
      - {algo: gr2po, config: walker2d-1m-trial-23, seeds: [2000, 2001, 2002], envs: [Walker2d-v5]}
      - {algo: gr2po, config: walker2d-1m-trial-22, seeds: [2000, 2001, 2002], envs: [Walker2d-v5]}
      - {algo: gr2po, config: walker2d-1m-trial-26, seeds: [2000, 2001, 2002], envs: [Walker2d-v5]}
      - {algo: gr2po, config: halfcheetah-1m-trial-35, seeds: [2000, 2001, 2002], envs: [HalfCheetah-v5]}
      - {algo: gr2po, config: halfcheetah-1m-trial-30, seeds: [2000, 2001, 2002], envs: [HalfCheetah-v5]}
      - {algo: gr2po, config: halfcheetah-1m-trial-41, seeds: [2000, 2001, 2002], envs: [HalfCheetah-v5]}
      - {algo: gr2po, config: halfcheetah-1m-trial-28, seeds: [2000, 2001, 2002], envs: [HalfCheetah-v5]}
      - {algo: gr2po, config: halfcheetah-1m-trial-38, seeds: [2000, 2001, 2002], envs: [HalfCheetah-v5]}
      - {algo: gr2po, config: ant-1m-trial-15, seeds: [2000, 2001, 2002], envs: [Ant-v5]}
      - {algo: gr2po, config: ant-1m-trial-20, seeds: [2000, 2001, 2002], envs: [Ant-v5]}
      - {algo: gr2po, config: ant-1m-trial-32, seeds: [2000, 2001, 2002], envs: [Ant-v5]}
      - {algo: gr2po, config: ant-1m-trial-42, seeds: [2000, 2001, 2002], envs: [Ant-v5]}
      - {algo: gr2po, config: ant-1m-trial-39, seeds: [2000, 2001, 2002], envs: [Ant-v5]}
      - {algo: gr2po, config: ant-1m-trial-35, seeds: [2000, 2001, 2002], envs: [Ant-v5]}

  validation-small:
    description: >-
      The small tasks' studies on fresh seeds (2000-2002, neither tuning nor reported ones), at the budget
      they were tuned at, before a trial may ship as the task's yml entry (issue 9, item 4); for reference, the
      setting each study ran under (0.1.0's constructor defaults on 16 gymnasium envs, with raw observations
      for CartPole and VecNormalize's observation normalisation for the continuous tasks).
    envs: [CartPole-v1, InvertedPendulum-v5, Pendulum-v1]
    budget: {CartPole-v1: 50000, InvertedPendulum-v5: 100000, Pendulum-v1: 200000}
    runs:
      - {algo: gr2po, config: constructor-raw-obs, seeds: [2000, 2001, 2002], envs: [CartPole-v1]}
      - {algo: gr2po, config: gymnasium-obs-norm, seeds: [2000, 2001, 2002], envs: [InvertedPendulum-v5, Pendulum-v1]}
      - {algo: gr2po, config: cartpole-50k-trial-26, seeds: [2000, 2001, 2002], envs: [CartPole-v1]}
      - {algo: gr2po, config: cartpole-50k-trial-14, seeds: [2000, 2001, 2002], envs: [CartPole-v1]}
      - {algo: gr2po, config: cartpole-50k-trial-32, seeds: [2000, 2001, 2002], envs: [CartPole-v1]}
      - {algo: gr2po, config: cartpole-50k-trial-18, seeds: [2000, 2001, 2002], envs: [CartPole-v1]}
      - {algo: gr2po, config: cartpole-50k-trial-28, seeds: [2000, 2001, 2002], envs: [CartPole-v1]}
      - {algo: gr2po, config: invertedpendulum-100k-trial-30, seeds: [2000, 2001, 2002], envs: [InvertedPendulum-v5]}
      - {algo: gr2po, config: invertedpendulum-100k-trial-39, seeds: [2000, 2001, 2002], envs: [InvertedPendulum-v5]}
      - {algo: gr2po, config: invertedpendulum-100k-trial-14, seeds: [2000, 2001, 2002], envs: [InvertedPendulum-v5]}
      - {algo: gr2po, config: invertedpendulum-100k-trial-20, seeds: [2000, 2001, 2002], envs: [InvertedPendulum-v5]}
      - {algo: gr2po, config: invertedpendulum-100k-trial-38, seeds: [2000, 2001, 2002], envs: [InvertedPendulum-v5]}
      - {algo: gr2po, config: pendulum-200k-trial-27, seeds: [2000, 2001, 2002], envs: [Pendulum-v1]}
      - {algo: gr2po, config: pendulum-200k-trial-26, seeds: [2000, 2001, 2002], envs: [Pendulum-v1]}
      - {algo: gr2po, config: pendulum-200k-trial-13, seeds: [2000, 2001, 2002], envs: [Pendulum-v1]}
      - {algo: gr2po, config: pendulum-200k-trial-37, seeds: [2000, 2001, 2002], envs: [Pendulum-v1]}
      - {algo: gr2po, config: pendulum-200k-trial-34, seeds: [2000, 2001, 2002], envs: [Pendulum-v1]}

  small-tasks:
    description: >-
      GR2PO's yml entries of the small tasks (each chosen on validation-small's fresh seeds) on the reported
      seeds 42-46, at its study's budget, against the constructor's defaults (as they ship, and before
      normalize_observations: raw observations) and, where RL Zoo publishes one for the task, SB3's PPO
      with the zoo's settings.
    envs: [CartPole-v1, InvertedPendulum-v5, Pendulum-v1]
    budget: {CartPole-v1: 50000, InvertedPendulum-v5: 100000, Pendulum-v1: 200000}
    runs:
      - {algo: random, config: uniform, seeds: [42, 43, 44, 45, 46]}
      - {algo: gr2po, config: constructor-defaults, seeds: [42, 43, 44, 45, 46]}
      - {algo: gr2po, config: constructor-raw-obs, seeds: [42, 43, 44, 45, 46]}
      - {algo: ppo, config: zoo, seeds: [42, 43, 44, 45, 46], envs: [CartPole-v1, Pendulum-v1]}
      # chosen on validation-small: 500 on all three seeds (as trial 32); of the two, the higher training return
      - {algo: gr2po, config: cartpole-50k-trial-26, seeds: [42, 43, 44, 45, 46], envs: [CartPole-v1]}
      # InvertedPendulum-v5: no trial beat the study's own setting (1,000 on all three seeds; trial 39 the same)
      - {algo: gr2po, config: gymnasium-obs-norm, seeds: [42, 43, 44, 45, 46], envs: [InvertedPendulum-v5]}
      # Pendulum-v1: the best and least spread on validation-small (-121, -123, -130; the study's setting -1,070)
      - {algo: gr2po, config: pendulum-200k-trial-37, seeds: [42, 43, 44, 45, 46], envs: [Pendulum-v1]}

  mujoco-long:
    description: "GR2PO as it ships (the constructor's defaults on EnvPool, N = 4) and PPO on the same sampler at 10M transitions."
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
    budget: 10000000
    runs:
      - {algo: gr2po, config: shipped, seeds: [42, 43, 44]}
      - {algo: ppo, config: same-sampler, seeds: [42, 43, 44]}

  paper-walker2d:
    description: >-
      The paper at its own budget: Walker2d-v5, 80M transitions, the 256-256-128 actor, EnvPool,
      against its Table I (the `paper:` key below; the report sets the rows beside it). Several hours a run
      here with two runs at a time (80M at the default's 5,700 Walker2d transitions/s in mujoco-1m is 3.9 h;
      the larger actor is slower); checkpoints every 1M transitions, so it resumes across days.
    envs: [Walker2d-v5]
    budget: 80000000
    evaluations: 40
    checkpoints: 80
    runs:
      - {algo: gr2po, config: paper, seeds: [42, 43, 44]}
      - {algo: gr2po, config: paper-std-1, seeds: [42, 43, 44]}
      - {algo: gr2po, config: paper-ent-0.01, seeds: [42, 43, 44]}
    paper:
      source: "its Table I: 80M transitions, mean ± sample std over 5 seeds"
      results:
        - {env: Walker2d-v5, algo: gr2po, config: paper, train: [4399.31, 1038.48], eval: [5023.95, 737.66]}
        - {env: Walker2d-v5, algo: gr2po, config: paper-std-1, train: [4399.31, 1038.48], eval: [5023.95, 737.66]}
        - {env: Walker2d-v5, algo: gr2po, config: paper-ent-0.01, train: [4399.31, 1038.48], eval: [5023.95, 737.66]}

  issue-walker2d:
    description: >-
      Issue 9's Walker2d claim re-run from a committed command: its stated setting (gr2po/issue-walker2d) at its
      budget, 10M transitions, where it reports eval 4,691 +- 184 while gr2po/paper stays near 500; and gr2po/paper
      with one or two of its differences (update size, minibatch alone, update size with std 1), to tell which
      matters. About 50 minutes a run here; checkpoints every 1M transitions, so it resumes.
    envs: [Walker2d-v5]
    budget: 10000000
    evaluations: 20
    checkpoints: 10
    runs:
      - {algo: gr2po, config: issue-walker2d, seeds: [42, 43, 44]}
      - {algo: gr2po, config: paper-T-512-minibatch-4096, seeds: [42, 43, 44]}
      - {algo: gr2po, config: paper-minibatch-4096, seeds: [42, 43, 44]}
      - {algo: gr2po, config: paper-T-512-minibatch-4096-std-1, seeds: [42, 43, 44]}

  diagnosis-1m:
    description: >-
      Why GR2PO lags PPO at 1M transitions (issue 9): one change at a time from gr2po/default, on two
      tasks (Hopper and Walker2d, where the gap is largest), on tuning seeds (1000-1001), not the reported
      42-46: update schedule, minibatch, T, N, gamma and T x gamma, learning rate and its schedule, epochs,
      entropy, KL stop, network, normalisation, grouping.
    envs: [Hopper-v5, Walker2d-v5]
    budget: 1000000
    runs:
      - {algo: gr2po, config: default, seeds: [1000, 1001]}
      - {algo: gr2po, config: ppo-like-update, seeds: [1000, 1001]}
      - {algo: gr2po, config: minibatch-256, seeds: [1000, 1001]}
      - {algo: gr2po, config: T-128, seeds: [1000, 1001]}
      - {algo: gr2po, config: T-1024, seeds: [1000, 1001]}
      - {algo: gr2po, config: N-64, seeds: [1000, 1001]}
      - {algo: gr2po, config: gamma-0.97, seeds: [1000, 1001]}
      - {algo: gr2po, config: lr-1e-3, seeds: [1000, 1001]}
      - {algo: gr2po, config: epochs-20, seeds: [1000, 1001]}
      - {algo: gr2po, config: ent-0.01, seeds: [1000, 1001]}
      - {algo: gr2po, config: group-by-episode-step, seeds: [1000, 1001]}
      - {algo: ppo, config: same-sampler, seeds: [1000, 1001]}
      # the rest of issue 9's list, added after the rows above (made with the initial std of 1)
      - {algo: gr2po, config: N-256, seeds: [1000, 1001]}
      - {algo: gr2po, config: N-1024-T-64, seeds: [1000, 1001]}
      - {algo: gr2po, config: paper-actor, seeds: [1000, 1001]}
      - {algo: gr2po, config: no-obs-norm, seeds: [1000, 1001]}
      - {algo: gr2po, config: policy-obs-norm, seeds: [1000, 1001]}
      - {algo: gr2po, config: obs-and-reward-norm, seeds: [1000, 1001]}
      - {algo: gr2po, config: lr-linear, seeds: [1000, 1001]}
      - {algo: gr2po, config: target-kl-0.02, seeds: [1000, 1001]}
      - {algo: gr2po, config: gamma-0.999, seeds: [1000, 1001]}
      - {algo: gr2po, config: T-1024-gamma-0.97, seeds: [1000, 1001]}
      - {algo: gr2po, config: T-1024-gamma-0.999, seeds: [1000, 1001]}

  candidates-1m:
    description: >-
      Candidate defaults (issue 9) from the diagnosis, on all four tasks, on a tuning seed (1000),
      not the reported 42-46: the default, the return lookahead, less initial noise, both, and the
      fitted state baseline (alone, with GAE, with more optimizer steps, with less initial noise).
      The critic-free candidates for a new default (the initial noise) are confirmed on 1001-1002.
      Then what the Hopper study at 1M points to: its best trial on fresh seeds (38) on the other three
      tasks, its best trials' shared settings (study-consensus), one change each from 0.1.0's default
      toward them (gamma, group size, advantage clip), and study-consensus with N = 8 and 16; trial 38 as
      the constructor builds it, and the constructor's defaults rounded from it (constructor-defaults).
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
    budget: 1000000
    runs:
      - {algo: gr2po, config: default, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: lookahead-256, seeds: [1000]}
      - {algo: gr2po, config: log-std-1, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: log-std-0.5, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: log-std-1.5, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: log-std-1-T-1024, seeds: [1000]}
      - {algo: gr2po, config: lookahead-256-log-std-1, seeds: [1000]}
      - {algo: gr2po, config: state-baseline, seeds: [1000]}
      - {algo: gr2po, config: state-baseline-log-std-1, seeds: [1000]}
      - {algo: gr2po, config: state-baseline-gae, seeds: [1000]}
      - {algo: gr2po, config: state-baseline-gae-ppo-like-update, seeds: [1000]}
      - {algo: gr2po, config: state-baseline-gae-rollout-norm, seeds: [1000]}
      - {algo: gr2po, config: state-baseline-minibatch-256, seeds: [1000]}
      - {algo: gr2po, config: state-baseline-ppo-like-update, seeds: [1000]}
      - {algo: gr2po, config: hopper-1m-trial-38, seeds: [1000, 1001, 1002], envs: [Walker2d-v5, HalfCheetah-v5, Ant-v5]}
      # the constructor's defaults rounded from trial 38 with the constructor's initial std 0.37 (trial 38: 0.50),
      # on the tuning seeds before the reported ones
      - {algo: gr2po, config: constructor-defaults, seeds: [1000, 1001, 1002, 1003, 1004]}
      - {algo: gr2po, config: study-consensus, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: gamma-0.9995, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: N-4, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: advantage-clip-1, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: study-consensus-N-8, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: study-consensus-N-16, seeds: [1000, 1001, 1002]}
      # the actor's own observation normalisation instead of VecNormalize, on EnvPool and as a user constructs it
      - {algo: gr2po, config: policy-obs-norm, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: constructor-policy-obs-norm, seeds: [1000, 1001, 1002]}
      - {algo: gr2po, config: constructor-raw-obs, seeds: [1000, 1001, 1002]}  # the constructor before normalize_observations
      - {algo: gr2po, config: constructor-hopper-trial-38, seeds: [1000, 1001, 1002, 1003, 1004]}
      # seed 1000 only: it lost Hopper there (656 against N = 4's 2,795), so seeds 1001-1002 went to N = 4
      - {algo: gr2po, config: constructor-hopper-trial-38-N-16, seeds: [1000]}
      - {algo: gr2po, config: constructor-hopper-trial-38-N-16-T-1024, seeds: [1000, 1001, 1002]}
      # item 3 on fresh seeds missed the defaults' bar on Hopper and Walker2d (defaults-1m, seeds 3000-3004): the
      # defaults with a decaying learning rate, beside more tuning seeds (1003-1004, neither reported nor fresh) for
      # the defaults and trial 38 (its initial std 0.50) above, on those two tasks first. The decaying rate stopped
      # after three seeds on them: below PPO's defaults' mean in all six (Hopper 1,048, 1,046, 324; Walker2d 382, 419, 257)
      - {algo: gr2po, config: constructor-lr-linear, seeds: [1000, 1003, 1004], envs: [Hopper-v5, Walker2d-v5]}

  ablations:
    description: >-
      The paper's ablations at CPU scale (issue 13): group size, return estimation, ratio clipping (and the
      rollout length T, which the paper does not ablate), on
      Hopper and Walker2d, 3 seeds, 3M transitions, each value one change from what ships (gr2po/shipped:
      the constructor's defaults on EnvPool, N = 4): the issue asks for a budget where the default has
      learned, and at 1M it has not finished (mujoco-1m: Walker2d between 238 and 392 from 0.5M to 1M on four of
      five seeds; seed 42 at 1M Hopper 923 and Walker2d 323, at 3M here 2,502 and 1,626), so 3M. The return-estimation ablation first ran on 0.1.0's default (gr2po/default, whose curves had
      flattened by 3M: Hopper near 600 from 0.6M); its rows are kept as a second figure.
    envs: [Hopper-v5, Walker2d-v5]
    budget: 3000000
    runs:
      - {algo: gr2po, config: shipped, seeds: [42, 43, 44]}  # N = 4, the return estimator, clip 0.3: every figure's reference
      - {algo: gr2po, config: "clip_range=0.1", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "clip_range=0.2", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "clip_range=none", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "estimator=reward", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "estimator=gae_group", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "estimator=gae_group_index", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "n_envs=8", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "n_envs=32", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "n_envs=128", seeds: [42, 43, 44]}
      # 524,288 transitions an update: SB3 collects whole rollouts, so 6 updates and 3,145,728 transitions (N <= 128
      # within 0.5 % of 3M); the rows' `timesteps` is the budget, the curves' last point the count. N = 1,024 would
      # leave 3 updates in 3M: not run.
      - {algo: gr2po, config: "n_envs=512", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "n_steps=256", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "n_steps=4096", seeds: [42, 43, 44]}
      # the return-estimation ablation on 0.1.0's default (N = 16, T = 256, gamma 0.99, clip 0.2)
      - {algo: gr2po, config: default, seeds: [42, 43, 44]}
      - {algo: gr2po, config: "v0.1-estimator=reward", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "v0.1-estimator=gae_group", seeds: [42, 43, 44]}
      - {algo: gr2po, config: "v0.1-estimator=gae_group_index", seeds: [42, 43, 44]}
    figures:  # one per ablation, each with its base for reference
      group-size:
        title: "group size N (T = 1,024, minibatches of 4,096, 5 epochs)"
        at: [1000000]  # the paper's claims are about speed too: the table at 1M beside the one at 3M
        reference: gr2po/shipped
        entries: {"gr2po/shipped": N = 4 (shipped), "gr2po/n_envs=8": N = 8, "gr2po/n_envs=32": N = 32,
                  "gr2po/n_envs=128": N = 128, "gr2po/n_envs=512": N = 512}
      return-estimation:
        title: "return estimation"
        at: [1000000]  # the paper's claims are about speed too: the table at 1M beside the one at 3M
        reference: gr2po/shipped
        entries: {"gr2po/shipped": "return: GR2PO, eq. (3)-(5)", "gr2po/estimator=gae_group": "gae_group: mean return of the rollout",
                  "gr2po/estimator=gae_group_index": "gae_group_index: per-index mean", "gr2po/estimator=reward": "reward: GRPO"}
      ratio-clipping:
        title: "ratio clipping (target_kl = 0.1 for all, as shipped)"
        at: [1000000]  # the paper's claims are about speed too: the table at 1M beside the one at 3M
        reference: gr2po/shipped
        entries: {"gr2po/clip_range=0.1": "ε = 0.1", "gr2po/clip_range=0.2": "ε = 0.2", "gr2po/shipped": "ε = 0.3 (shipped)",
                  "gr2po/clip_range=none": no clipping}
      rollout-length:
        title: "rollout length T (N = 4; minibatch = the rollout up to 4,096, 5 epochs)"
        at: [1000000]  # the paper's claims are about speed too: the table at 1M beside the one at 3M
        reference: gr2po/shipped
        entries: {"gr2po/n_steps=256": T = 256, "gr2po/shipped": "T = 1,024 (shipped)", "gr2po/n_steps=4096": "T = 4,096"}
      return-estimation-0.1:
        title: "return estimation on 0.1.0's default (N = 16, T = 256, γ = 0.99)"
        reference: gr2po/default
        entries: {"gr2po/default": "return: GR2PO, eq. (3)-(5)", "gr2po/v0.1-estimator=gae_group": "gae_group: mean return of the rollout",
                  "gr2po/v0.1-estimator=gae_group_index": "gae_group_index: per-index mean", "gr2po/v0.1-estimator=reward": "reward: GRPO"}

  paper-gpu:
    description: >-
      The paper's GPU-scale runs, for a machine with a GPU and many cores (not run here): Ant and
      Walker2d at 80M transitions with the 256-256-128 actor. At the default's transitions/s in mujoco-1m,
      4-7 hours a run on one core of this machine; `--jobs` as many as the machine's cores allow.
    envs: [Ant-v5, Walker2d-v5]
    budget: 80000000
    evaluations: 40
    checkpoints: 80
    runs:
      - {algo: gr2po, config: paper, seeds: [42, 43, 44, 45, 46]}
      - {algo: grpo, config: paper, seeds: [42, 43, 44, 45, 46]}
    paper:
      source: "its Table I: 80M transitions, mean ± sample std over 5 seeds"
      results:
        - {env: Ant-v5, algo: gr2po, config: paper, train: [5403.09, 344.14], eval: [6335.25, 104.08]}
        - {env: Walker2d-v5, algo: gr2po, config: paper, train: [4399.31, 1038.48], eval: [5023.95, 737.66]}
        - {env: Ant-v5, algo: grpo, config: paper, train: [1006.23, 3.94], eval: [1012.77, 5.86]}
        - {env: Walker2d-v5, algo: grpo, config: paper, train: [158.72, 48.96], eval: [129.60, 40.87]}

  paper-gpu-humanoid:
    description: >-
      The paper's Humanoid run (not run here): 400M transitions, the 512-512-256-128 actor, 256 EnvPool
      envs; plan on the order of a day a run on a GPU machine with 16+ cores.
    envs: [Humanoid-v5]
    budget: 400000000
    evaluations: 40
    checkpoints: 200
    runs:
      - {algo: gr2po, config: paper-humanoid, seeds: [42, 43, 44, 45, 46]}
    paper:
      source: "its Table I: 400M transitions, mean ± sample std over 5 seeds"
      results:
        - {env: Humanoid-v5, algo: gr2po, config: paper-humanoid, train: [6896.20, 617.05], eval: [8330.68, 759.20]}

  wallclock-15min:
    description: >-
      The same wall-clock budget per run on this machine (issue 13): 15 minutes of training (evaluations
      excluded), two runs at a time as every suite here; `budget` is only a cap. Return against wall time
      per task, and the time each algorithm needs to reach a given return, from the curves.
    envs: [Hopper-v5, Walker2d-v5, HalfCheetah-v5, Ant-v5]
    budget: 100000000
    wall_clock_s: 900
    runs:
      - {algo: gr2po, config: shipped, seeds: [42, 43, 44]}  # what ships: the constructor's defaults on EnvPool, N = 4
      - {algo: ppo, config: same-sampler, seeds: [42, 43, 44]}
      - {algo: ppo, config: zoo, seeds: [42, 43, 44]}
      - {algo: sac, config: zoo, seeds: [42, 43, 44]}
    compare:  # the study's question per task: which gives the best policy in the same 15 minutes, and by how much
      - [gr2po/shipped, ppo/same-sampler]
      - [gr2po/shipped, ppo/zoo]
      - [gr2po/shipped, sac/zoo]
