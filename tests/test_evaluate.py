"""Post-evaluation and robustness test of evolved controllers (`python -m mjvar.evaluate`).

One tiny real Hopper run (3000 steps, 6 individuals, 8 hidden units) is trained once for
the module under pytest's tmp dir; tests that damage a run work on copies of it.
"""
import csv
import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from mjvar.apps import evaluate as E
from mjvar.evaluation import protocol as P
from mjvar.store.checkpoint import load_controller
from mjvar.evaluation.parallel import LocalBackend
from mjvar.variations import NoiseConfig

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
# posture noise 0.05 rad: distinguishable from the robustness test's 0.1 and the default 0.1
OVERRIDES = ["task=hopper", "reward=ea", "noise.init=0.05", "es.seed=0", "es.max_steps=3000",
             "es.pop_size=6", "task.hidden=8", "log.console=false", "parallel.workers=1"]


def make_run(run_dir, overrides):
    """What `python -m mjvar.train <overrides>` leaves in its run directory."""
    from mjvar.config import from_hydra
    from mjvar.apps.train import _run_json, train
    run_dir = pathlib.Path(run_dir)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = from_hydra(compose("config", overrides=list(overrides)))
    train(cfg, run_dir)
    _run_json(cfg, run_dir, overrides)
    return run_dir


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("evaluate") / "0_hopper_ea", OVERRIDES)


@pytest.fixture
def run_copy(trained_run, tmp_path):
    dst = tmp_path / "sweep" / "0_hopper_ea"
    shutil.copytree(trained_run, dst)
    for f in ("evaluation.json", "evaluation.csv"):
        (dst / f).unlink(missing_ok=True)
    return dst


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "mjvar.evaluate", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout,
                          env={k: v for k, v in os.environ.items() if k != "MUJOCO_GL"})


# ---- the paper's protocol -----------------------------------------------------------------------

def test_robustness_levels_are_exactly_the_papers():
    paper = [0.01, 0.07, 0.13, 0.19, 0.25, 0.31, 0.37, 0.43, 0.49, 0.55]
    assert P.ROBUSTNESS_ACTION_NOISE.tolist() == paper      # exact float equality, not approx
    assert P.ROBUSTNESS_INIT_NOISE == 0.1
    assert P.ROBUSTNESS_EPISODES == 10
    assert (P.POSTEVAL_EPISODES, P.POSTEVAL_ACTION_NOISE) == (10, 0.01)


def test_episode_seeds_depend_only_on_the_seed_key():
    post, robust = P.episode_seeds(0)
    assert post.shape == (10,) and robust.shape == (10, 10)
    np.testing.assert_array_equal(post, P.episode_seeds(0)[0])
    np.testing.assert_array_equal(robust, P.episode_seeds(0)[1])
    assert len(np.unique(robust)) == 100                      # 100 different episodes
    assert not np.array_equal(post, P.episode_seeds(1)[0])
    assert P.episode_seeds(0, episodes=20)[0].shape == (20,)


# ---- what evaluate writes ------------------------------------------------------------------------

def test_evaluate_writes_both_result_files_with_the_documented_shape(run_copy, capsys):
    assert E.main([f"run={run_copy}"]) == 0
    printed = capsys.readouterr().out
    assert str(run_copy) in printed and "post-evaluation" in printed and "robustness" in printed
    assert "evaluated 1 run in" in printed                   # the wall time

    ev = json.loads((run_copy / "evaluation.json").read_text())
    ctrl = load_controller(run_copy / "best.npz")
    assert {"run", "task", "reward", "controller", "post_evaluation", "robustness"} <= set(ev)
    assert (ev["task"], ev["reward"]) == ("hopper", "ea")
    assert ev["controller"] == json.loads(json.dumps(ctrl.meta))
    post = ev["post_evaluation"]
    assert post["init_noise"] == 0.05                        # the run's own posture noise ...
    assert post["action_noise"] == 0.01                      # ... and the paper's action noise
    assert post["episodes"] == 10 and len(post["returns"]) == 10 and len(post["lengths"]) == 10
    assert post["mean"] == pytest.approx(np.mean(post["returns"]))
    assert post["std"] == pytest.approx(np.std(post["returns"]))
    rb = ev["robustness"]
    assert rb["init_noise"] == 0.1
    assert rb["action_noise_levels"] == P.ROBUSTNESS_ACTION_NOISE.tolist()
    returns = np.array(rb["returns"])
    assert returns.shape == (10, 10) and np.array(rb["lengths"]).shape == (10, 10)
    np.testing.assert_allclose(rb["mean"], returns.mean(axis=1))
    np.testing.assert_allclose(rb["std"], returns.std(axis=1))
    assert rb["overall_mean"] == pytest.approx(returns.mean())

    rows = read_csv(run_copy / "evaluation.csv")
    assert list(rows[0]) == list(P.CSV_COLUMNS)
    assert len(rows) == 10 + 100
    post_rows = [r for r in rows if r["test"] == "post_evaluation"]
    robust_rows = [r for r in rows if r["test"] == "robustness"]
    assert [float(r["return"]) for r in post_rows] == post["returns"]
    assert [int(r["seed"]) for r in post_rows] == post["seeds"]
    assert sorted({float(r["action_noise"]) for r in robust_rows}) == rb["action_noise_levels"]
    assert {float(r["init_noise"]) for r in robust_rows} == {0.1}
    by_level = {}
    for r in robust_rows:
        by_level.setdefault(float(r["action_noise"]), []).append(float(r["return"]))
    for level, mean in zip(rb["action_noise_levels"], rb["mean"]):
        assert len(by_level[level]) == 10 and np.mean(by_level[level]) == pytest.approx(mean)


def test_evaluate_logs_the_documented_tensorboard_tags(run_copy):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    P.evaluate_run(run_copy)
    ev = json.loads((run_copy / "evaluation.json").read_text())
    eval_files = sorted((run_copy / "tb").glob("*.eval"))
    assert eval_files
    acc = EventAccumulator(str(eval_files[-1]))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    levels = [f"eval/robustness/sigma_{x:.2f}" for x in P.ROBUSTNESS_ACTION_NOISE]
    assert {"eval/posteval_mean", "eval/posteval_std", "eval/robustness_mean", "eval/robustness_curve",
            *levels} == tags
    last_steps = json.loads((run_copy / "progress.jsonl").read_text().splitlines()[-1])["steps"]
    (posteval,) = acc.Scalars("eval/posteval_mean")
    assert posteval.step == last_steps
    assert posteval.value == pytest.approx(ev["post_evaluation"]["mean"], rel=1e-6)
    curve = acc.Scalars("eval/robustness_curve")
    assert [s.step for s in curve] == list(range(10))
    np.testing.assert_allclose([s.value for s in curve], ev["robustness"]["mean"], rtol=1e-6)
    (sigma_055,) = acc.Scalars("eval/robustness/sigma_0.55")
    assert sigma_055.value == pytest.approx(ev["robustness"]["mean"][-1], rel=1e-6)


def test_post_evaluation_is_reproducible_for_the_same_seed(run_copy):
    settings = P.EvalSettings(tensorboard=False)
    a = P.evaluate_run(run_copy, settings)
    b = P.evaluate_run(run_copy, settings)
    assert a["post_evaluation"]["returns"] == b["post_evaluation"]["returns"]
    assert a["robustness"]["returns"] == b["robustness"]["returns"]
    c = P.evaluate_run(run_copy, P.EvalSettings(seed=1, tensorboard=False))
    assert c["post_evaluation"]["seeds"] != a["post_evaluation"]["seeds"]
    assert c["post_evaluation"]["returns"] != a["post_evaluation"]["returns"]


def test_episodes_are_the_backends_with_the_tested_noise(run_copy):
    """Each test is the batched evaluator on the stated seeds and variations, nothing else."""
    res = P.evaluate_run(run_copy, P.EvalSettings(tensorboard=False))
    ctrl = load_controller(run_copy / "best.npz")
    backend = LocalBackend(ctrl.task, ctrl.reward, ctrl.noise, ctrl.hidden, workers=1)
    post = res["post_evaluation"]
    direct = backend.evaluate(ctrl.params[None], ctrl.normalizer, np.array([post["seeds"]]),
                              noise=NoiseConfig(init=0.05, action=0.01))
    assert direct.returns[0].tolist() == post["returns"]
    rb = res["robustness"]
    level = 7
    direct = backend.evaluate(ctrl.params[None], ctrl.normalizer, np.array([rb["seeds"][level]]),
                              noise=NoiseConfig(init=0.1, action=float(P.ROBUSTNESS_ACTION_NOISE[level])))
    assert direct.returns[0].tolist() == rb["returns"][level]
    # the tested action noise matters: the 0.55 set is not the 0.01 set rerun
    assert rb["returns"][0] != rb["returns"][-1]


def test_init_noise_action_noise_and_episodes_override_the_post_evaluation(run_copy, capsys):
    before = sorted((run_copy / "tb").glob("*.eval"))
    assert E.main([f"run={run_copy}", "init_noise=0.02", "action_noise=0.3", "episodes=4",
                   "tensorboard=false"]) == 0
    post = json.loads((run_copy / "evaluation.json").read_text())["post_evaluation"]
    assert (post["init_noise"], post["action_noise"], post["episodes"]) == (0.02, 0.3, 4)
    assert len(post["returns"]) == 4
    rows = read_csv(run_copy / "evaluation.csv")
    assert len(rows) == 4 + 100
    assert sorted((run_copy / "tb").glob("*.eval")) == before      # tensorboard=false


def test_sweep_and_run_lists_evaluate_every_run(run_copy, capsys):
    second = run_copy.parent / "1_hopper_ea"
    shutil.copytree(run_copy, second)
    assert E.main([f"sweep={run_copy.parent}", "tensorboard=false"]) == 0
    assert (run_copy / "evaluation.json").is_file() and (second / "evaluation.json").is_file()
    assert "evaluated 2 runs" in capsys.readouterr().out
    for arg in ([f"run=[{run_copy},{second}]"], [f"run={run_copy},{second}"],
                [f"run={run_copy}", f"run={second}"]):
        assert E.main(arg + ["tensorboard=false"]) == 0
        assert "evaluated 2 runs" in capsys.readouterr().out
    assert E.resolve_runs([run_copy], [run_copy.parent]) == [run_copy, second]   # no duplicates


# ---- bad input -------------------------------------------------------------------------------------

def _one_error_line(capsys):
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert err[0].startswith("mjvar.evaluate: error: ")
    return err[0]


def test_a_run_without_best_npz_is_a_one_line_error_naming_it(run_copy, capsys):
    (run_copy / "best.npz").unlink()
    assert E.main([f"run={run_copy}"]) == 2
    line = _one_error_line(capsys)
    assert str(run_copy) in line and "best.npz" in line


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_an_unreadable_controller_is_a_one_line_error_naming_the_file(run_copy, capsys, damage):
    path = run_copy / "best.npz"
    data = path.read_bytes()
    path.write_bytes({"truncate": data[:len(data) // 2], "garbage": b"not a controller" * 10,
                      "empty": b""}[damage])
    assert E.main([f"run={run_copy}"]) == 2
    line = _one_error_line(capsys)
    assert str(path) in line
    assert not (run_copy / "evaluation.json").exists()


def test_a_sweep_with_no_runs_is_an_error(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert E.main([f"sweep={tmp_path / 'empty'}"]) == 2
    line = _one_error_line(capsys)
    assert str(tmp_path / "empty") in line and "no runs" in line


def test_bad_runs_stop_the_evaluation_before_any_episode(run_copy, tmp_path, capsys):
    bad = tmp_path / "not_a_run"
    bad.mkdir()
    assert E.main([f"run={run_copy}", f"run={bad}"]) == 2
    assert str(bad) in _one_error_line(capsys)
    assert not (run_copy / "evaluation.json").exists()


@pytest.mark.parametrize("args,match", [
    ([], "nothing to evaluate"),
    (["run=x", "colour=red"], "unknown key 'colour'"),
    (["run=x", "episodes=0"], "episodes=0"),
    (["run=x", "action_noise=-1"], "action_noise=-1"),
    (["run=x", "seed=abc"], "seed='abc'"),
    (["runx"], "not key=value"),
])
def test_bad_keys_are_one_line_errors(args, match, capsys):
    assert E.main(args) == 2
    assert match in _one_error_line(capsys)


def test_cli_exits_with_status_2_and_no_traceback(run_copy):
    (run_copy / "best.npz").write_bytes(b"\x00" * 10)
    proc = cli(f"run={run_copy}")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]      # one line, no warnings
    assert str(run_copy / "best.npz") in proc.stderr


def test_gait_is_the_backends_episode_and_without_variations_ignores_the_seed(trained_run):
    """P.gait runs one episode in the dm_control environment: with the controller's own
    variations it is the batched evaluator's episode of the same seed; without variations
    every seed gives the same episode."""
    ctrl = load_controller(trained_run / "best.npz")
    backend = LocalBackend(ctrl.task, ctrl.reward, ctrl.noise, ctrl.hidden, workers=1)
    direct = backend.evaluate(ctrl.params[None], ctrl.normalizer, np.array([[7, 8]]))
    for i, seed in enumerate((7, 8)):
        g = P.gait(ctrl, seed=seed)
        assert g["length"] == direct.lengths[0, i]
        assert g["return"] == pytest.approx(float(direct.returns[0, i]), rel=1e-9, abs=1e-9)
        assert g["speed_m_s"] == pytest.approx(g["distance_m"] / (g["length"] * 0.0165))
    assert P.gait(ctrl, seed=7)["return"] != P.gait(ctrl, seed=8)["return"]
    still = [P.gait(ctrl, seed=s, init_noise=0.0, action_noise=0.0) for s in (7, 8)]
    assert still[0] == still[1]
