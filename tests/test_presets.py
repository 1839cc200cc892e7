"""The reproduction's stage presets (conf/experiment/round*.yaml) and scripts/reproduce.sh.

Each preset's jobs are expanded as Hydra's basic sweeper expands them and composed with
Hydra's compose API (mjvar.presets; nothing trains): the conditions x seeds, every job's
run directory, budget, reward, network and variations are the ones written down below.
The stages a running sweep started with shell arguments give the same runs (directories
and configurations) with their presets, so that sweep resumes with them.
"""
import functools
import itertools
import os
import pathlib
import re
import subprocess
import sys

import pytest

from mjvar.apps import presets
from mjvar.analysis import sweep as S
from mjvar.config import compared
from mjvar.tasks import ROBOTS

REPO = pathlib.Path(__file__).resolve().parents[1]
E = "outputs/experiments"
M = 1_000_000
# noise choices of experiment 3: (posture, action, schedule, final level)
AN = {"a001": (0.03, 0.01, "fixed", None), "a03": (0.03, 0.3, "fixed", None), "a06": (0.03, 0.6, "fixed", None),
      "inc_ep036": (0.03, 0.01, "inc_episode", 0.36), "inc_ep055": (0.03, 0.01, "inc_episode", 0.55),
      "inc_gen055": (0.03, 0.01, "inc_generation", 0.55)}
HIDDEN = {"hopper": 50, "walker2d": 50, "halfcheetah": 50, "ant": 50, "humanoid": 250}


def row(task, reward, init, action=0.01, schedule="fixed", action_max=None, episodes=1, budget=5 * M, iv=False,
        dist="uniform", hidden=None, alive=None, stall=None):
    """What a job trains with: (task, reward, alive, stall, hidden, posture, distribution, action,
    schedule, final level, episodes, step budget, IV)."""
    return (task, reward, alive, stall, hidden or HIDDEN[task], init, dist, action, schedule, action_max,
            episodes, budget, iv)


def action_noise(noises, iv, budget=5 * M, rewards=("ea", "rl")):
    return {f"hopper_{r}_{n}_seed{{s}}": row("hopper", r, AN[n][0], *AN[n][1:], budget=budget, iv=iv)
            for r, n in itertools.product(rewards, noises)}


def posture(task, rewards, inits, iv, budget=5 * M, **kw):
    return {f"{task}_{r}_init{i}_seed{{s}}": row(task, r, float(i), budget=budget, iv=iv, **kw)
            for r, i in itertools.product(rewards, inits)}


def episodes(task, max_steps):
    return {f"{task}_ea_episodes{k}_seed{{s}}": row(task, "ea", 0.1, episodes=k, budget=k * max_steps)
            for k in (1, 3, 5)}


FIXED, INC = ("a001", "a03", "a06"), ("inc_ep036", "inc_ep055", "inc_gen055")
# preset: (sweep dir, seeds, {subdir with {s} for the seed: what the job trains with})
EXPECTED = {
    "round1_iv_order_short": (f"{E}/iv_order_short", [0, 1, 2],
                              {f"{t}_ea_seed{{s}}": row(t, "ea", 0.1, budget=M, iv=True)
                               for t in ROBOTS}),
    "round1_action_noise_hopper_fixed": (f"{E}/action_noise_small", list(range(5)), action_noise(FIXED, iv=True)),
    "round1_action_noise_hopper_inc": (f"{E}/action_noise_small", list(range(5)), action_noise(INC, iv=False)),
    "round1_posture_hopper": (f"{E}/posture_small", list(range(5)), posture("hopper", ("ea", "rl"), ("0.1",), True)),
    "round1_posture_halfcheetah": (f"{E}/posture_small", list(range(5)),
                                   posture("halfcheetah", ("ea", "rl"), ("0.1", "0.03"), False)),
    "round1_posture_humanoid": (f"{E}/posture_small", list(range(5)),
                                posture("humanoid", ("ea",), ("0.1", "0.03"), False, budget=10 * M)),
    "round1_episodes_hopper": (f"{E}/episodes_small", list(range(5)), episodes("hopper", 5 * M)),
    "round1_episodes_hopper_short": (f"{E}/episodes_short", [0, 1], episodes("hopper", M)),
    "round1_episodes_halfcheetah": (f"{E}/episodes_small", list(range(5)), episodes("halfcheetah", 5 * M)),
    "round1_episodes_halfcheetah_short": (f"{E}/episodes_short", list(range(5)), episodes("halfcheetah", M)),
    "round2_budget": (f"{E}/action_noise_50m", list(range(5)), action_noise(("a001", "a03"), iv=False, budget=50 * M)),
    "round2_posture_dist": (f"{E}/posture_gauss_small", list(range(5)),
                            posture("hopper", ("ea",), ("0.1",), True, dist="gaussian")),
    "round2_humanoid_authors": (f"{E}/humanoid_authors_small", list(range(5)),
                                posture("humanoid", ("ea",), ("0.1", "0.03"), False, budget=10 * M, hidden=64,
                                        alive=1.0, stall=0.0)),
    "round2_ten_seeds_episodes": (f"{E}/episodes_seeds5_9", list(range(5, 10)), episodes("hopper", 5 * M)),
    "round2_ten_seeds_action_noise": (f"{E}/action_noise_seeds5_9", list(range(5, 10)),
                                      action_noise(FIXED + INC, iv=False)),
    "round3_claim6_50m": (f"{E}/action_noise_50m_rl_seeds5_9", list(range(5, 10)),
                          action_noise(("a001", "a03"), iv=False, budget=50 * M, rewards=("rl",))),
    "round3_claim8_50m": (f"{E}/action_noise_50m_ea_seeds5_9", list(range(5, 10)),
                          action_noise(("a001", "a03"), iv=False, budget=50 * M, rewards=("ea",))),
    "round3_claim10_posture_ea": (f"{E}/posture_matched_small", list(range(10)), posture("hopper", ("ea",), ("0.42",), True)),
    "round3_claim10_posture_rl": (f"{E}/posture_matched_small", list(range(10)), posture("hopper", ("rl",), ("0.33",), True)),
    "round3_claim10_action_iv": (f"{E}/action_noise_iv_seeds5_9", list(range(5, 10)), action_noise(("a03",), iv=True)),
}


@functools.lru_cache(maxsize=None)
def jobs_of(preset, *overrides):
    """The composed jobs (each a Hydra composition: computed once per test session)."""
    return presets.jobs(preset, *overrides)


def facts(job):
    c, n = job.config, job.config.noise
    return (c.task.name, c.reward.name, c.reward.alive, c.reward.stall, c.task.hidden, n.init, n.init_dist, n.action,
            n.schedule, n.action_max, c.es.episodes, c.step_budget, c.iv.enabled)


def test_every_round_preset_has_its_expected_job_list():
    assert sorted(p for p in presets.names() if p.startswith("round")) == sorted(EXPECTED)


@pytest.mark.parametrize("preset", EXPECTED)
def test_a_preset_sweeps_its_conditions_times_its_seeds_seeds_outermost(preset):
    _, seeds, rows = EXPECTED[preset]
    listed = presets.job_overrides(preset)
    assert len(listed) == len(rows) * len(seeds)
    job_seeds = [int(next(o for o in job if o.startswith("es.seed="))[8:]) for job in listed]
    # seeds outermost: the jobs of one seed come together, in the seeds' order
    assert job_seeds == [s for s in seeds for _ in rows]


@pytest.mark.parametrize("preset", EXPECTED)
def test_a_presets_jobs_train_what_is_written_down_in_the_sweep_directory(preset):
    sweep_dir, seeds, rows = EXPECTED[preset]
    s = seeds[-1]
    found = jobs_of(preset, f"es.seed={s}")
    assert {j.sweep_dir for j in found} == {sweep_dir}
    assert {j.subdir: facts(j) for j in found} == {k.format(s=s): v for k, v in rows.items()}
    assert {j.config.es.seed for j in found} == {s}


# The stages of sweeps started before the presets existed, with the shell arguments they were
# started with (scripts/reproduce.sh at c40ac1a), one seed each: the same run directories and
# configurations, all of the preset's runs of that seed.
STARTED = {
    # exp1_hopper_gauss (its seeds 0,1,2,3,4; seed 4 here)
    "round2_posture_dist": [["+experiment=posture", "scale=small", "task=hopper", "reward=ea", "noise.init=0.1",
                             "noise.init_dist=gaussian", "es.seed=4", f"hydra.sweep.dir={E}/posture_gauss_small"]],
    # exp3_hopper_50m_seed4
    "round2_budget": [["+experiment=action_noise", "scale=small", "task=hopper", "noise=a001,a03",
                       "es.max_steps=50000000", "iv.enabled=false", "es.seed=4", f"hydra.sweep.dir={E}/action_noise_50m"]],
    # exp3_hopper_ten_fixed_seed9, exp3_hopper_ten_inc_seed9
    "round2_ten_seeds_action_noise": [
        ["+experiment=action_noise", "scale=small", "task=hopper", f"noise={n}", "iv.enabled=false", "es.seed=9",
         f"hydra.sweep.dir={E}/action_noise_seeds5_9"] for n in ("a001,a03,a06", "inc_ep036,inc_ep055,inc_gen055")],
    # exp1_humanoid_seed4
    "round1_posture_humanoid": [["+experiment=posture", "scale=small", "task=humanoid", "reward=ea",
                                 "iv.enabled=false", "es.seed=4"]],
}


def _runs(found):
    return {j.run_dir: compared(j.config.to_dict()) for j in found}


@pytest.mark.parametrize("preset", STARTED)
def test_a_sweep_started_with_shell_arguments_resumes_with_its_preset(preset):
    stages = STARTED[preset]
    seed = [a for a in stages[0] if a.startswith("es.seed=")]
    started = [j for args in stages for j in presets.jobs(args[0].split("=")[1], *args[1:])]
    mine = jobs_of(preset, *seed)
    assert _runs(mine) == _runs(started) and len(mine) == len(EXPECTED[preset][2])
    # what the trainer checks on resume: no result-deciding key differs
    for a, b in zip(sorted(mine, key=lambda j: j.run_dir), sorted(started, key=lambda j: j.run_dir)):
        assert a.config.differences(b.config) == []


def test_runs_of_one_condition_from_two_presets_stay_one_condition():
    def run(i, experiment, noise):
        return S.Run(path=pathlib.Path(f"r{i}"), config={"task": {"name": "hopper"}, "reward": {"name": "ea"},
                                                          "noise": {"a03": {"init": 0.03, "action": 0.3},
                                                                    "a001": {"init": 0.03, "action": 0.01}}[noise],
                                                          "es": {"seed": i, "max_steps": 50 * M}},
                     overrides=[f"+experiment={experiment}", f"noise={noise}", f"es.seed={i}"]
                     + (["scale=small", "es.max_steps=50000000", "iv.enabled=false"] if experiment == "action_noise"
                        else []))
    runs = [run(0, "action_noise", "a03"), run(1, "round2_budget", "a03"), run(2, "action_noise", "a001"),
            run(3, "round2_budget", "a001")]
    common = S.assign_conditions(runs)
    assert [r.condition for r in runs] == [(("noise", "a03"),)] * 2 + [(("noise", "a001"),)] * 2
    assert ("experiment", "action_noise|round2_budget") in common and ("es.max_steps", "50000000") in common


def test_reproduce_sh_lists_existing_presets_seed_by_seed_and_refuses_unknown_stages():
    def sh(*args):
        return subprocess.run(["bash", str(REPO / "scripts" / "reproduce.sh"), *args], capture_output=True, text=True,
                              timeout=60)
    stages = sh("--list").stdout.split()
    named = {s.split(":")[0] for s in stages}
    assert named == set(EXPECTED)
    for s in stages:   # a seed of a preset is one of the preset's own seeds
        p, _, seed = s.partition(":")
        assert not seed or int(seed) in EXPECTED[p][1], s
    # the seeds of every seed-split preset are all there, and each seed's stages of round 2's
    # parts B and D come before the next seed's
    for p in named:
        split = [int(s.partition(":")[2]) for s in stages if s.startswith(p + ":")]
        assert not split or sorted(split) == EXPECTED[p][1], p
    round2 = sh("--list", "round2").stdout.split()
    assert round2[:3] == ["round2_budget:0", "round2_posture_dist:0", "round2_humanoid_authors:0"]
    assert round2.index("round2_humanoid_authors:4") < round2.index("round2_ten_seeds_action_noise:5")
    bad = sh("--list", "round2_budget:1", "nope:2")
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.strip() == ("reproduce.sh: unknown stage nope:2: there is no conf/experiment/nope.yaml "
                                  "(stages: round1, round2, round3, round3_matched, a preset or PRESET:SEED)")


def test_the_presets_cli_lists_jobs_and_its_dir_and_refuses_an_unknown_preset_in_one_line(capsys):
    assert [presets.describe(j) for j in jobs_of("round2_humanoid_authors", "es.seed=4")] == [
        f"{E}/humanoid_authors_small/humanoid_ea_init0.1_seed4: humanoid ea alive=1 stall=0 hidden 64 | posture 0.1 "
        "uniform, action 0.01 fixed | episodes 1 | 10,000,000 steps | IV off",
        f"{E}/humanoid_authors_small/humanoid_ea_init0.03_seed4: humanoid ea alive=1 stall=0 hidden 64 | posture "
        "0.03 uniform, action 0.01 fixed | episodes 1 | 10,000,000 steps | IV off"]
    assert presets.main(["round2_budget", "--dir"]) == 0
    assert capsys.readouterr().out == f"{E}/action_noise_50m\n"
    bad = subprocess.run([sys.executable, "-m", "mjvar.presets", "nope"], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, MUJOCO_GL="disable"))
    assert bad.returncode == 2
    assert re.fullmatch(r"mjvar\.presets: preset 'nope': there is no experiment/nope\.yaml; allowed: action_noise, "
                        r"episodes, .*round3_claim8_50m\n", bad.stderr)
