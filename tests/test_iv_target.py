"""`noise.schedule=iv_target`: the amplitude of one variation adapted each generation from the
measured SNR towards `noise.snr_target` (mjvar.variations.iv_target_update), logged, saved in
checkpoints and resumed exactly. Budgets are tiny (Hopper, populations of 6, 8 hidden units)."""
import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from mjvar.store import checkpoint as ckpt
from mjvar.store.runlog import CSV_KEYS
from mjvar.apps.train import Trainer, train
from mjvar.variations import NoiseConfig, iv_target_update
from test_train import make_cfg, read_jsonl, reproducible, run_then_kill

TARGET = ("noise.schedule=iv_target", "noise.action=0.1", "noise.snr_target=0.5", "noise.step_factor=1.5",
          "noise.amplitude_min=0.02", "noise.amplitude_max=0.5", "es.max_steps=1000000")


# -- the rule ---------------------------------------------------------------------------------------
def test_the_update_multiplies_by_the_step_factor_towards_the_target_and_clips_at_the_bounds():
    n = NoiseConfig(schedule="iv_target", action=0.1, snr_target=0.4, step_factor=2.0, amplitude_min=0.05,
                    amplitude_max=0.3)
    assert iv_target_update(n, 0.1, 0.41) == 0.2        # cleaner ranking than the target: more variation
    assert iv_target_update(n, 0.1, 0.39) == 0.05       # noisier: less
    assert iv_target_update(n, 0.1, 0.4) == 0.1         # on target: unchanged
    assert iv_target_update(n, 0.2, 0.9) == 0.3         # clipped at amplitude_max
    assert iv_target_update(n, 0.06, -0.2) == 0.05      # clipped at amplitude_min
    with pytest.raises(ValueError, match="needs a measured SNR"):
        iv_target_update(n, 0.1, float("nan"))


BAD_NOISE = [
    (dict(scheduled="wind"), "noise.scheduled='wind' is unknown; allowed: init, action"),
    (dict(snr_target=1.0), "noise.snr_target=1.0 is not allowed: it must be a number in (0, 1)"),
    (dict(snr_target=0.0), "noise.snr_target=0.0 is not allowed"),
    (dict(amplitude_min=0.0), "noise.amplitude_min=0.0 is not allowed: it must be a finite number > 0"),
    (dict(amplitude_min=0.2, amplitude_max=0.1), "noise.amplitude_max=0.1 is not allowed: it must be a number in "
                                                 "[noise.amplitude_min=0.2, inf]"),
    (dict(scheduled="init", init=0.1, amplitude_max=4.0), "noise.amplitude_max=4.0 is not allowed: it must be a "
                                                          "number in [noise.amplitude_min=0.001, 3.14159]"),
    (dict(step_factor=1.0), "noise.step_factor=1.0 is not allowed: it must be a finite number > 1"),
    # a body kind's bound is open (every factor 1 + a*u > 0) and follows body_dist
    (dict(scheduled="mass", mass=0.2), "noise.amplitude_max=1.0 is not allowed: it must be a number in "
                                       "[noise.amplitude_min=0.001, 1) (every factor 1 + a*u stays > 0"),
    (dict(scheduled="length", length=0.1, body_dist="gaussian", amplitude_max=0.4),
     "noise.amplitude_max=0.4 is not allowed: it must be a number in [noise.amplitude_min=0.001, 0.333333)"),
]


# one `noise.scheduled` for every schedule that moves an amplitude
BAD_SCHEDULED = [
    (dict(scheduled="mass"), "noise.scheduled='mass' is not allowed with noise.schedule='fixed' (the fixed "
                             "schedule moves nothing); allowed there: action"),
    (dict(scheduled="friction", schedule="inc_episode", action_max=0.3),
     "noise.scheduled='friction' is not allowed with noise.schedule='inc_episode' (a body or the posture does "
     "not change within an episode); allowed there: action"),
    (dict(scheduled="init", schedule="inc_generation", action_max=0.3),
     "noise.scheduled='init' is not allowed with noise.schedule='inc_generation' (inc_generation raises action "
     "noise or a body kind); allowed there: action, friction, mass, strength, length"),
    (dict(scheduled="mass", schedule="inc_generation", action_max=1.0),
     "noise.action_max=1.0 is not allowed as the final mass amplitude: with noise.body_dist=uniform it must be "
     "in [0, 1)"),
]


@pytest.mark.parametrize("fields,message", BAD_SCHEDULED)
def test_scheduled_names_what_its_schedule_can_move(fields, message):
    with pytest.raises(ValueError) as e:
        NoiseConfig(**fields)
    assert message in str(e.value)


def _amplitudes(n, progress=0.0, step=0):
    """Every variation's amplitude as an episode sees it at `progress` and control step `step`."""
    from mjvar.variations import BODY_KINDS, action_sigma
    return {"init": n.init, "action": float(action_sigma(n, step, progress)),
            **{k: n.body_amplitude(k, progress) for k in BODY_KINDS}}


def test_every_schedule_accepts_what_it_moves_and_moves_it_alone():
    from mjvar.variations import BODY_KINDS, VARIATIONS, amplitude, with_amplitude
    start = _amplitudes(NoiseConfig())     # init 0.1, action 0.01, the body kinds 0
    for kind in ("action",) + BODY_KINDS:  # inc_generation: from its own value to action_max at the end
        n = NoiseConfig(scheduled=kind, schedule="inc_generation", action_max=0.5)
        assert _amplitudes(n, progress=0.0) == start
        assert _amplitudes(n, progress=0.5) == {**start, kind: max(start[kind], 0.25)}
        assert _amplitudes(n, progress=1.0) == {**start, kind: 0.5}
    for kind in VARIATIONS:                # iv_target: each generation runs at its amplitude of `kind`
        n = NoiseConfig(scheduled=kind, schedule="iv_target", amplitude_max=0.5)
        assert amplitude(n, kind) == start[kind]
        moved = with_amplitude(n, kind, 0.3)
        assert _amplitudes(moved) == {**start, kind: 0.3}
    n = NoiseConfig(scheduled="action", schedule="inc_episode", action_max=0.5)   # within the episode
    assert [_amplitudes(n, step=s) for s in (0, 500, 1000)] == [start, {**start, "action": 0.255},
                                                              {**start, "action": 0.5}]


@pytest.mark.parametrize("fields,message", BAD_NOISE)
def test_bad_iv_target_keys_are_refused_naming_the_key(fields, message):
    with pytest.raises(ValueError) as e:
        NoiseConfig(**{"schedule": "iv_target", **fields})
    assert message in str(e.value)


@pytest.mark.parametrize("start", ["noise.action=0.0", "noise.action=2.0"])
def test_a_run_must_start_within_the_bounds(start):
    with pytest.raises(ValueError, match=f"noise.schedule=iv_target starts from {start}, which is outside "
                                         r"\[noise.amplitude_min, noise.amplitude_max\] = \[0.001, 1.0\]"):
        make_cfg("noise.schedule=iv_target", start)


def test_outside_training_iv_target_is_fixed_at_any_level_and_keeps_its_keys():
    """An evolved controller's noise runs at any level (evaluation, rendering use
    `with_keywords`), as the fixed schedule, and keeps its iv_target keys."""
    from mjvar.variations import action_sigma
    n = NoiseConfig(schedule="iv_target", scheduled="init", init=0.1, snr_target=0.2, step_factor=1.3)
    quiet = n.with_keywords(action_noise=0.0, init_noise=0.0)
    assert (quiet.scheduled, quiet.snr_target, quiet.step_factor) == ("init", 0.2, 1.3)
    assert (quiet.action, quiet.init) == (0.0, 0.0)
    assert (action_sigma(n, np.arange(5), progress=0.7) == 0.01).all()


def test_iv_target_without_iv_is_refused_on_the_command_line_in_one_line(tmp_path):
    with pytest.raises(ValueError, match="noise.schedule=iv_target is not allowed with iv.enabled=false"):
        make_cfg("noise.schedule=iv_target", "iv.enabled=false")
    r = subprocess.run([sys.executable, "-m", "mjvar.train", "noise.schedule=iv_target", "iv.enabled=false",
                        f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=dict(os.environ, MUJOCO_GL="disable"),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("mjvar.train: configuration error: noise.schedule=iv_target is not allowed with "
                               "iv.enabled=false")
    assert not (tmp_path / "run").exists()


# -- in training ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def target_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("iv_target") / "run"
    out = train(make_cfg(*TARGET), run, stop_after=6)
    return run, out


def test_each_generation_runs_at_the_amplitude_the_last_snr_chose(target_run):
    run, _ = target_run
    rows = read_jsonl(run / "progress.jsonl")
    cfg = make_cfg(*TARGET)
    assert rows[0]["noise_amplitude"] == 0.1                  # the start: noise.action
    for row, nxt in zip(rows, rows[1:]):
        assert nxt["noise_amplitude"] == iv_target_update(cfg.noise, row["noise_amplitude"], row["snr"])
        assert row["action_sigma"] == pytest.approx(row["noise_amplitude"], rel=1e-12)
    assert len({r["noise_amplitude"] for r in rows}) > 1      # it moved
    state = ckpt.load_checkpoint(run / "checkpoint.pt")
    assert state["noise_amplitude"] == iv_target_update(cfg.noise, rows[-1]["noise_amplitude"], rows[-1]["snr"])


def test_the_amplitude_reaches_the_evaluator(tmp_path):
    """Generation 2 of an iv_target run evolves exactly as generation 2 of a fixed run at the
    amplitude generation 2 ran with, from the same state."""
    a = Trainer(make_cfg(*TARGET, "log.tensorboard=false"), tmp_path / "a")
    try:
        a.generation_step()
        level = a.amplitude
        assert level != 0.1
        b = Trainer(make_cfg("es.max_steps=1000000", f"noise.action={level!r}", "log.tensorboard=false"),
                    tmp_path / "b")
        try:
            b.es.load_state_dict(a.es.state_dict())
            b.normalizer.load_state_dict(a.normalizer.state_dict())
            b.rng.bit_generator.state = a.rng.bit_generator.state
            for key in ("generation", "steps", "iv_steps", "diverged", "best_posteval"):
                setattr(b, key, getattr(a, key))
            ra, rb = a.generation_step(), b.generation_step()
            np.testing.assert_array_equal(a.es.center, b.es.center)
        finally:
            b.close()
    finally:
        a.close()
    same = ("fitness_best", "fitness_mean", "fitness_worst", "posteval", "iv", "snr", "action_sigma", "steps")
    assert {k: ra[k] for k in same} == {k: rb[k] for k in same}
    assert ra["noise_amplitude"] == level


def test_scheduled_init_adapts_the_posture_noise(tmp_path):
    train(make_cfg("noise.schedule=iv_target", "noise.scheduled=init", "noise.init=0.1", "noise.step_factor=2",
                   "es.max_steps=1000000", "log.tensorboard=false"), tmp_path, stop_after=3)
    rows = read_jsonl(tmp_path / "progress.jsonl")
    assert [r["init_noise"] for r in rows] == [r["noise_amplitude"] for r in rows]
    assert rows[0]["init_noise"] == 0.1 and rows[1]["init_noise"] in (0.05, 0.2)
    assert all(r["action_sigma"] == pytest.approx(0.01, rel=1e-12) for r in rows)   # the other one as configured


def test_scheduled_body_kind_adapts_its_amplitude(tmp_path):
    """iv_target moves a body kind as it moves the action noise: each generation's mass
    amplitude is the one the last SNR chose, logged as both `mass` and `noise_amplitude`."""
    train(make_cfg("noise.schedule=iv_target", "noise.scheduled=mass", "noise.mass=0.2", "noise.step_factor=2",
                   "noise.amplitude_max=0.9", "es.max_steps=1000000", "log.tensorboard=false"),
          tmp_path, stop_after=3)
    rows = read_jsonl(tmp_path / "progress.jsonl")
    assert [r["mass"] for r in rows] == [r["noise_amplitude"] for r in rows]
    assert rows[0]["mass"] == 0.2 and rows[1]["mass"] in (0.1, 0.4) and rows[2]["mass"] != rows[1]["mass"]
    assert all(r["action_sigma"] == pytest.approx(0.01, rel=1e-12) for r in rows)
    assert all(r["friction"] == r["strength"] == r["length"] == 0.0 for r in rows)


def test_the_amplitude_is_logged_to_tensorboard_csv_and_best_npz(target_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    run, _ = target_run
    rows = read_jsonl(run / "progress.jsonl")
    acc = EventAccumulator(str(run / "tb"), size_guidance={"scalars": 0})
    acc.Reload()
    amp = acc.Scalars("variations/amplitude")
    assert [e.step for e in amp] == [r["steps"] for r in rows]
    np.testing.assert_allclose([e.value for e in amp], [r["noise_amplitude"] for r in rows], rtol=1e-6)
    with (run / "progress.csv").open() as f:
        table = list(csv.DictReader(f))
    assert list(table[0]) == CSV_KEYS + ["noise_amplitude"]
    assert [float(r["noise_amplitude"]) for r in table] == [r["noise_amplitude"] for r in rows]
    best = ckpt.load_controller(run / "best.npz")
    assert best.meta["noise_amplitude"] == rows[best.meta["generation"]]["noise_amplitude"]
    assert best.noise.schedule == "iv_target"


def test_a_run_without_iv_target_logs_no_amplitude(tmp_path):
    train(make_cfg("log.tensorboard=false"), tmp_path, stop_after=1)
    assert "noise_amplitude" not in read_jsonl(tmp_path / "progress.jsonl")[0]
    assert (tmp_path / "progress.csv").read_text().splitlines()[0] == ",".join(CSV_KEYS)
    assert "noise_amplitude" not in ckpt.load_checkpoint(tmp_path / "checkpoint.pt")
    assert "noise_amplitude" not in ckpt.load_controller(tmp_path / "best.npz").meta


def test_a_killed_and_resumed_iv_target_run_is_identical_to_an_uninterrupted_one(target_run, tmp_path):
    run, a = target_run
    cfg = make_cfg(*TARGET, "log.checkpoint_every=2")
    run_then_kill(cfg, tmp_path, generations=3)
    resumed = Trainer(cfg, tmp_path)
    assert resumed.generation == 2
    assert resumed.amplitude == read_jsonl(run / "progress.jsonl")[2]["noise_amplitude"]
    try:
        b = resumed.run(stop_after=4)
    finally:
        resumed.backend.close()
    np.testing.assert_array_equal(b["center"], a["center"])
    assert reproducible(read_jsonl(tmp_path / "progress.jsonl")) == reproducible(read_jsonl(run / "progress.jsonl"))
    assert (ckpt.load_checkpoint(tmp_path / "checkpoint.pt")["noise_amplitude"]
            == ckpt.load_checkpoint(run / "checkpoint.pt")["noise_amplitude"])
    assert ckpt.load_controller(tmp_path / "best.npz").meta == ckpt.load_controller(run / "best.npz").meta


def test_a_checkpoint_without_its_amplitude_is_refused(target_run, tmp_path):
    import shutil
    run, _ = target_run
    shutil.copytree(run, tmp_path / "run")
    state = ckpt.load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    del state["noise_amplitude"]
    ckpt.save_checkpoint(tmp_path / "run" / "checkpoint.pt", state)
    with pytest.raises(ckpt.CheckpointError, match="has no noise_amplitude"):
        Trainer(make_cfg(*TARGET), tmp_path / "run")


def test_run_json_keeps_the_iv_target_keys(tmp_path):
    from mjvar.config import TrainConfig
    cfg = make_cfg(*TARGET)
    d = json.loads(json.dumps(cfg.to_dict()))
    assert d["noise"]["snr_target"] == 0.5 and d["noise"]["scheduled"] == "action"
    assert TrainConfig.from_dict(d) == cfg
