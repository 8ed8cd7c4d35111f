#!/usr/bin/env bash
# Optuna studies behind hyperparams/gr2po.yml: TPE sampler, median pruner on intermediate evaluations,
# the zoo's own evaluation (its eval env seeds).
#   benchmarks/tuning/tune.sh CartPole-v1 20000 16             # env, timesteps per trial, trials
#   CONF=benchmarks/tuning/envpool.yml N_EVALUATIONS=10 benchmarks/tuning/tune.sh Hopper-v5 1000000 40
# Environment: SEED (the study's seed: TPE's sampler and every trial's envs and model; by default
# 1000 + a hash of the env id, so each study draws other start-up trials and no study uses the
# benchmark's reported seeds 42-46), STORAGE (an Optuna URL; a postgresql:// one lets several
# machines run the same command on one study), CONF (a --conf-file, e.g. one with envpool: true),
# N_EVALUATIONS (the pruner's intermediate evaluations, default 4), THREADS (torch's and EnvPool's
# threads, the zoo's --num-threads; e.g. 1 for each of two studies sharing a 2-core machine),
# EXPORT_EVERY (seconds between exports of the trials while the study runs, default 600), STAMP (the
# suffix of a suffixed study to continue).
# Committed results, per env and budget: the zoo's report CSV (ENV-BUDGET-report.csv; studies before this
# naming: ENV-report.csv), the best trial converted to yml
# (ENV-BUDGET-best.yml), and every trial with the pruner's intermediate values (export_trials.py:
# gr2po-ENV-BUDGET-trials.csv and the study's row in studies.csv). The study itself goes to
# studies.db and the zoo's output to ENV-BUDGET.log, local files that git ignores.
# Resumes: TRIALS is the study's total (the zoo's --max-total-trials), so when the study exists in the
# storage and its results have not been written yet (a session ended mid-study, or another machine runs
# the same command on a shared STORAGE), the same command continues it (or joins it) up to TRIALS; a
# trial killed mid-way is failed by the heartbeat and re-run with its parameters.
# Results are written only once the study has TRIALS complete or pruned trials (exit 3 otherwise).
# Across machines: while the study runs its trials are exported every EXPORT_EVERY seconds (default 600)
# to gr2po-ENV-BUDGET-trials.csv and its row of studies.csv, both committed; on a machine whose storage does not hold the study
# (a new session's: studies.db is not committed) the same command rebuilds it from that file
# (restore_study.py: every trial with its number, parameters and intermediate values; one cut off
# mid-way is re-run) and continues it.
# Never overwrites: when this env's results at this budget (ENV-BUDGET-report.csv, ENV-BUDGET-best.yml)
# exist already, or its trials are committed from before that column existed (not restorable) and the
# storage does not hold the study, a new study and its files get a UTC timestamp suffix
# (gr2po-ENV-BUDGET-STAMP, ENV-BUDGET-STAMP-report.csv, ...); STAMP=<that suffix> continues such a study.
# The storage is never trusted over the committed CSV: when the CSV holds more trials than the storage's
# study (another machine went further), the script refuses rather than export fewer.
# A study in progress can also be exported by hand at any time without ending it:
#   python benchmarks/tuning/export_trials.py sqlite:///benchmarks/tuning/studies.db --study gr2po-ENV-BUDGET
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: $0 ENV BUDGET TRIALS" >&2
  exit 2
fi
env_id=$1 budget=$2 trials=$3
here=$(cd "$(dirname "$0")" && pwd)
storage="${STORAGE:-sqlite:///$here/studies.db}"
seed="${SEED:-$(( 1000 + $(printf %s "$env_id" | cksum | cut -d' ' -f1) % 100000 ))}"
if [ "$seed" -ge 42 ] && [ "$seed" -le 46 ]; then
  echo "tune.sh: SEED $seed is one of the benchmark's reported seeds (42-46): tune on others" >&2
  exit 2
fi
conf=()
[ -n "${CONF:-}" ] && conf=(--conf-file "$CONF")
[ -n "${THREADS:-}" ] && conf+=(--num-threads "$THREADS")
study="gr2po-$env_id-$budget" name="$env_id-$budget"
if [ -n "${STAMP:-}" ]; then  # a suffixed study (see below), to continue
  study="$study-$STAMP" name="$name-$STAMP"
fi

finished() {  # were the results of $name written already (the study is over)?
  [ -e "$here/$name-report.csv" ] || [ -e "$here/$name-best.yml" ]
}
in_storage() {  # does the storage hold study $study?
  python -c 'import sys, optuna; sys.exit(sys.argv[2] not in optuna.get_all_study_names(sys.argv[1]))' "$storage" "$study"
}
exported_elsewhere() {  # are trials of $study committed here although this storage does not hold it?
  [ -e "$here/$study-trials.csv" ] && ! in_storage
}
restorable() {  # were they exported with each trial as Optuna holds it (the frozen_trial column)?
  head -n 1 "$here/$study-trials.csv" | grep -q frozen_trial
}
counted() {  # trials of $study that count towards TRIALS: complete or pruned
  python -c 'import sys, optuna
s = optuna.load_study(study_name=sys.argv[2], storage=sys.argv[1])
print(sum(t.state.name in ("COMPLETE", "PRUNED") for t in s.trials))' "$storage" "$study"
}
stored() {  # all trials of $study in the storage
  python -c 'import sys, optuna; print(len(optuna.load_study(study_name=sys.argv[2], storage=sys.argv[1]).trials))' "$storage" "$study"
}
committed() {  # trials of $study in its exported CSV (0 without one)
  python -c 'import csv, os, sys; print(sum(1 for _ in csv.DictReader(open(sys.argv[1]))) if os.path.exists(sys.argv[1]) else 0)' \
    "$here/$study-trials.csv"
}
if ! finished && exported_elsewhere && restorable; then  # another machine's study, cut off: rebuild it here
  python "$here/restore_study.py" "$storage" "$here/$study-trials.csv" >&2
fi
if finished && [ -n "${STAMP:-}" ]; then
  echo "tune.sh: study $study is finished (its results $name-* exist): nothing to continue" >&2
  exit 1
fi
if finished || exported_elsewhere; then
  if finished; then
    why="results for $env_id at $budget exist already and are kept"
  else
    why="trials of $study are committed without the frozen_trial column (not restorable) and are kept"
  fi
  stamp=$(date -u +%Y%m%dT%H%M%SZ)
  study="$study-$stamp" name="$name-$stamp"
  if finished || in_storage; then
    echo "tune.sh: refusing to overwrite: results named $name or study $study exist already" >&2
    exit 1
  fi
  echo "tune.sh: $why; this run writes $name-* and study $study (STAMP=$stamp continues it)" >&2
elif in_storage; then
  if [ "$(committed)" -gt "$(stored)" ]; then  # exporting this storage's study would drop trials run elsewhere
    echo "tune.sh: $here/$study-trials.csv holds more trials ($(committed)) than study $study in $storage ($(stored)):" \
      "another machine went further; move this storage aside and the same command rebuilds the study from the CSV" >&2
    exit 1
  fi
  done_trials=$(counted)
  # TPE's start-up draws follow its seed: a continued study gets another one, or it would repeat them
  seed=$(( seed + done_trials ))
  echo "tune.sh: study $study exists in $storage and is not finished ($done_trials trials done): continuing it up to $trials trials (sampler seed $seed)" >&2
fi

work=$(mktemp -d)
export_now() { python "$here/export_trials.py" "$storage" "$here" --study "$study" > /dev/null; }
# the trials so far, committed with the session's other results, are what a new machine continues from
# (its output goes to the log, not to this script's: a caller waiting on our pipes is not kept waiting)
(
  trap 'kill "$sleeper" 2> /dev/null; exit 0' TERM
  while kill -0 $$ 2> /dev/null; do  # ends with this script, however it ends (SIGKILL included)
    sleep "${EXPORT_EVERY:-600}" &
    sleeper=$!
    wait "$sleeper"
    export_now || true
  done
) >> "$here/$name.log" 2>&1 &
exporter=$! exported=0
stop_exporter() {  # and wait for it: an export under way finishes before the next one starts
  kill "$exporter" 2> /dev/null || true
  wait "$exporter" 2> /dev/null || true
}
# however this script ends (the zoo failing, SIGTERM), the trials so far are exported
trap 'stop_exporter; [ "$exported" = 1 ] || export_now 2> /dev/null || true; rm -rf "$work"' EXIT
python -m rl_zoo3.train --algo gr2po --env "$env_id" -n "$budget" -optimize \
  --max-total-trials "$trials" --n-jobs 1 --sampler tpe --pruner median --n-startup-trials 5 \
  --n-evaluations "${N_EVALUATIONS:-4}" --eval-episodes 10 --seed "$seed" --no-optim-plots \
  --storage "$storage" --study-name "$study" -f "$work/logs" "${conf[@]}" \
  >> "$here/$name.log" 2>&1
stop_exporter
export_now
exported=1
done_trials=$(counted)
if [ "$done_trials" -lt "$trials" ]; then  # e.g. another machine's trial still running: its results come later
  echo "tune.sh: study $study has $done_trials of $trials trials done; no results written (run the same command again to continue)" >&2
  exit 3
fi
# every result is complete in $work before it is moved next to the committed ones
cp "$work"/logs/gr2po/report_*.csv "$work/report.csv"
python "$here/best_to_yml.py" "$storage" "$study" > "$work/best.yml"
mv "$work/report.csv" "$here/$name-report.csv"
mv "$work/best.yml" "$here/$name-best.yml"
