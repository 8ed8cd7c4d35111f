"""Print a study's best trial as a gr2po.yml entry (via the zoo converter): best_to_yml.py STORAGE STUDY."""

import sys

import optuna
import yaml

from zoo_plugins.hyperparams_opt import convert_gr2po_params

storage, study_name = sys.argv[1], sys.argv[2]
study = optuna.load_study(study_name=study_name, storage=storage)
best = study.best_trial
hyperparams = convert_gr2po_params(best.params)
policy_kwargs = hyperparams.pop("policy_kwargs")
activation = policy_kwargs["activation_fn"].__name__
net_arch, log_std_init = policy_kwargs["net_arch"], policy_kwargs["log_std_init"]
hyperparams["policy_kwargs"] = f"dict(net_arch={net_arch}, activation_fn=nn.{activation}, log_std_init={log_std_init:.3f})"
states = [t.state.name for t in study.trials]
print(
    f"# study {study_name}: trial {best.number} of {len(study.trials)} "
    f"({states.count('COMPLETE')} complete, {states.count('PRUNED')} pruned), best mean eval reward {best.value:.2f}"
)
print(yaml.safe_dump(hyperparams, sort_keys=True))
