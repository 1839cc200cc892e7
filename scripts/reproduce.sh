#!/usr/bin/env bash
# The reproduction at one machine's scale (REPRODUCTION.md), stage by stage:
#   nohup bash scripts/reproduce.sh > outputs/reproduce.log 2>&1 &
#   bash scripts/reproduce.sh exp3_hopper exp1_hopper      # only these stages
# Every stage is a training sweep into a fixed directory under outputs/experiments/, then
# `scripts/reproduction.py collect`, which post-evaluates and robustness-tests each finished
# run (mjvar.evaluate) and writes the compact results under docs/reproduction/<stage>/.
# Re-running resumes: finished runs are skipped, unfinished ones continue from their
# checkpoints, evaluated runs are not evaluated again. JOBS (default 2) runs that many jobs
# at once with one physics thread each (joblib launcher).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
JOBS=${JOBS:-2}
export MUJOCO_GL=${MUJOCO_GL:-egl}
LAUNCH=(hydra/launcher=joblib hydra.launcher.n_jobs="$JOBS" parallel.workers=1 log.console=false)
E=outputs/experiments

stage_args() {
  case "$1" in
    iv_order_short) echo "+experiment=iv_order scale=small es.seed=0,1,2 es.max_steps=1000000 hydra.sweep.dir=$E/iv_order_short" ;;
    # the incremental schedules' IV is not used by any claim: measured for the fixed levels
    # only (IV doubles a run's cost); one seed at a time, so a cut leaves every condition
    exp3_hopper_fixed_seed*) echo "+experiment=action_noise scale=small task=hopper noise=a001,a03,a06 es.seed=${1##*seed}" ;;
    exp3_hopper_inc_seed*) echo "+experiment=action_noise scale=small task=hopper noise=inc_ep036,inc_ep055,inc_gen055 iv.enabled=false es.seed=${1##*seed}" ;;
    # posture 0.03 with action 0.01 is exp. 3's a001: only posture 0.1 is run here
    exp1_hopper)    echo "+experiment=posture scale=small task=hopper noise.init=0.1" ;;
    exp1_hopper_seed*) echo "+experiment=posture scale=small task=hopper noise.init=0.1 es.seed=${1##*seed}" ;;
    # experiments 1 and 2 beyond Hopper's exp. 1 run with IV off: no claim uses their IV
    # (claim 1's ordering is iv_order's), and IV doubles a run's cost
    exp1_halfcheetah) echo "+experiment=posture scale=small task=halfcheetah iv.enabled=false" ;;
    exp1_halfcheetah_seed*) echo "+experiment=posture scale=small task=halfcheetah iv.enabled=false es.seed=${1##*seed}" ;;
    exp2_hopper)    echo "+experiment=episodes scale=small task=hopper es.episodes=1,3,5 iv.enabled=false" ;;
    exp2_hopper_seed*) echo "+experiment=episodes scale=small task=hopper es.episodes=1,3,5 iv.enabled=false es.seed=${1##*seed}" ;;
    # what fitted in the sitting: 1 M steps per episode of the evaluation, 2 seeds, IV off
    exp2_hopper_short) echo "+experiment=episodes scale=small task=hopper es.episodes=1,3,5 es.seed=0,1 es.max_steps=1000000 iv.enabled=false hydra.sweep.dir=$E/episodes_short" ;;
    exp1_humanoid)  echo "+experiment=posture scale=small task=humanoid reward=ea iv.enabled=false es.seed=0,1,2" ;;
    exp1_humanoid_seed*) echo "+experiment=posture scale=small task=humanoid reward=ea iv.enabled=false es.seed=${1##*seed}" ;;
    exp2_halfcheetah) echo "+experiment=episodes scale=small task=halfcheetah es.episodes=1,3,5 iv.enabled=false" ;;
    # the token scale of exp2_hopper_short for HalfCheetah: 1 M steps per episode, 5 seeds
    exp2_halfcheetah_short) echo "+experiment=episodes scale=small task=halfcheetah es.episodes=1,3,5 es.seed=0,1,2,3,4 es.max_steps=1000000 iv.enabled=false hydra.sweep.dir=$E/episodes_short" ;;
    exp2_halfcheetah_seed*) echo "+experiment=episodes scale=small task=halfcheetah es.episodes=1,3,5 iv.enabled=false es.seed=${1##*seed}" ;;
    # round 2 (issue 17), cause D: the paper's wording, Gaussian posture noise N(0, 0.1^2),
    # IV on, beside exp1_hopper's uniform U(-0.1, 0.1)
    exp1_hopper_gauss) echo "+experiment=posture scale=small task=hopper reward=ea noise.init=0.1 noise.init_dist=gaussian es.seed=0,1,2,3,4 hydra.sweep.dir=$E/posture_gauss_small" ;;
    # round 2, part B: the paper's budget (50 M steps) on claims 5, 6 and 8; IV off
    exp3_hopper_50m_seed*) echo "+experiment=action_noise scale=small task=hopper noise=a001,a03 es.max_steps=50000000 iv.enabled=false es.seed=${1##*seed} hydra.sweep.dir=$E/action_noise_50m" ;;
    # round 2, part C: seeds 5-9 of experiment 3 on Hopper at 5 M steps, IV off, into their
    # own folder (the committed seeds 0-4 stay in action_noise_small)
    exp3_hopper_ten_fixed_seed*) echo "+experiment=action_noise scale=small task=hopper noise=a001,a03,a06 iv.enabled=false es.seed=${1##*seed} hydra.sweep.dir=$E/action_noise_seeds5_9" ;;
    exp3_hopper_ten_inc_seed*) echo "+experiment=action_noise scale=small task=hopper noise=inc_ep036,inc_ep055,inc_gen055 iv.enabled=false es.seed=${1##*seed} hydra.sweep.dir=$E/action_noise_seeds5_9" ;;
    *) echo "unknown stage $1" >&2; return 2 ;;
  esac
}
stage_dir() {
  case "$1" in
    iv_order_short) echo "$E/iv_order_short" ;;
    exp1_hopper_gauss) echo "$E/posture_gauss_small" ;;
    exp3_hopper_50m_*) echo "$E/action_noise_50m" ;;
    exp3_hopper_ten_*) echo "$E/action_noise_seeds5_9" ;;
    exp3_*) echo "$E/action_noise_small" ;;
    exp1_*) echo "$E/posture_small" ;;
    exp2_*_short) echo "$E/episodes_short" ;;
    exp2_*) echo "$E/episodes_small" ;;
  esac
}

STAGES=("$@")
# exp. 3 and exp. 1 on Hopper, seed by seed: seeds 0-1 of exp. 3, seeds 0-2 of exp. 1, then
# seeds 2-4 of both, with exp. 2's token run before seed 4 (a cut leaves every condition of
# both experiments with seeds)
HOPPER=()
for seed in 0 1; do HOPPER+=(exp3_hopper_fixed_seed$seed exp3_hopper_inc_seed$seed); done
for seed in 0 1 2; do HOPPER+=(exp1_hopper_seed$seed); done
HOPPER+=(exp3_hopper_fixed_seed2 exp3_hopper_inc_seed2)
HOPPER+=(exp3_hopper_fixed_seed3 exp3_hopper_inc_seed3 exp1_hopper_seed3 exp2_hopper_short)
HOPPER+=(exp3_hopper_fixed_seed4 exp3_hopper_inc_seed4 exp1_hopper_seed4)
# then seed by seed: exp. 1 on Humanoid (3 seeds) and HalfCheetah, exp. 2 on Hopper
REST=()
for seed in 0 1 2; do REST+=(exp1_humanoid_seed$seed exp1_halfcheetah_seed$seed exp2_hopper_seed$seed); done
for seed in 3 4; do REST+=(exp1_halfcheetah_seed$seed exp2_hopper_seed$seed); done
REST+=(exp2_halfcheetah_short exp1_humanoid_seed3 exp1_humanoid_seed4)
for seed in 0 1 2 3 4; do REST+=(exp2_halfcheetah_seed$seed); done
[ ${#STAGES[@]} -gt 0 ] || STAGES=(iv_order_short "${HOPPER[@]}" "${REST[@]}")
for s in "${STAGES[@]}"; do
  args=$(stage_args "$s")
  echo "== $s: python -m mjvar.train -m $args ($(date -u +%FT%TZ))"
  # shellcheck disable=SC2086
  $PY -m mjvar.train -m $args "${LAUNCH[@]}"
  $PY scripts/reproduction.py collect sweep="$(stage_dir "$s")" out="docs/reproduction/$(basename "$(stage_dir "$s")")"
  echo "== $s done ($(date -u +%FT%TZ))"
done
