"""The body and surface variations reach every tool through NoiseConfig and the task:
training (its evaluations, its log, its controller file), `mjvar.evaluate`'s
`robustness=<kind>`, the Gymnasium environments and rendering; bad values are refused
before any episode."""
import json
import pathlib

import numpy as np
import pytest

from mjvar.apps import evaluate as E
from mjvar.evaluation import protocol as P
from mjvar.store.checkpoint import load_controller
from mjvar.evaluation.parallel import LocalBackend
from mjvar.variations import NoiseConfig
from tests.test_evaluate import OVERRIDES, make_run, read_csv

BODY = ["noise.mass=0.3", "noise.friction=0.2", "noise.schedule=inc_generation", "noise.action_max=0.5",
        "noise.scheduled=strength"]


@pytest.fixture(scope="module")
def body_run(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("bodies") / "0_hopper_ea", OVERRIDES + BODY)


def test_training_runs_under_the_body_variations_and_logs_their_amplitudes(body_run):
    rows = [json.loads(x) for x in (body_run / "progress.jsonl").read_text().splitlines()]
    assert all(r["mass"] == 0.3 and r["friction"] == 0.2 and r["length"] == 0.0 for r in rows)
    # the scheduled strength rises with the steps done: max(0, 0.5 * progress) at each generation's start
    strength = [r["strength"] for r in rows]
    assert strength[0] == 0.0 and all(b > a for a, b in zip(strength, strength[1:]))
    # the CSV: the standard columns, then the body amplitudes (a run without them has none)
    from mjvar.store.runlog import CSV_KEYS
    header = (body_run / "progress.csv").read_text().splitlines()[0].split(",")
    assert header == CSV_KEYS + ["friction", "mass", "strength", "length"]
    assert [float(r["strength"]) for r in read_csv(body_run / "progress.csv")] == strength
    noise = load_controller(body_run / "best.npz").noise
    assert (noise.mass, noise.friction, noise.scheduled) == (0.3, 0.2, "strength")
    assert json.loads((body_run / "run.json").read_text())["noise"]["mass"] == 0.3


def test_training_results_depend_on_the_body_variations(body_run, tmp_path):
    plain = make_run(tmp_path / "plain", OVERRIDES)
    a = [json.loads(x)["fitness_best"] for x in (body_run / "progress.jsonl").read_text().splitlines()]
    b = [json.loads(x)["fitness_best"] for x in (plain / "progress.jsonl").read_text().splitlines()]
    assert a[0] != b[0]


@pytest.mark.parametrize("kind", ["mass", "length"])
def test_robustness_kind_tests_the_controller_under_that_variation(body_run, tmp_path, kind):
    run = tmp_path / "run"
    import shutil
    shutil.copytree(body_run, run)
    assert E.main([f"run={run}", "robustness=action"]) == 0
    paper = (run / "evaluation.json").read_bytes()
    assert E.main([f"run={run}", f"robustness={kind}"]) == 0
    assert (run / "evaluation.json").read_bytes() == paper     # the paper's test is left as it was
    res = json.loads((run / f"evaluation_{kind}.json").read_text())
    rb = res["robustness"]
    assert rb["variation"] == kind and rb["levels"] == P.ROBUSTNESS_BODY_LEVELS.tolist()
    assert rb["action_noise_levels"] == [0.01] * 10
    ctrl = load_controller(run / "best.npz")
    backend = LocalBackend(ctrl.task, ctrl.reward, ctrl.noise, ctrl.hidden, workers=1)
    level = 8
    direct = backend.evaluate(ctrl.params[None], ctrl.normalizer, np.array([rb["seeds"][level]]),
                              noise=NoiseConfig(init=0.1, action=0.01, **{kind: rb["levels"][level]}))
    assert direct.returns[0].tolist() == rb["returns"][level]
    assert rb["returns"][0] != rb["returns"][level]     # the amplitude acts
    rows = read_csv(run / f"evaluation_{kind}.csv")
    assert [float(r[kind]) for r in rows if r["test"] == "robustness"][::10] == rb["levels"]
    tags = {p.name for p in (run / "tb").glob("*.eval")}
    assert tags
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(run / "tb"))
    acc.Reload()
    assert {f"eval/robustness/{kind}_0.20", f"eval/robustness_{kind}_mean", f"eval/robustness_{kind}_curve",
            "eval/robustness_mean", "eval/posteval_mean"} <= set(acc.Tags()["scalars"])


def test_an_unknown_robustness_kind_is_a_one_line_error(capsys):
    assert E.main(["run=x", "robustness=gravity"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "robustness" in err[0] and "friction" in err[0] and "action" in err[0]


def test_the_gymnasium_keywords_reach_the_task_and_replay_its_episodes():
    import gymnasium
    import mjvar.gym  # noqa: F401
    import mjvar.tasks as T
    env = gymnasium.make("mjvar/Hopper-v0", mass=0.4, length=0.2, body_scope="global")
    noise = env.unwrapped.task.noise
    assert (noise.mass, noise.length, noise.body_scope) == (0.4, 0.2, "global")
    ref = T.load("hopper", noise=noise)

    def run(reset, step):
        """The rewards of an episode under fixed random actions, until it ends."""
        out, rng = [], np.random.default_rng(0)
        reset()
        for _ in range(30):
            rew, done = step(rng.uniform(-1, 1, 3))
            out.append(rew)
            if done:
                break
        return out

    def gym_step(e):
        def step(a):
            _, rew, term, trunc, _ = e.step(a)
            return rew, term or trunc
        return step
    a = run(lambda: env.reset(options={"episode_seed": 5}), gym_step(env))
    ref.task.next_episode_seed = 5

    def ref_step(a):
        ts = ref.step(a)
        return ts.reward, ts.last()
    b = run(ref.reset, ref_step)
    assert a == b and len(a) > 3
    plain = gymnasium.make("mjvar/Hopper-v0")
    c = run(lambda: plain.reset(options={"episode_seed": 5}), gym_step(plain))
    assert c != a
    with pytest.raises(ValueError, match=r"mass=1\.5 is not allowed"):
        gymnasium.make("mjvar/Hopper-v0", mass=1.5)
    with pytest.raises(ValueError, match="body_scope='foo' is unknown; allowed: part, global"):
        gymnasium.make("mjvar/Hopper-v0", body_scope="foo")


RENDER = """
import numpy as np
from mjvar.render.camera import render_episode
from tests.test_render import make_controller
c = make_controller()
kw = dict(width=64, height=48, steps=2, seed=1)
nominal, _ = render_episode(c, **kw)
longer, _ = render_episode(c, length=0.5, **kw)
again, _ = render_episode(c, length=0.5, **kw)
print(int(np.array_equal(nominal[0], longer[0])), int(np.array_equal(again, longer)))
"""


def test_rendering_meets_the_overridden_body():
    import os
    import subprocess
    import sys
    root = pathlib.Path(__file__).resolve().parents[1]
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=str(root))
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run([sys.executable, "-c", RENDER], env=env, cwd=root, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    # the reset frame already shows other limbs (the posture noise is the same), and the
    # episode replays
    assert proc.stdout.split() == ["0", "1"]


def test_a_bad_render_amplitude_is_refused_in_one_line(tmp_path):
    from mjvar.store.checkpoint import save_controller
    from tests.test_render import cli, make_controller
    save_controller(tmp_path / "best.npz", make_controller())
    proc = cli(f"controller={tmp_path / 'best.npz'}", "mass=1.5", "width=64", "height=48", "steps=2")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "mass=1.5" in lines[0] and "[0, 1)" in lines[0]
    assert not list(pathlib.Path(tmp_path).glob("**/*.mp4"))
