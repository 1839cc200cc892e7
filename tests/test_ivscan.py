"""`python -m mjvar.ivscan`: IV and SNR around a controller against the amplitude of one variation.

A real tiny controller (one Hopper generation, 8 hidden units) is scanned with small
populations; every promise is checked on the real evaluator."""
import itertools
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from mjvar.apps import ivscan
from mjvar.iv import impact_of_variations, snr
from mjvar.variations import VARIATIONS, NoiseConfig, amplitude, with_amplitude

REPO = pathlib.Path(__file__).resolve().parents[1]
FAST = ("repeats=2", "workers=1", "figure=false")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from test_train import make_cfg
    from mjvar.apps.train import train
    run = tmp_path_factory.mktemp("ivscan") / "run"
    train(make_cfg("es.max_steps=1000000", "log.tensorboard=false"), run, stop_after=1, run_json=[])
    return run


# -- the chance level -------------------------------------------------------------------------------
@pytest.mark.parametrize("s", [2, 3, 4, 5, 6])
def test_chance_iv_is_the_exact_mean_iv_of_two_independent_random_rankings(s):
    """Every ranking against every other one is equally likely: the mean IV over all s!
    rankings of the second evaluation is the chance level (s + 1)/(3s), exactly."""
    first = np.arange(s, dtype=float)
    ivs = [impact_of_variations(first, np.asarray(p, dtype=float)) for p in itertools.permutations(range(s))]
    assert np.mean(ivs) == pytest.approx(ivscan.chance_iv(s), abs=1e-12)
    assert ivscan.chance_iv(s) == pytest.approx((s + 1) / (3 * s), abs=0)


def test_the_json_marks_the_chance_level_of_its_population_and_its_snr(run_dir, tmp_path):
    out = tmp_path / "scan.json"
    assert ivscan.main([f"run={run_dir}", "grid=[0,0.2]", f"out={out}", *FAST, "pop_size=10"]) == 0
    r = json.loads(out.read_text())
    assert r["pop_size"] == 10 and r["chance_iv"] == 11 / 30
    assert r["chance_snr"] == snr(11 / 30) == (0.333 - 11 / 30) / 0.333


# -- what is measured ---------------------------------------------------------------------------------
def test_iv_is_zero_without_variations_and_rises_with_action_noise(run_dir, tmp_path):
    """With every variation off, the two evaluations are the same episodes: IV is exactly 0
    and SNR exactly 1. With action noise on, IV rises with its amplitude (fixed seeds, the
    same populations and episode seeds at every amplitude)."""
    out = tmp_path / "scan.json"
    assert ivscan.main([f"run={run_dir}", "grid=[0,0.05,0.3,1.0]", "others=off", "repeats=3", "pop_size=16",
                 "workers=1", f"out={out}"]) == 0
    r = json.loads(out.read_text())
    assert r["amplitudes"] == [0.0, 0.05, 0.3, 1.0] and r["variation"] == "action"
    assert r["iv"][0] == [0.0, 0.0, 0.0] and r["snr"][0] == [1.0, 1.0, 1.0]
    assert all(a < b for a, b in zip(r["iv_mean"], r["iv_mean"][1:])), r["iv_mean"]
    assert all(a > b for a, b in zip(r["snr_mean"], r["snr_mean"][1:])), r["snr_mean"]
    assert r["base_noise"]["init"] == 0.0 and r["base_noise"]["schedule"] == "fixed"
    assert np.asarray(r["iv"]).shape == (4, 3)
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_scan_evaluates_the_es_population_as_training_measures_iv(run_dir, tmp_path):
    """Each point is IV of the ES's own population (mirrored pairs θ ± σε from OpenAIES.ask
    seeded by `seed`) on two independent sets of pair-shared episode seeds."""
    from mjvar.store import checkpoint as ckpt
    from mjvar.evaluation.parallel import LocalBackend
    c = ckpt.load_controller(run_dir / "best.npz")
    pops = ivscan.populations(c, 8, 0.05, 3, 2)
    assert [p.shape for p in pops] == [(8, c.params.size)] * 2 and not np.array_equal(pops[0], pops[1])
    np.testing.assert_allclose(pops[0][0::2] + pops[0][1::2], 2 * np.broadcast_to(c.params, (4, c.params.size)),
                               rtol=0, atol=1e-12)
    s = ivscan.episode_seeds(3, 1, 8, 1)
    assert (s[:, 0::2] == s[:, 1::2]).all() and not np.array_equal(s[0], s[1])
    out = tmp_path / "scan.json"
    assert ivscan.main([f"controller={run_dir / 'best.npz'}", "grid=[0.1,0.4]", "sigma=0.05", "seed=3",
                        "pop_size=8", f"out={out}", *FAST]) == 0
    r = json.loads(out.read_text())
    noise = with_amplitude(c.noise, "action", 0.4)   # the others at the controller's own levels
    backend = LocalBackend(c.task, c.reward, noise, c.hidden, workers=1)
    try:
        res = backend.evaluate(np.concatenate([pops[1], pops[1]]), c.normalizer, s.reshape(-1, 1), noise=noise)
    finally:
        backend.close()
    assert r["iv"][1][1] == impact_of_variations(res.fitness[:8], res.fitness[8:])


def test_the_same_seed_gives_the_same_bytes_and_another_seed_other_numbers(run_dir, tmp_path):
    a, b, c, d = (tmp_path / f"{n}.json" for n in "abcd")
    common = [f"run={run_dir}", "grid=[0.01,0.3]", "repeats=2", "pop_size=8", "figure=true"]
    assert ivscan.main([*common, "workers=1", f"out={a}"]) == 0
    assert ivscan.main([*common, "workers=2", f"out={b}"]) == 0
    assert ivscan.main([*common, "workers=1", "seed=1", f"out={c}"]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert a.with_suffix(".png").read_bytes() == b.with_suffix(".png").read_bytes()
    assert json.loads(a.read_text())["iv"] != json.loads(c.read_text())["iv"]


def test_a_run_gives_its_own_sigma_population_and_episodes_and_the_default_out(run_dir):
    assert ivscan.main([f"run={run_dir}", "variation=init", "grid=[0,0.1]", "repeats=1", "workers=1",
                 "figure=false"]) == 0
    r = json.loads((run_dir / "ivscan_init.json").read_text())
    run = json.loads((run_dir / "run.json").read_text())
    assert (r["pop_size"], r["sigma"], r["episodes"]) == (run["es"]["pop_size"], run["es"]["sigma"],
                                                           run["es"]["episodes"])
    assert r["field"] == "noise.init" and r["others"] == "own"
    assert r["base_noise"]["action"] == run["noise"]["action"]       # the others at the run's own levels
    assert r["run"] == str(run_dir) and r["controller"] == str(run_dir / "best.npz")


def test_every_registered_variation_has_a_default_grid_its_noise_allows():
    base = NoiseConfig()
    for name, kind in VARIATIONS.items():
        assert kind.name == name and len(kind.grid) >= 2
        for a in kind.grid:
            assert amplitude(with_amplitude(base, name, a), name) == a


def test_a_body_kind_scans_like_the_others_and_its_grid_follows_body_dist(run_dir, tmp_path):
    """Friction off: IV exactly 0 (the same episodes twice); on, the ranking moves. The
    default grid of a body kind holds only the amplitudes its body_dist allows."""
    out = tmp_path / "friction.json"
    assert ivscan.main([f"run={run_dir}", "variation=friction", "grid=[0,0.9]", "others=off", "repeats=2",
                        "pop_size=16", "workers=1", "figure=false", f"out={out}"]) == 0
    r = json.loads(out.read_text())
    assert r["variation"] == "friction" and r["iv"][0] == [0.0, 0.0] and min(r["iv"][1]) > 0
    kind = VARIATIONS["length"]
    assert max(kind.default_grid("gaussian")) < 1 / 3 < max(kind.default_grid("uniform")) < 1


# -- bad input ------------------------------------------------------------------------------------------
BAD = [
    ([], "give exactly one of run=DIR"),
    (["run=RUN", "controller=RUN/best.npz"], "give exactly one of run=DIR"),
    (["run=/nonexistent/run"], "run directory /nonexistent/run does not exist"),
    (["controller=/nonexistent/c.npz"], "controller file /nonexistent/c.npz does not exist"),
    (["controller=GARBAGE"], "garbage.npz is damaged or truncated"),
    (["run=RUN", "variation=wind"], "variation='wind' is not allowed: it must be one of init, action"),
    (["run=RUN", "grid=[-0.1,0.2]"], "grid=[-0.1,0.2] holds -0.1: amplitudes of action must be numbers in [0, inf]"),
    (["run=RUN", "variation=init", "grid=[0,4]"], "grid=[0,4] holds 4: amplitudes of init must be numbers in [0, 3.14159]"),
    (["run=RUN", "variation=mass", "grid=[0,1]"], "grid=[0,1] holds 1: amplitudes of mass must be numbers in [0, 1) "
                                                  "(every factor 1 + a*u stays > 0 with body_dist=uniform)"),
    (["run=RUN", "grid=[0.2]"], "grid=[0.2] is not allowed: it must hold at least 2 distinct amplitudes"),
    (["run=RUN", "grid=[0.2,0.2]"], "at least 2 distinct amplitudes"),
    (["run=RUN", "pop_size=5"], "pop_size=5 is not allowed: it must be an integer >= 2, even or null (mirrored pairs)"),
    (["run=RUN", "sigma=0"], "sigma=0.0 is not allowed: it must be a finite number > 0"),
    (["run=RUN", "repeats=0"], "repeats=0 is not allowed: it must be an integer >= 1"),
    (["run=RUN", "others=some"], "others='some' is not allowed: it must be one of own, off"),
    (["run=RUN", "out=scan.txt"], "out=scan.txt is not allowed: it must end in .json"),
    (["run=RUN", "out=/proc/x/scan.json"], "cannot write"),
]


@pytest.mark.parametrize("argv,message", BAD)
def test_bad_input_is_one_line_with_exit_status_2_before_any_episode(run_dir, tmp_path, capsys, argv, message):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a controller")
    argv = [a.replace("RUN", str(run_dir)).replace("GARBAGE", str(garbage)) for a in argv]
    before = sorted(p.name for p in run_dir.iterdir())
    assert ivscan.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjvar.ivscan: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert sorted(p.name for p in run_dir.iterdir()) == before     # nothing written


def test_the_command_line_refuses_in_one_line_and_help_lists_the_keys(tmp_path):
    env = dict(os.environ, MUJOCO_GL="disable")
    r = subprocess.run([sys.executable, "-m", "mjvar.ivscan", "pop_size=3"], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "pop_size=3 is not allowed" in r.stderr, r.stderr
    h = subprocess.run([sys.executable, "-m", "mjvar.ivscan", "--help"], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=300)
    assert h.returncode == 0
    for name in ("run", "controller", "variation", "grid", "repeats", "pop_size", "sigma", "episodes", "others",
                 "seed", "workers", "out", "figure"):
        assert f"\n  {name} " in h.stdout, name
