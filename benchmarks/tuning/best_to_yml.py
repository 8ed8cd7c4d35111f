"""Print a study's best trial as a gr2po.yml entry (via the zoo converter): best_to_yml.py STORAGE STUDY."""

import sys

import optuna
import yaml

from zoo_plugins.hyperparams_opt import yml_hyperparams

storage, study_name = sys.argv[1], sys.argv[2]
study = optuna.load_study(study_name=study_name, storage=storage)
best = study.best_trial
hyperparams = yml_hyperparams(best.params)
states = [t.state.name for t in study.trials]
print(
    f"# study {study_name}: trial {best.number} of {len(study.trials)} "
    f"({states.count('COMPLETE')} complete, {states.count('PRUNED')} pruned), best mean eval reward {best.value:.2f}"
)
print(yaml.safe_dump(hyperparams, sort_keys=True))
