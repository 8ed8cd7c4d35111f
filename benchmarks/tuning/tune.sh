#!/usr/bin/env bash
# Optuna studies behind hyperparams/gr2po.yml: TPE sampler, median pruner, the zoo's own evaluation
# (its eval env seeds), small budgets fitting the 2-core machine. Results: one sqlite database
# (all trials), and per env the zoo's report CSV (copied here) and the best trial converted to yml.
#   benchmarks/tuning/tune.sh CartPole-v1 20000 16   # env, timesteps per trial, trials
set -euo pipefail
env_id=$1 budget=$2 trials=$3
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d)
python -m rl_zoo3.train --algo gr2po --env "$env_id" -n "$budget" -optimize \
  --n-trials "$trials" --n-jobs 1 --sampler tpe --pruner median --n-startup-trials 5 \
  --n-evaluations 4 --eval-episodes 10 --seed 0 --no-optim-plots \
  --storage "sqlite:///$here/studies.db" --study-name "gr2po-$env_id-$budget" -f "$logs" \
  > "$here/$env_id.log" 2>&1
cp "$logs"/gr2po/report_*.csv "$here/$env_id-report.csv"
python "$here/best_to_yml.py" "sqlite:///$here/studies.db" "gr2po-$env_id-$budget" > "$here/$env_id-best.yml"
