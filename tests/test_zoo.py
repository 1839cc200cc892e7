"""mjvar's zoo: the pretrained controllers are what provenance.json says (file digest,
scores, behaviour class, re-measured here), and `controller=zoo:NAME` works in every tool
and in the Gymnasium adapter, with one line for a name the zoo does not have."""
import hashlib
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import mjvar
from mjvar import zoo
from mjvar.analysis.behaviour import CLASSES
from mjvar.config import paper_task
from mjvar.evaluation.protocol import EvalSettings, evaluate_run, gait
from mjvar.settings import UsageError

REPO = pathlib.Path(__file__).resolve().parents[1]
ENV = dict(os.environ, MUJOCO_GL="disable", PYTHONPATH=str(REPO))
ROBOTS = zoo.names()


def _cli(tmp_path, *args, timeout=300):
    return subprocess.run([sys.executable, "-m", *args], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                          timeout=timeout)


def test_the_zoo_has_a_controller_per_robot_it_lists():
    assert "hopper" in ROBOTS and len(ROBOTS) == len(set(ROBOTS))
    assert set(ROBOTS) <= set(mjvar.ROBOTS)
    # nothing else is shipped beside them
    shipped = {p.name for p in zoo.HERE.iterdir() if p.suffix == ".npz"}
    assert shipped == {f"{r}.npz" for r in ROBOTS}


@pytest.mark.parametrize("robot", ROBOTS)
def test_a_zoo_file_is_the_one_its_provenance_names(robot):
    p = zoo.provenance(robot)
    data = zoo.path(robot).read_bytes()
    assert hashlib.sha256(data).hexdigest() == p["sha256"]
    c = zoo.load(robot)
    assert (c.task, c.reward, c.hidden) == (robot, p["reward"], p["hidden"])
    assert c.noise.to_dict() == p["noise"] and int(c.meta["seed"]) == p["seed"]
    assert p["behaviour"]["class"] in CLASSES
    for k in ("command", "commit", "seed", "score", "budget_steps", "paper_budget_steps", "note"):
        assert p[k] not in (None, ""), k
    assert p["command"].startswith("python -m mjvar.train")
    assert p["paper_budget_steps"] == paper_task(robot).max_steps
    assert p["short_budget"] == (p["budget_steps"] < p["paper_budget_steps"])
    if p["short_budget"]:   # said plainly, in the words the docs use
        assert "paper" in p["note"]
    # the chosen candidate is the best of those measured
    assert p["score"]["posteval_mean"] == max(c["posteval_mean"] for c in p["candidates"])


def _remeasure(robot, tmp_path):
    p = zoo.provenance(robot)
    c = zoo.load(robot)
    ev = evaluate_run(tmp_path, EvalSettings(tensorboard=False, workers=1), controller=c)
    g = gait(c, seed=0, init_noise=0.0, action_noise=0.0)
    assert round(ev["post_evaluation"]["mean"], 2) == p["score"]["posteval_mean"]
    assert round(ev["robustness"]["overall_mean"], 2) == p["score"]["robustness_mean"]
    assert (g["length"], round(g["distance_m"], 3)) == (p["behaviour"]["length"], p["behaviour"]["distance_m"])


def test_the_zoo_hopper_scores_what_its_provenance_says_and_walks(tmp_path):
    _remeasure("hopper", tmp_path)
    assert zoo.provenance("hopper")["behaviour"]["class"] == "walks"


@pytest.mark.slow
@pytest.mark.parametrize("robot", [r for r in ROBOTS if r != "hopper"])
def test_every_zoo_controller_scores_what_its_provenance_says(robot, tmp_path):
    _remeasure(robot, tmp_path)


def test_controller_file_resolves_zoo_names_and_leaves_paths(tmp_path):
    assert zoo.controller_file("zoo:hopper") == zoo.HERE / "hopper.npz"
    assert zoo.controller_file("a/b.npz") == pathlib.Path("a/b.npz")
    assert zoo.controller_file("~/b.npz") == pathlib.Path.home() / "b.npz"
    assert zoo.output_place("zoo:hopper") == (pathlib.Path("."), "zoo_hopper")
    assert zoo.output_place("runs/x/best.npz") == (pathlib.Path("runs/x"), "best")
    with pytest.raises(UsageError, match=r"^zoo:nope is not in mjvar's zoo; allowed: zoo:hopper"):
        zoo.controller_file("zoo:nope")


def test_evaluate_takes_a_zoo_controller_and_writes_in_the_current_folder(tmp_path):
    r = _cli(tmp_path, "mjvar.evaluate", "controller=zoo:hopper", "tensorboard=false", "workers=1")
    assert r.returncode == 0, r.stderr
    ev = json.loads((tmp_path / "zoo_hopper_evaluation" / "evaluation.json").read_text())
    assert round(ev["post_evaluation"]["mean"], 2) == zoo.provenance("hopper")["score"]["posteval_mean"]
    assert not list(zoo.HERE.glob("*evaluation*"))   # nothing written into the package


def test_render_takes_a_zoo_controller(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mjvar.render", "controller=zoo:hopper", "steps=3", "width=64",
                        "height=48"], cwd=tmp_path, env=dict(ENV, MUJOCO_GL="egl"), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "zoo_hopper_hopper_seed0.mp4").stat().st_size > 0


def test_ivscan_takes_a_zoo_controller(tmp_path):
    r = _cli(tmp_path, "mjvar.ivscan", "controller=zoo:hopper", "grid=[0,0.3]", "repeats=1", "pop_size=4",
             "figure=false", "workers=1")
    assert r.returncode == 0, r.stderr
    scan = json.loads((tmp_path / "zoo_hopper_ivscan_action.json").read_text())
    assert scan["controller"] == str(zoo.path("hopper")) and scan["run"] is None


@pytest.mark.parametrize("app,args", [("mjvar.evaluate", []), ("mjvar.render", []), ("mjvar.ivscan", []),
                                      ("mjvar.view", ["screenshot=x.png"]), ("mjvar.bench", ["task=hopper"])])
def test_an_unknown_zoo_name_is_one_line_in_every_tool(tmp_path, app, args):
    r = _cli(tmp_path, app, "controller=zoo:nope", *args, timeout=120)
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert "zoo:nope is not in mjvar's zoo; allowed: zoo:hopper" in lines[0]


def test_the_gymnasium_adapter_plays_a_zoo_controller_as_the_dm_control_task_does():
    gymnasium = pytest.importorskip("gymnasium")
    import mjvar.gym  # noqa: F401  (registers the ids)
    from mjvar.evaluation.rollout import rollout
    env = gymnasium.make("mjvar/Hopper-v0", controller="zoo:hopper")
    c = env.unwrapped.controller
    assert env.unwrapped.task.noise == c.noise and env.unwrapped.task.reward == c.reward
    obs, _ = env.reset(options={"episode_seed": 7})
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(c.act(obs))
        total, steps, done = total + reward, steps + 1, terminated or truncated
    ep = rollout(c.environment(), c, seed=7)
    assert (total, steps) == (ep.reward, ep.length)
    # a keyword given beside the controller wins over its own
    assert gymnasium.make("mjvar/Hopper-v0", controller="zoo:hopper", action_noise=0.3).unwrapped.task.noise.action \
        == 0.3
    with pytest.raises(ValueError, match=r"is a hopper controller and this environment is ant; make "
                                         r"'mjvar/Hopper-v0' with it"):
        gymnasium.make("mjvar/Ant-v0", controller="zoo:hopper")
    assert np.isfinite(total)


def test_the_reference_page_shows_the_provenance_table():
    """docs/reference/zoo.md's table is scripts/make_zoo.py's table of provenance.json."""
    sys.path.insert(0, str(REPO / "scripts"))
    try:
        import make_zoo
    finally:
        sys.path.remove(str(REPO / "scripts"))
    entries = json.loads(zoo.PROVENANCE.read_text())["controllers"]
    assert make_zoo.table(entries) in (REPO / "docs" / "reference" / "zoo.md").read_text()
