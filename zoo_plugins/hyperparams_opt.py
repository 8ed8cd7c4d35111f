"""
Optuna search space of GR2PO, in RL Zoo's sampler/converter convention.

The sampler draws *trial parameters* (some in a transformed form: ``one_minus_gamma``,
``n_steps_pow``, ``n_minibatches``); the converter turns them into the hyperparameters a
``gr2po.yml`` entry holds, so ``--trial-id`` and the best trial convert back to yml.
"""

from __future__ import annotations

from typing import Any

from torch import nn

#: group sizes N tried by Optuna (the zoo draws it before making the trial's envs); EnvPool makes the
#: large ones cheap
GROUP_SIZES = [4, 8, 16, 32, 64, 128, 256]
#: actors; "paper" is the 256-256-128 network of the paper's Table II
NET_ARCHS = {"tiny": [64], "small": [64, 64], "medium": [256, 256], "paper": [256, 256, 128]}
#: minibatches per epoch: up to 64, so that a large rollout can still take many small optimizer steps
#: (SB3's PPO defaults take 32 a rollout)
MINIBATCHES = [1, 2, 4, 8, 16, 32, 64]
ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}
#: a trial whose rollout (n_envs x n_steps) leaves fewer updates than this in its budget is pruned before it
#: trains: one rollout of 256 x 1,024 is 262,144 transitions, and the zoo's evaluations would score a policy
#: updated once or twice, or never (overridable with SB3_GR2PO_MIN_UPDATES_PER_TRIAL; 0 prunes none)
MIN_UPDATES_PER_TRIAL = 4
#: rollout lengths n_steps tried: 2**5 to 2**10
MIN_ROLLOUT_LENGTH, MAX_ROLLOUT_LENGTH = 32, 1024


def suggest_group_size(trial: Any) -> int:
    """
    :param trial: the Optuna trial
    :return: the group size ``n_envs`` (same value however often it is asked within a trial)
    """
    return int(trial.suggest_categorical("n_envs", GROUP_SIZES))


def suggest_rollout_length(trial: Any) -> int:
    """
    :param trial: the Optuna trial
    :return: the rollout length ``n_steps``, 32 to 1,024 (same value however often it is asked within a trial)
    """
    low, high = MIN_ROLLOUT_LENGTH.bit_length() - 1, MAX_ROLLOUT_LENGTH.bit_length() - 1
    return 2 ** int(trial.suggest_int("n_steps_pow", low, high))


def sample_gr2po_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """
    Sample GR2PO hyperparameters: group size, rollout length, minibatching, epochs, learning rate,
    ratio clip, advantage truncation, entropy, KL early stopping, discount, actor size, initial std.

    :param trial: the Optuna trial
    :param n_actions: action dimension (unused: kept for the zoo's sampler signature)
    :param n_envs: the configured ``n_envs`` (the sampled group size replaces it)
    :param additional_args: zoo extras (unused)
    :return: hyperparameters for ``GR2PO(...)``
    """
    del n_actions, n_envs, additional_args
    sampled = {
        "n_envs": suggest_group_size(trial),
        "n_steps_pow": suggest_rollout_length(trial).bit_length() - 1,  # the trial parameter, log2 n_steps
        "n_minibatches": trial.suggest_categorical("n_minibatches", MINIBATCHES),
        "n_epochs": trial.suggest_categorical("n_epochs", [1, 5, 10, 20]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 3e-3, log=True),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3, 0.4]),
        "advantage_clip": trial.suggest_categorical("advantage_clip", [1.0, 2.0, 3.0, 5.0]),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "target_kl": trial.suggest_categorical("target_kl", [None, 0.01, 0.02, 0.05, 0.1]),
        "one_minus_gamma": trial.suggest_float("one_minus_gamma", 1e-4, 0.05, log=True),
        "net_arch": trial.suggest_categorical("net_arch", list(NET_ARCHS)),
        "activation_fn": trial.suggest_categorical("activation_fn", list(ACTIVATIONS)),
        "log_std_init": trial.suggest_float("log_std_init", -2.0, 0.5),
    }
    hyperparams = convert_gr2po_params(sampled)
    for key in ("n_envs", "n_steps", "batch_size", "gamma"):
        trial.set_user_attr(key, hyperparams[key])
    return hyperparams


def convert_gr2po_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """
    Trial parameters -> ``gr2po.yml`` hyperparameters (the zoo's ``HYPERPARAMS_CONVERTER`` role).

    ``batch_size`` is ``n_steps * n_envs / n_minibatches``, so it always divides the rollout and
    never exceeds it, whatever the group size.

    :param sampled_params: a trial's ``params``
    :return: hyperparameters, with ``n_envs`` as the zoo's yml key and ``policy_kwargs`` as a dict
    """
    params = dict(sampled_params)
    n_envs = int(params.pop("n_envs"))
    n_steps = 2 ** int(params.pop("n_steps_pow"))
    batch_size = max(1, n_steps * n_envs // int(params.pop("n_minibatches")))
    gamma = 1.0 - float(params.pop("one_minus_gamma"))
    policy_kwargs = {
        "net_arch": list(NET_ARCHS[params.pop("net_arch")]),
        "activation_fn": ACTIVATIONS[params.pop("activation_fn")],
        "log_std_init": float(params.pop("log_std_init")),
    }
    return {
        "n_envs": n_envs,
        "n_steps": n_steps,
        "batch_size": batch_size,
        "gamma": gamma,
        "policy_kwargs": policy_kwargs,
        **params,
    }


def yml_hyperparams(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """
    Trial parameters -> a ``gr2po.yml`` entry as YAML holds it: :func:`convert_gr2po_params` with
    ``policy_kwargs`` as the zoo's string (floats at full precision, so the entry is the trial).

    :param sampled_params: a trial's ``params``
    :return: plain, YAML- and JSON-able hyperparameters (``n_envs`` included)
    """
    hyperparams = convert_gr2po_params(sampled_params)
    kwargs = hyperparams.pop("policy_kwargs")
    hyperparams["policy_kwargs"] = (
        f"dict(net_arch={kwargs['net_arch']}, activation_fn=nn.{kwargs['activation_fn'].__name__}, "
        f"log_std_init={kwargs['log_std_init']!r})"
    )
    return hyperparams
