"""reward.alive / reward.stall: the alive bonus and stall weight of a run's reward set.

Unset, they leave every result as it was: the digests below were computed with the code
before the keys existed (commit eb5e4c4) from tiny fixed runs, and pin the reproducible
columns of progress.jsonl, every array of best.npz (its header included), the
evaluation's evaluation.csv and one dm_control episode of the best controller. Set, they
reach training, the controller file, the evaluation and the dm_control environment alike,
are refused where they mean nothing, and a resume with another value is refused.
"""
import dataclasses
import hashlib
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from mjvar.store import checkpoint as ckpt
from mjvar.config import TrainConfig, from_hydra
from mjvar.evaluation.protocol import EvalSettings, evaluate_run, gait, post_evaluate, _backend, _test_noise
from mjvar.apps.train import Trainer, train

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
BASE = ["es.pop_size=6", "task.hidden=8", "es.max_steps=3000", "log.console=false", "parallel.workers=1",
        "log.tensorboard=false"]
NOT_REPRODUCIBLE = ("wall_s", "steps_per_s")

# (generations, digest of progress.jsonl and best.npz, digest of evaluation.csv, gait of best.npz)
PINNED = {
    "hopper-ea": (14, "a8824960eb0e58b3336a1f4a1dd6baaac02bcf77713cffdfdf5d1d16c6491e4e",
                  "1813e2415f2452f198bd5e320c20d5d87aed954075b7611bf533a707e9fb1838", (23.801199891364156, 26)),
    "humanoid-ea": (14, "217e962585b18eec04e5df6f62413db66c3efa19b96bdbd2d9b06ebd5883f7f6",
                    "5f4e556976b560416b12b791c0ce7b4f436ee039dcf74ff6c95c3ef315e1eb24", (8.988185910102736, 24)),
    "ant-ea": (14, "d1dfd55a912a3d41c5a3c3ccaff7c184eb0844b4bd4da3767b9069b6f738989e",
               "6b0fd745cef3dd426bf948c0b343df89bbf189e5d3a0a2aecdb9e1a893e52d16", (-7.246417154391615, 20)),
    "hopper-rl": (6, "244e719ef44e95a4a546d1bf8468dac478a62d305e54f3d5ffd61458fb94ff51",
                  "6de48ad90d794ecf6914775fafd43db22d60ef2d7954bd784d587976f88092cd", (81.6179408674853, 84)),
}


def make_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return from_hydra(compose("config", overrides=BASE + list(overrides)))


def run_digest(run: pathlib.Path):
    """(generations, SHA-256 of the reproducible progress.jsonl columns and best.npz's arrays)."""
    rows = [json.loads(line) for line in (run / "progress.jsonl").read_text().splitlines() if line.strip()]
    rows = [{k: v for k, v in r.items() if k not in NOT_REPRODUCIBLE} for r in rows]
    h = hashlib.sha256(json.dumps(rows, sort_keys=True).encode())
    members = controller_members(run / "best.npz")
    for name in sorted(members):
        h.update(name.encode())
        h.update(members[name].tobytes())
    return len(rows), h.hexdigest()


def controller_members(path):
    """best.npz's content as the members of mjvar 0.1's .npz, on which the pins were
    computed: the header (as JSON, its format named as 0.1 named it, without the file's
    own SHA-256), the parameters and the normaliser's arrays."""
    header, tensors = ckpt._unsealed(path.read_bytes(), str(path))
    assert header["format"] == ckpt.CONTROLLER_FORMAT
    return {"header": np.array(json.dumps({**header, "format": "mjvar-controller-1"})), **tensors}


def trained(tmp_path_factory, name, *overrides):
    run = tmp_path_factory.mktemp(name) / "run"
    cfg = make_cfg(*overrides)
    train(cfg, run, run_json=list(overrides))
    return cfg, run


def evaluated(run):
    evaluate_run(run, EvalSettings(episodes=3, workers=1, tensorboard=False))
    g = gait(ckpt.load_controller(run / "best.npz"), seed=0)
    return hashlib.sha256((run / "evaluation.csv").read_bytes()).hexdigest(), (g["return"], g["length"])


@pytest.mark.parametrize("case", PINNED)
def test_unset_keys_give_the_same_bytes_as_before_the_keys_existed(tmp_path_factory, case):
    task, reward = case.split("-")
    cfg, run = trained(tmp_path_factory, case, f"task={task}", f"reward={reward}")
    assert (cfg.reward.alive, cfg.reward.stall) == (None, None)
    gens, digest, eval_digest, episode = PINNED[case]
    assert run_digest(run) == (gens, digest)
    assert evaluated(run) == (eval_digest, episode)
    header = ckpt.load_controller(run / "best.npz")
    assert (header.reward_alive, header.reward_stall) == (None, None)


def test_the_robots_own_values_set_explicitly_give_the_unset_runs_results(tmp_path_factory):
    _, run = trained(tmp_path_factory, "explicit", "task=humanoid", "reward.alive=0.75", "reward.stall=0.01")
    _, unset = trained(tmp_path_factory, "unset", "task=humanoid")
    rows = [(run / "progress.jsonl").read_text().splitlines(), (unset / "progress.jsonl").read_text().splitlines()]
    strip = [[{k: v for k, v in json.loads(x).items() if k not in NOT_REPRODUCIBLE} for x in r] for r in rows]
    assert strip[0] == strip[1] and len(strip[0]) == PINNED["humanoid-ea"][0]
    a, b = controller_members(run / "best.npz"), controller_members(unset / "best.npz")
    assert sorted(a) == sorted(b)
    for name in a:
        if name != "header":
            assert a[name].tobytes() == b[name].tobytes(), name
    ha, hb = json.loads(str(a["header"])), json.loads(str(b["header"]))
    # only best.npz's header differs: it names the keys the run set
    assert {k: v for k, v in ha.items() if k not in ckpt.WEIGHT_KEYS} == hb
    assert (ha["reward_alive"], ha["reward_stall"]) == (0.75, 0.01)


@pytest.fixture(scope="module")
def authors_run(tmp_path_factory):
    return trained(tmp_path_factory, "authors", "task=humanoid", "reward=ea_authors")


def test_the_authors_weights_change_the_humanoids_run_and_are_recorded_everywhere(authors_run):
    cfg, run = authors_run
    assert (cfg.reward.name, cfg.reward.alive, cfg.reward.stall) == ("ea", 1.0, 0.0)
    assert run_digest(run)[1] != PINNED["humanoid-ea"][1]
    rows = [json.loads(x) for x in (run / "progress.jsonl").read_text().splitlines()]
    plain = make_cfg("task=humanoid")
    assert plain.differences(cfg) == ["reward.alive", "reward.stall"]
    saved = json.loads((run / "run.json").read_text())
    assert saved["reward"] == {"name": "ea", "alive": 1.0, "stall": 0.0}
    assert TrainConfig.from_dict(saved) == cfg
    c = ckpt.load_controller(run / "best.npz")
    assert (c.reward_alive, c.reward_stall) == (1.0, 0.0)
    # the best post-evaluation is the run's, under its own reward
    assert max(r["posteval"] for r in rows) == c.meta["posteval"]


def test_evaluation_and_dm_control_use_the_controllers_weights(authors_run):
    _, run = authors_run
    c = ckpt.load_controller(run / "best.npz")
    noise = _test_noise(c, 0.1, 0.01)
    ret, length, _ = post_evaluate(_backend(c, 1, None), c, noise, np.array([5]))
    env = c.environment(init_noise=0.1, action_noise=0.01)
    env.task.next_episode_seed = 5
    ts, total, steps = env.reset(), 0.0, 0
    while not ts.last():
        ts = env.step(c.act(ts.observation["observations"]))
        total, steps = total + ts.reward, steps + 1
        assert env.task.reward_terms["alive"] == 1.0 and env.task.reward_terms["stall"] == 0.0
    assert (steps, total) == (int(length[0]), pytest.approx(float(ret[0]), abs=1e-9))
    # the same controller under the paper's weights earns another return on the same episode
    import dataclasses
    paper = dataclasses.replace(c, reward_alive=None, reward_stall=None)
    other, _, _ = post_evaluate(_backend(paper, 1, None), paper, noise, np.array([5]))
    assert other[0] != ret[0]
    result = evaluate_run(run, EvalSettings(episodes=2, workers=1, tensorboard=False))
    assert (result["reward_alive"], result["reward_stall"]) == (1.0, 0.0)


def test_a_controller_with_other_weights_than_its_run_json_is_refused(authors_run, tmp_path):
    import dataclasses
    _, run = authors_run
    c = ckpt.load_controller(run / "best.npz")
    ckpt.save_controller(tmp_path / "best.npz", dataclasses.replace(c, reward_alive=None))
    (tmp_path / "run.json").write_text((run / "run.json").read_text())
    with pytest.raises(ValueError, match="does not belong to its run directory.*reward.alive"):
        ckpt.check_belongs_to_run(ckpt.load_controller(tmp_path / "best.npz"), tmp_path / "best.npz", tmp_path)


def test_a_resume_with_another_value_is_refused(tmp_path):
    cfg = make_cfg("task=humanoid", "reward=ea_authors")
    train(cfg, tmp_path, stop_after=1)
    for other in (make_cfg("task=humanoid"), make_cfg("task=humanoid", "reward=ea_authors", "reward.alive=0.9")):
        with pytest.raises(ckpt.CheckpointError, match=r"\(reward.alive(, reward.stall)? differ\)"):
            Trainer(other, tmp_path)
    Trainer(make_cfg("task=humanoid", "reward.alive=1.0", "reward.stall=0"), tmp_path).close()   # the same values


def test_a_checkpoint_written_before_the_keys_existed_resumes_with_them_unset():
    # the flat layout of mjvar before the schema, as a checkpoint of before the keys held it
    cfg = make_cfg()
    old = {"task": cfg.task.name, "reward": cfg.reward.name, "hidden": cfg.task.hidden, "noise": cfg.noise.to_dict(),
           "es": {**{k: getattr(cfg.es, k) for k in ("pop_size", "sigma", "lr", "weight_decay")},
                  "beta1": 0.9, "beta2": 0.999, "eps": 1e-8},
           "max_steps": cfg.es.max_steps, "episodes": cfg.es.episodes, "postevals": cfg.es.postevals,
           "seed": cfg.es.seed, "posteval_seeds": cfg.es.posteval_seeds, "iv_enabled": cfg.iv.enabled,
           **dataclasses.asdict(cfg.parallel), **dataclasses.asdict(cfg.log)}
    assert TrainConfig.from_dict(old) == cfg


BAD = {
    "reward.alive=nan": "reward.alive=nan is not allowed: it must be null (the robot's own value) or a finite "
                        "number in [0, 10]",
    "reward.stall=-0.5": "reward.stall=-0.5 is not allowed",
    "reward.alive=11": "reward.alive=11.0 is not allowed",   # the schema types it as a float
}
# values of the wrong type are refused by the schema while Hydra composes (on the command
# line, by mjvar.apps.preflight in one line: tests/test_config.py, tests/test_bad_input.py)
BAD_TYPES = ["reward.stall=abc", "reward.alive=true"]


@pytest.mark.parametrize("override", BAD)
def test_bad_values_are_refused_naming_the_key_and_what_is_allowed(override):
    with pytest.raises(ValueError) as e:
        make_cfg("task=humanoid", override)
    assert str(e.value).startswith(BAD[override]) and "\n" not in str(e.value)


@pytest.mark.parametrize("override", BAD_TYPES)
def test_values_of_the_wrong_type_are_refused_by_the_schema_naming_the_key(override):
    from hydra.errors import ConfigCompositionException
    with pytest.raises(ConfigCompositionException, match=override.split("=")[0]):
        make_cfg("task=humanoid", override)


@pytest.mark.parametrize("task", ["hopper", "walker2d", "halfcheetah"])
def test_keys_are_refused_for_an_ea_without_the_term_and_allowed_for_rl(task):
    with pytest.raises(ValueError, match=f"^reward.alive=1 is not allowed with task={task} reward=ea: "
                                         f"{task}'s R-EA has no alive term"):
        make_cfg(f"task={task}", "reward=ea_authors")
    assert make_cfg(f"task={task}", "reward=rl", "reward.alive=1.5", "reward.stall=0").reward.alive == 1.5


def test_the_cli_refuses_a_bad_value_in_one_line_with_exit_2_before_any_compute(tmp_path):
    res = subprocess.run([sys.executable, "-m", "mjvar.train", "task=hopper", "reward.stall=0.5",
                          f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "mjvar.train: configuration error: reward.stall=0.5 is not allowed with task=hopper reward=ea: hopper's "
        "R-EA has no stall term; allowed for reward=ea on ant and humanoid and for reward=rl on every robot"]
    assert not (tmp_path / "run" / "progress.jsonl").exists()


def test_the_gymnasium_environments_take_the_weights_as_load_does():
    gymnasium = pytest.importorskip("gymnasium")
    import mjvar.gym  # noqa: F401  (registers the ids)
    env = gymnasium.make("mjvar/Humanoid-v0", reward="ea", reward_alive=1.0, reward_stall=0.0)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert info["reward_terms"]["alive"] == 1.0 and info["reward_terms"]["stall"] == 0.0
    assert reward == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
    with pytest.raises(ValueError, match="^reward_alive=1 is not allowed with task=hopper reward=ea"):
        gymnasium.make("mjvar/Hopper-v0", reward="ea", reward_alive=1.0)
