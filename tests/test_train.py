"""The trainer: OpenAI-ES with mirrored pairs, its run log, checkpoints, resume and the CLI.

Budgets are tiny (a few thousand Hopper steps, populations of 4-6, 8 hidden units) and
every run directory lives under pytest's tmp_path.
"""
import csv
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from mjvar.store import checkpoint as ckpt
from mjvar.config import from_hydra
from mjvar.evaluation.parallel import LocalBackend
from mjvar.store.runlog import CSV_KEYS, HPARAM_METRIC, INDEX_KEYS, TAGS
from mjvar.apps.train import Trainer, _pair_seeds, train

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
BASE = ("es.pop_size=6", "task.hidden=8", "es.max_steps=3000", "log.console=false",
        "parallel.workers=1")
NOT_REPRODUCIBLE = {"wall_s", "steps_per_s"}  # timing columns


def make_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=list(BASE) + list(overrides))
    return from_hydra(cfg)


def read_jsonl(path):
    return [json.loads(line) for line in pathlib.Path(path).read_text().splitlines() if line.strip()]


def reproducible(rows):
    return [{k: v for k, v in r.items() if k not in NOT_REPRODUCIBLE} for r in rows]


def cli(*args, cwd, timeout=120):
    env = dict(os.environ, HYDRA_FULL_ERROR="1")
    return subprocess.run([sys.executable, "-m", "mjvar.train", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


# ---- mirrored pairs ----------------------------------------------------------------------------

@pytest.mark.parametrize("pop,k", [(6, 1), (40, 3)])
def test_pair_seeds_give_both_members_of_a_pair_the_same_episodes(pop, k):
    seeds = _pair_seeds(np.random.default_rng(0), pop, k)
    assert seeds.shape == (pop, k)
    np.testing.assert_array_equal(seeds[0::2], seeds[1::2])
    # ... and different pairs (and a pair's k episodes) get different ones
    assert len(np.unique(seeds[0::2])) == pop // 2 * k
    assert seeds.min() >= 0


class RecordingBackend:
    """The local backend, remembering what each evaluate() was asked."""

    def __init__(self, cfg):
        self.inner = LocalBackend(cfg.task.name, cfg.reward.name, cfg.noise, cfg.task.hidden,
                                  workers=cfg.parallel.workers)
        self.calls = []

    def evaluate(self, params, normalizer, seeds, progress=0.0, noise=None, record_obs=False):
        self.calls.append((np.array(params, copy=True), np.array(seeds, copy=True), record_obs))
        return self.inner.evaluate(params, normalizer, seeds, progress, noise, record_obs)

    def close(self):
        self.inner.close()


def test_trainer_evaluates_mirrored_pairs_theta_plus_minus_sigma_eps_on_shared_seeds(tmp_path):
    cfg = make_cfg("es.episodes=2", "es.max_steps=1000000")
    backend = RecordingBackend(cfg)
    trainer = Trainer(cfg, tmp_path / "run", backend=backend)
    sigma, pop, k = cfg.es.sigma, cfg.es.pop_size, cfg.es.episodes
    seen = set()
    try:
        for _ in range(2):
            theta = trainer.es.center
            backend.calls.clear()
            trainer.generation_step()
            # two calls: the population's evaluation, then IV's re-evaluation of the same
            # population together with the post-evaluation of the best (record = its rows)
            assert len(backend.calls) == 2
            (p1, s1, rec1), (p2, s2, rec2) = backend.calls
            assert p1.shape == (pop, theta.size) and s1.shape == (pop, k) and rec1 is False
            post_rows = -(-cfg.es.postevals // k)
            assert p2.shape == (pop + post_rows, theta.size) and s2.shape == (pop + post_rows, k)
            np.testing.assert_array_equal(p2[:pop], p1)               # IV: the same population
            np.testing.assert_array_equal(np.asarray(rec2), np.arange(pop + post_rows) >= pop)
            # rows 2i, 2i+1 are theta + sigma*eps_i and theta - sigma*eps_i
            np.testing.assert_allclose((p1[0::2] + p1[1::2]) / 2,
                                       np.broadcast_to(theta, (pop // 2, theta.size)), rtol=0, atol=1e-12)
            eps = (p1[0::2] - p1[1::2]) / (2 * sigma)
            assert abs(eps.std() - 1.0) < 0.1 and abs(eps.mean()) < 0.1  # eps ~ N(0, I)
            assert len(np.unique(eps.round(12), axis=0)) == pop // 2
            # both members of a pair meet the same variations, in every evaluation
            seeds = np.concatenate([s1, s2[:pop]], axis=1)
            assert seeds.shape == (pop, 2 * k)                        # k episodes, twice (IV)
            np.testing.assert_array_equal(seeds[0::2], seeds[1::2])
            assert len(np.unique(seeds[0::2])) == seeds[0::2].size    # IV's variations are fresh
            # post-evaluation: the generation's best, exactly postevals fresh episodes
            post = s2[pop:]
            assert (post >= 0).sum() == cfg.es.postevals and len(np.unique(post[post >= 0])) == cfg.es.postevals
            assert not np.intersect1d(post[post >= 0], seeds).size
            assert all(np.array_equal(row, p2[pop]) for row in p2[pop:])
            assert any(np.array_equal(p2[pop], row) for row in p1)
            # new seeds every generation
            assert not seen & set(seeds.ravel().tolist())
            seen |= set(seeds.ravel().tolist())
    finally:
        trainer.log.close()
        backend.close()


@pytest.mark.parametrize("mode", ["fixed", "fresh"])
def test_posteval_seeds_fixed_come_from_seed_plus_100000_plus_generation_fresh_from_the_stream(tmp_path, mode):
    seen = {}
    for run_seed in (0, 0, 1):
        cfg = make_cfg(f"es.posteval_seeds={mode}", f"es.seed={run_seed}")
        backend = RecordingBackend(cfg)
        trainer = Trainer(cfg, tmp_path / f"run_{mode}_{run_seed}_{len(seen)}", backend=backend)
        try:
            posts = []
            for _ in range(2):
                g = trainer.generation
                backend.calls.clear()
                trainer.generation_step()
                post = backend.calls[1][1][cfg.es.pop_size:]
                post = post[post >= 0]
                posts.append(post)
                if mode == "fixed":
                    expect = np.random.default_rng(run_seed + 100000 + g).integers(0, 2**31 - 1, size=cfg.es.postevals)
                    np.testing.assert_array_equal(post, expect)
            assert not np.array_equal(posts[0], posts[1])   # new ones every generation, either way
            seen.setdefault(run_seed, []).append(posts)
        finally:
            trainer.log.close()
            backend.close()
    # the same run seed gives the same post-evaluation seeds; another run seed others
    np.testing.assert_array_equal(seen[0][0][0], seen[0][1][0])
    assert not np.array_equal(seen[0][0][0], seen[1][0][0])


# ---- a two-generation run: what it writes -----------------------------------------------------------

@pytest.fixture(scope="module")
def two_gen_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("two_gen") / "run"
    cfg = make_cfg()
    out = train(cfg, run, stop_after=2)
    return cfg, run, out


def test_two_generation_run_logs_every_tag_against_steps_in_tensorboard(two_gen_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    cfg, run, out = two_gen_run
    rows = read_jsonl(run / "progress.jsonl")
    acc = EventAccumulator(str(run / "tb"), size_guidance={"scalars": 0, "tensors": 0})
    acc.Reload()
    scalars = set(acc.Tags()["scalars"])
    missing = set(TAGS.values()) - scalars
    assert not missing, f"TensorBoard lacks tags {sorted(missing)}"
    for key, tag in TAGS.items():
        events = acc.Scalars(tag)
        steps = [e.step for e in events]
        assert steps == [r["steps"] for r in rows], tag        # x-axis: environment steps
        assert all(a < b for a, b in zip(steps, steps[1:])), tag
        np.testing.assert_allclose([e.value for e in events], [r[key] for r in rows], rtol=1e-6)


def test_two_generation_run_writes_the_hparams_plugin_data(two_gen_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from tensorboard.plugins.hparams import plugin_data_pb2
    cfg, run, out = two_gen_run
    acc = EventAccumulator(str(run / "tb"))
    acc.Reload()
    content = acc.PluginTagToContent("hparams")
    assert {"_hparams_/experiment", "_hparams_/session_start_info"} <= set(content)
    exp = plugin_data_pb2.HParamsPluginData.FromString(content["_hparams_/experiment"]).experiment
    assert HPARAM_METRIC in [m.name.tag for m in exp.metric_infos]
    names = {h.name for h in exp.hparam_infos}
    assert {"task", "reward", "noise.init", "noise.action", "noise.schedule", "es.pop_size",
            "es.episodes", "task.hidden"} <= names
    start = plugin_data_pb2.HParamsPluginData.FromString(content["_hparams_/session_start_info"])
    hp = start.session_start_info.hparams
    assert hp["task"].string_value == "hopper" and hp["reward"].string_value == "ea"
    assert hp["es.pop_size"].number_value == 6 and hp["task.hidden"].number_value == 8
    assert hp["noise.init"].number_value == pytest.approx(0.1)


def test_two_generation_run_writes_jsonl_and_csv_with_the_documented_columns(two_gen_run):
    cfg, run, out = two_gen_run
    rows = read_jsonl(run / "progress.jsonl")
    assert len(rows) == 2
    assert [r["generation"] for r in rows] == [1, 2]
    for r in rows:
        assert set(r) == set(INDEX_KEYS) | set(TAGS)
    assert rows[0]["steps"] < rows[1]["steps"] == out["steps"]
    assert rows[-1]["best_posteval"] == out["best_posteval"] == max(r["posteval"] for r in rows)
    assert all(r["action_sigma"] == pytest.approx(0.01) and r["init_noise"] == pytest.approx(0.1) for r in rows)
    with open(run / "progress.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == CSV_KEYS
        csv_rows = list(reader)
    assert len(csv_rows) == 2
    for c, j in zip(csv_rows, rows):
        for key in CSV_KEYS:
            assert float(c[key]) == pytest.approx(j[key], rel=1e-12, nan_ok=True), key


def test_two_generation_run_writes_a_checkpoint_and_a_runnable_best_controller(two_gen_run):
    cfg, run, out = two_gen_run
    state = ckpt.load_checkpoint(run / "checkpoint.pt")
    assert state["generation"] == 2 and state["steps"] == out["steps"]
    np.testing.assert_array_equal(state["es"]["center"].numpy(), out["center"])

    controller = ckpt.load_controller(run / "best.npz")
    assert (controller.task, controller.reward, controller.hidden) == ("hopper", "ea", 8)
    assert controller.noise == cfg.noise
    assert controller.meta["posteval"] == out["best_posteval"]
    assert controller.normalizer.count >= 0
    env = controller.environment()
    ts = env.reset()
    total, n = 0.0, 0
    while not ts.last():
        action = controller.act(ts.observation["observations"])
        assert action.shape == (3,) and np.all(np.isfinite(action))
        ts = env.step(action)
        total += ts.reward
        n += 1
    assert 0 < n <= 1000 and np.isfinite(total)


# ---- resume ------------------------------------------------------------------------------------

def test_a_resumed_run_is_identical_to_an_uninterrupted_one(tmp_path):
    cfg = make_cfg("es.max_steps=1000000", "log.checkpoint_every=2")
    a = train(cfg, tmp_path / "A", stop_after=6)
    assert a["generation"] == 6

    # run B is killed after generation 3: its last checkpoint is generation 2's
    b_dir = tmp_path / "B"
    run_then_kill(cfg, b_dir, generations=3)
    assert ckpt.load_checkpoint(b_dir / "checkpoint.pt")["generation"] == 2
    assert len(read_jsonl(b_dir / "progress.jsonl")) == 3

    resumed = Trainer(cfg, b_dir)
    assert resumed.generation == 2
    try:
        b = resumed.run(stop_after=4)
    finally:
        resumed.backend.close()
    assert b["generation"] == 6
    np.testing.assert_array_equal(b["center"], a["center"])
    assert b["best_posteval"] == a["best_posteval"]
    assert b["steps"] == a["steps"]
    rows_a, rows_b = read_jsonl(tmp_path / "A" / "progress.jsonl"), read_jsonl(b_dir / "progress.jsonl")
    assert [r["generation"] for r in rows_b] == [1, 2, 3, 4, 5, 6]
    assert reproducible(rows_b) == reproducible(rows_a)
    best_a, best_b = ckpt.load_controller(tmp_path / "A" / "best.npz"), ckpt.load_controller(b_dir / "best.npz")
    np.testing.assert_array_equal(best_a.params, best_b.params)
    for key, value in best_a.normalizer.state_dict().items():
        np.testing.assert_array_equal(best_b.normalizer.state_dict()[key], value)


def test_measuring_iv_leaves_evolution_as_it_is(tmp_path):
    """IV's re-evaluation draws its variations from its own generator: the same run with IV
    on and off evolves identically (every ES and post-evaluation number), only the IV
    columns differ. iv.enabled=false is a pure saving."""
    on = train(make_cfg("es.max_steps=1000000", "iv.enabled=true"), tmp_path / "on", stop_after=5)
    off = train(make_cfg("es.max_steps=1000000", "iv.enabled=false"), tmp_path / "off", stop_after=5)
    np.testing.assert_array_equal(on["center"], off["center"])
    rows_on, rows_off = read_jsonl(tmp_path / "on" / "progress.jsonl"), read_jsonl(tmp_path / "off" / "progress.jsonl")
    iv_cols = {"iv", "snr", "iv_steps", "diverged"}
    strip = lambda rows: [{k: v for k, v in r.items() if k not in iv_cols} for r in reproducible(rows)]
    assert strip(rows_on) == strip(rows_off)
    assert all(np.isfinite(r["iv"]) for r in rows_on) and all(r["iv_steps"] > 0 for r in rows_on)
    assert all(r["iv"] is None or not np.isfinite(r["iv"]) for r in rows_off)
    a, b = ckpt.load_controller(tmp_path / "on" / "best.npz"), ckpt.load_controller(tmp_path / "off" / "best.npz")
    np.testing.assert_array_equal(a.params, b.params)


def test_iv_variations_are_fresh_and_depend_only_on_seed_and_generation():
    from mjvar.apps.train import iv_seeds
    cfg = make_cfg("es.seed=3")
    a, b = iv_seeds(cfg, 0), iv_seeds(cfg, 1)
    assert a.shape == (6, 1) and (a[0::2] == a[1::2]).all()        # mirrored pairs share theirs
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(a, iv_seeds(make_cfg("es.seed=3", "noise.action=0.3"), 0))
    assert not np.array_equal(a, iv_seeds(make_cfg("es.seed=4"), 0))


def run_then_kill(cfg, run_dir, generations):
    """Train as `run` does (checkpoints at the interval), then stop dead: no final
    checkpoint, as when the process is killed."""
    killed = Trainer(cfg, run_dir)
    for _ in range(generations):
        killed.generation_step()
        if killed.generation % cfg.log.checkpoint_every == 0:
            killed.save_checkpoint()
    killed.log.close()
    killed.backend.close()
    killed._lock.release()   # what the operating system does when the process dies


def test_a_resumed_run_leaves_one_tensorboard_point_per_generation(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    cfg = make_cfg("es.max_steps=1000000", "log.checkpoint_every=2")
    run_then_kill(cfg, tmp_path, generations=3)
    resumed = Trainer(cfg, tmp_path)
    try:
        resumed.run(stop_after=2)
    finally:
        resumed.backend.close()
    rows = read_jsonl(tmp_path / "progress.jsonl")
    assert [r["generation"] for r in rows] == [1, 2, 3, 4]
    acc = EventAccumulator(str(tmp_path / "tb"), size_guidance={"scalars": 0})
    acc.Reload()
    assert [e.step for e in acc.Scalars("fitness/best")] == [r["steps"] for r in rows]


def test_resume_refuses_another_configuration(tmp_path):
    cfg = make_cfg()
    train(cfg, tmp_path, stop_after=1)
    with pytest.raises(ValueError, match="another configuration"):
        Trainer(make_cfg("es.sigma=0.05"), tmp_path)


# ---- budget ------------------------------------------------------------------------------------

def test_episodes_per_evaluation_multiply_the_step_budget():
    one, two = make_cfg(), make_cfg("es.episodes=2")
    assert one.step_budget == 3000 and one.es.episodes == 1
    assert two.step_budget == 6000 and two.es.episodes == 2
    assert make_cfg("es.episodes=5", "es.max_steps=777").step_budget == 5 * 777


@pytest.mark.parametrize("episodes", [1, 2])
def test_a_run_stops_at_the_first_generation_that_spends_the_budget(tmp_path, episodes):
    cfg = make_cfg("es.pop_size=4", "es.max_steps=600", f"es.episodes={episodes}")
    out = train(cfg, tmp_path)
    rows = read_jsonl(tmp_path / "progress.jsonl")
    assert out["steps"] == rows[-1]["steps"] >= cfg.step_budget
    assert all(r["steps"] < cfg.step_budget for r in rows[:-1])
    assert ckpt.load_checkpoint(tmp_path / "checkpoint.pt")["generation"] == len(rows)


# ---- the Hydra CLI -----------------------------------------------------------------------------

def test_cli_multirun_sweeps_conditions_into_one_run_directory_each(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "task=hopper,ant", "noise.action=0.3", "es.max_steps=2000", "es.pop_size=4",
            "task.hidden=4", "log.console=false", f"hydra.sweep.dir={sweep}"]
    proc = cli(*args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = sorted(p for p in sweep.iterdir() if p.is_dir() and (p / "run.json").exists())
    assert [p.name for p in runs] == ["0_hopper_ea", "1_ant_ea"]
    for run, task in zip(runs, ["hopper", "ant"]):
        meta = json.loads((run / "run.json").read_text())
        assert meta["task"]["name"] == task and meta["noise"]["action"] == 0.3
        assert meta["es"]["pop_size"] == 4 and meta["task"]["hidden"] == 4 and meta["es"]["max_steps"] == 2000
        # (Hydra's sweeper writes booleans back as False)
        assert {o.lower() for o in meta["overrides"]} >= {
            f"task={task}", "noise.action=0.3", "es.max_steps=2000", "es.pop_size=4", "task.hidden=4",
            "log.console=false"}
        assert meta["log"]["console"] is False
        rows = read_jsonl(run / "progress.jsonl")
        assert rows and rows[-1]["steps"] >= 2000
        controller = ckpt.load_controller(run / "best.npz")
        assert controller.task == task and controller.noise.action == 0.3
        assert (run / "checkpoint.pt").is_file()
    assert not (tmp_path / "outputs").exists()


def test_cli_resume_continues_a_run_to_the_same_end_as_an_uninterrupted_one(tmp_path):
    cfg = make_cfg("es.pop_size=4", "es.max_steps=1500")
    whole = train(cfg, tmp_path / "whole")
    run = tmp_path / "run"
    train(cfg, run, stop_after=1)
    assert len(read_jsonl(run / "progress.jsonl")) == 1

    proc = cli(f"resume={run}", f"hydra.run.dir={tmp_path / 'hydra'}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "resuming" in proc.stdout
    rows = read_jsonl(run / "progress.jsonl")
    assert len(rows) > 1 and rows[-1]["steps"] >= cfg.step_budget
    assert reproducible(rows) == reproducible(read_jsonl(tmp_path / "whole" / "progress.jsonl"))
    state = ckpt.load_checkpoint(run / "checkpoint.pt")
    assert state["generation"] == len(rows) and state["steps"] == whole["steps"]
    np.testing.assert_array_equal(state["es"]["center"].numpy(), whole["center"])
    assert not (tmp_path / "outputs").exists()


def test_cli_resume_of_a_directory_without_checkpoint_is_a_configuration_error(tmp_path):
    proc = cli(f"resume={tmp_path / 'nothing'}", f"hydra.run.dir={tmp_path / 'hydra'}", cwd=tmp_path)
    assert proc.returncode == 2
    assert "configuration error" in proc.stderr and "checkpoint" in proc.stderr


def test_a_non_finite_es_centre_stops_the_run_naming_the_cause(tmp_path):
    from mjvar.apps.train import TrainingDiverged
    cfg = make_cfg("es.lr=1e300")
    with pytest.raises(TrainingDiverged, match=r"ES centre became NaN or inf at generation \d+ \(es.lr=1e\+300"):
        train(cfg, tmp_path / "run", stop_after=20)
    rows = read_jsonl(tmp_path / "run" / "progress.jsonl")
    # nothing after the break is logged as if it were a result
    assert all(np.isfinite(r["fitness_best"]) for r in rows)


# ---- a Slurm job's warning signal: a checkpoint first, then the signal's course ---------------

def test_a_signal_noted_after_a_generations_checkpoint_waits_for_the_next_checkpoint(tmp_path, monkeypatch, capsys):
    """In a Slurm job a warning signal (here USR2, submitit's time-limit signal) is handed
    on only after a checkpoint written since it arrived. One that lands after the
    generation's checkpoint decision (here: while the console line is printed) waits for
    the next generation's checkpoint; it was once handed on at once, with "checkpoint
    written" said of a checkpoint that did not exist (a Slurm cancel then lost the run)."""
    import signal
    from mjvar.apps import train as T
    monkeypatch.setenv("SLURM_JOB_ID", "1")
    monkeypatch.delenv("SUBMITIT_PREEMPT_SIGNAL", raising=False)
    events = []
    save = T.Trainer.save_checkpoint
    monkeypatch.setattr(T.Trainer, "save_checkpoint", lambda self: (events.append(("checkpoint", self.generation)),
                                                                    save(self)))
    show = T._ProgressBar.show

    def show_then_signal(self, row):
        show(self, row)
        if row["generation"] == 2:
            os.kill(os.getpid(), signal.SIGUSR2)
    monkeypatch.setattr(T._ProgressBar, "show", show_then_signal)
    previous = signal.signal(signal.SIGUSR2, lambda s, f: events.append(("handed on", None)))
    try:
        train(make_cfg("log.console=true", "log.checkpoint_every=1000", "es.max_steps=6000"), tmp_path / "run")
    finally:
        signal.signal(signal.SIGUSR2, previous)
    last = ckpt.load_checkpoint(tmp_path / "run" / "checkpoint.pt")["generation"]
    assert last > 3
    assert events == [("checkpoint", 3), ("handed on", None), ("checkpoint", last)]
    assert capsys.readouterr().out.count("mjvar.train: SIGUSR2 received: checkpoint written") == 1
