"""
Print a study's best trial, or the trial numbered TRIAL (one chosen on fresh seeds), as a gr2po.yml entry's
hyperparameters (via the zoo converter): best_to_yml.py STORAGE STUDY [TRIAL].
"""

import sys

import optuna
import yaml

from zoo_plugins.hyperparams_opt import yml_hyperparams

if len(sys.argv) not in (3, 4) or (len(sys.argv) == 4 and not sys.argv[3].isdigit()):
    sys.exit("usage: best_to_yml.py STORAGE STUDY [TRIAL]")
storage, study_name = sys.argv[1], sys.argv[2]
study = optuna.load_study(study_name=study_name, storage=storage)
if len(sys.argv) == 4:
    numbers = {trial.number: trial for trial in study.trials}
    if int(sys.argv[3]) not in numbers or numbers[int(sys.argv[3])].state.name != "COMPLETE":
        sys.exit(f"best_to_yml.py: study {study_name} has no complete trial {sys.argv[3]}")
    chosen, which = numbers[int(sys.argv[3])], "trial"
else:
    chosen, which = study.best_trial, "best trial"
hyperparams = yml_hyperparams(chosen.params)
states = [t.state.name for t in study.trials]
print(
    f"# study {study_name}: {which} {chosen.number} of {len(study.trials)} "
    f"({states.count('COMPLETE')} complete, {states.count('PRUNED')} pruned), mean eval reward {chosen.value:.2f}"
)
print(yaml.safe_dump(hyperparams, sort_keys=True))
