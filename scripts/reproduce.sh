#!/usr/bin/env bash
# The reproduction at one machine's scale (REPRODUCTION.md), stage by stage. A stage is an
# experiment preset of conf/experiment/ (`python -m mjvar.presets NAME` lists its jobs),
# or one seed of it, NAME:SEED; `round1`, `round2` and `round3` stand for their rounds' stages:
#   nohup bash scripts/reproduce.sh > outputs/reproduce.log 2>&1 &   # rounds 1, 2, then 3
#   bash scripts/reproduce.sh round2                                   # round 2 only
#   bash scripts/reproduce.sh round3                                   # round 3 (issue 30) only
#   bash scripts/reproduce.sh round3_matched                           # round 3's claim 10 at matched IV
#   bash scripts/reproduce.sh round2_budget:3 round2_humanoid_authors  # only these stages
#   bash scripts/reproduce.sh --list round2                            # print the stages, run nothing
#   bash scripts/reproduce.sh --park                                   # park the unfinished runs (below)
# Every stage is `python -m mjvar.train -m +experiment=NAME [es.seed=SEED]` into the preset's
# fixed directory under outputs/experiments/, then `scripts/reproduction.py collect`, which
# post-evaluates and robustness-tests each finished run (mjvar.evaluate) and writes the
# compact results under docs/reproduction/<sweep directory's name>/. Re-running resumes:
# finished runs are skipped, unfinished ones continue from their checkpoints, evaluated runs
# are not evaluated again. JOBS (default 2) runs that many jobs at once with one physics
# thread each (joblib launcher).
# A fresh machine has no outputs/: `--park` packs the resumable state of every sweep's
# unfinished runs into docs/reproduction/parked/<sweep>.tar.gz (commit it), and each stage
# first unpacks its sweep's parked runs (never over a run directory that is there), so the
# stage resumes them where they were parked instead of starting them again.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
JOBS=${JOBS:-2}
export MUJOCO_GL=${MUJOCO_GL:-egl}
LAUNCH=(hydra/launcher=joblib hydra.launcher.n_jobs="$JOBS" parallel.workers=1 log.console=false)

# Seed by seed, so a cut leaves every condition with seeds. Round 1: exp. 3 and exp. 1 on
# Hopper (seeds 0-1 of exp. 3, 0-2 of exp. 1, then 2-4 of both, exp. 2's token run before
# seed 4), then exp. 1 on the Humanoid and HalfCheetah and exp. 2 on Hopper and HalfCheetah.
ROUND1=(round1_iv_order_short)
for seed in 0 1; do ROUND1+=(round1_action_noise_hopper_fixed:$seed round1_action_noise_hopper_inc:$seed); done
for seed in 0 1 2; do ROUND1+=(round1_posture_hopper:$seed); done
ROUND1+=(round1_action_noise_hopper_fixed:2 round1_action_noise_hopper_inc:2)
ROUND1+=(round1_action_noise_hopper_fixed:3 round1_action_noise_hopper_inc:3 round1_posture_hopper:3)
ROUND1+=(round1_episodes_hopper_short)
ROUND1+=(round1_action_noise_hopper_fixed:4 round1_action_noise_hopper_inc:4 round1_posture_hopper:4)
for seed in 0 1 2; do ROUND1+=(round1_posture_humanoid:$seed round1_posture_halfcheetah:$seed round1_episodes_hopper:$seed); done
for seed in 3 4; do ROUND1+=(round1_posture_halfcheetah:$seed round1_episodes_hopper:$seed); done
ROUND1+=(round1_episodes_halfcheetah_short round1_posture_humanoid:3 round1_posture_humanoid:4)
for seed in 0 1 2 3 4; do ROUND1+=(round1_episodes_halfcheetah:$seed); done
# Round 2 (issue 17): the paper's budget (B) and the other causes (D) seed by seed, then
# the ten seeds of experiments 2 and 3 (C)
ROUND2=()
for seed in 0 1 2 3 4; do ROUND2+=(round2_budget:$seed round2_posture_dist:$seed round2_humanoid_authors:$seed); done
for seed in 5 6 7 8 9; do ROUND2+=(round2_ten_seeds_action_noise:$seed round2_ten_seeds_episodes:$seed); done
# Round 3 (issue 30), pre-registered in docs/reproduction/RULES.md: claim 6's mechanism at
# 50 M (R-RL seeds 5-9), then claims 5 and 8 at 50 M for R-EA (seeds 5-9), seed by seed;
# claim 10 at matched IV (5 M) is its own list, ROUND3_MATCHED, run beside them
ROUND3=()
ROUND3_MATCHED=()
for seed in 0 1 2 3 4; do ROUND3_MATCHED+=(round3_claim10_posture_ea:$seed round3_claim10_posture_rl:$seed); done
for seed in 5 6 7 8 9; do
  ROUND3_MATCHED+=(round3_claim10_posture_ea:$seed round3_claim10_posture_rl:$seed round3_claim10_action_iv:$seed)
done
for seed in 5 6 7 8 9; do ROUND3+=(round3_claim6_50m:$seed); done
for seed in 5 6 7 8 9; do ROUND3+=(round3_claim8_50m:$seed); done

LIST=0
if [ "${1:-}" = "--list" ]; then LIST=1; shift; fi
if [ "${1:-}" = "--park" ]; then
  [ $# -eq 1 ] || { echo "reproduce.sh: --park takes no stages: it parks every sweep under outputs/experiments/" >&2; exit 2; }
  found=0
  for dir in outputs/experiments/*/; do
    [ -d "$dir" ] || continue
    found=1
    $PY scripts/reproduction.py park sweep="${dir%/}" out="docs/reproduction/$(basename "$dir")"
  done
  [ $found = 1 ] || echo "reproduce.sh: no sweep under outputs/experiments/: nothing to park"
  exit 0
fi
[ $# -gt 0 ] || set -- round1 round2 round3 round3_matched
STAGES=()
for a in "$@"; do
  case "$a" in
    round1) STAGES+=("${ROUND1[@]}") ;;
    round2) STAGES+=("${ROUND2[@]}") ;;
    round3) STAGES+=("${ROUND3[@]}") ;;
    round3_matched) STAGES+=("${ROUND3_MATCHED[@]}") ;;
    *) STAGES+=("$a") ;;
  esac
done
# every stage is checked before any compute
for s in "${STAGES[@]}"; do
  preset=${s%%:*}
  if [ ! -f "conf/experiment/$preset.yaml" ]; then
    echo "reproduce.sh: unknown stage $s: there is no conf/experiment/$preset.yaml (stages: round1, round2, round3, round3_matched, a preset or PRESET:SEED)" >&2
    exit 2
  fi
  if [[ $s == *:* ]] && ! [[ ${s#*:} =~ ^[0-9]+$ ]]; then
    echo "reproduce.sh: stage $s: the seed after ':' must be an integer >= 0" >&2
    exit 2
  fi
done
if [ $LIST = 1 ]; then printf '%s\n' "${STAGES[@]}"; exit 0; fi

for s in "${STAGES[@]}"; do
  preset=${s%%:*}
  seed=()
  [[ $s != *:* ]] || seed=(es.seed="${s#*:}")
  dir=$($PY -m mjvar.presets "$preset" --dir)
  $PY scripts/reproduction.py unpark sweep="$dir"
  echo "== $s: python -m mjvar.train -m +experiment=$preset ${seed[*]} ($(date -u +%FT%TZ))"
  $PY -m mjvar.train -m +experiment="$preset" "${seed[@]}" "${LAUNCH[@]}"
  $PY scripts/reproduction.py collect sweep="$dir" out="docs/reproduction/$(basename "$dir")"
  echo "== $s done ($(date -u +%FT%TZ))"
done
