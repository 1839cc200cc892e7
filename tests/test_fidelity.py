"""The robots are the bodies and motors PyBullet simulated for the paper (issue: fidelity).

The reference (mjvar/data/pybullet_locomotion.json) was measured through PyBullet's own
API; these tests fail when a model drifts from it: masses and torques within 1%, joint
ranges exact, and under four open-loop action protocols from PyBullet's reset the mean
episode length within max(25%, 5 steps) and the R-RL return per step within
max(25%, 0.3) of PyBullet's.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import mjvar.tasks as T
from mjvar.apps import fidelity as F
from mjvar.tasks.base import make_physics

ROBOTS = list(T.ROBOTS)
REF = F.reference()


@pytest.mark.parametrize("name", ROBOTS)
def test_masses_torques_and_ranges_are_pybullets(name):
    rows = F.compare_static(name, REF["robots"][name]["static"])
    off = [r for r in rows if not r["ok"]]
    assert not off, off
    # every link PyBullet has, we have, and the joints in PyBullet's action order
    assert len(rows) == 1 + len(REF["robots"][name]["static"]["link_masses"]) + 2 * T.get_spec(name).act_size


@pytest.mark.parametrize("name", ROBOTS)
def test_the_floor_position_averages_over_as_many_parts_as_pybullets(name):
    layout = make_physics(T.get_spec(name)).layout
    assert layout.n_parts == REF["robots"][name]["static"]["parts_in_progress_mean"]


@pytest.fixture(scope="module", params=ROBOTS)
def checked(request):
    return F.check_robot(request.param)


def test_every_protocol_is_within_the_targets(checked):
    off = {p: v["verdict"] for p, v in checked["protocols"].items()
           if not (v["verdict"]["length_ok"] and v["verdict"]["return_per_step_ok"])}
    assert not off, (checked["task"], off)
    assert checked["ok"]
    assert set(checked["protocols"]) == set(REF["robots"][checked["task"]]["protocols"])


def test_who_stands_and_who_falls_is_pybullets(checked):
    """The qualitative facts the paper's results rest on (reference README, facts 5 and 16)."""
    name, p = checked["task"], checked["protocols"]
    zero = p["zero"]["ours"]
    if name == "halfcheetah":      # collapses onto its shins: R-RL about -1 per step
        assert zero["return_rl_mean"] / zero["length_mean"] < -1.0
    elif name == "ant":            # drops onto its belly within about 20 steps
        assert zero["length_mean"] <= 25
    else:                          # walkers fall from a standing start with zero action
        assert zero["length_mean"] < 100


def test_targets_are_the_documented_ones():
    assert F.within(125.0, 100.0, F.LENGTH_TOL) and not F.within(126.0, 100.0, F.LENGTH_TOL)
    assert F.within(12.0, 7.0, F.LENGTH_TOL) and not F.within(12.5, 7.0, F.LENGTH_TOL)
    assert F.within(-1.25, -1.0, F.RETURN_TOL) and not F.within(-1.35, -1.0, F.RETURN_TOL)
    assert F.within(2.5, 2.0, F.RETURN_TOL) and not F.within(2.51, 2.0, F.RETURN_TOL)


def test_protocol_actions_are_the_reference_patterns():
    a = F.protocol_actions(REF["meta"]["protocols"]["random_uniform_seed7"], 3, 1000)
    np.testing.assert_array_equal(a, np.random.default_rng(7).uniform(-1, 1, (1000, 3)))
    s = F.protocol_actions(REF["meta"]["protocols"]["sinusoid_a0.8_p40_ph1.0"], 2, 41)
    assert s[10, 0] == pytest.approx(0.8)                     # quarter period, joint 0
    assert s[0, 1] == pytest.approx(0.8 * np.sin(1.0))        # phase step 1.0 per joint
    np.testing.assert_array_equal(F.protocol_actions({"kind": "constant", "value": 0.5}, 2, 3), 0.5)
    with pytest.raises(ValueError, match="unknown protocol kind 'ramp'"):
        F.protocol_actions({"kind": "ramp"}, 2, 3)


def _cli(*args):
    env = dict(os.environ, MUJOCO_GL="disable")
    return subprocess.run([sys.executable, "-m", "mjvar.fidelity", *args], env=env,
                          capture_output=True, text=True, timeout=300)


def test_cli_prints_ours_beside_pybullets_and_writes_json(tmp_path):
    out = tmp_path / "fidelity.json"
    proc = _cli("task=hopper", "seeds=2", f"out={out}")
    assert proc.returncode == 0, proc.stderr
    assert "Static facts" in proc.stdout and "random_uniform_seed7" in proc.stdout
    assert "within targets: 1/1 robots" in proc.stdout
    res = json.loads(out.read_text())
    assert res["hopper"]["seeds"] == [0, 1] and res["hopper"]["ok"] is True
    assert len(res["hopper"]["protocols"]["zero"]["ours"]["runs"]) == 2


@pytest.mark.parametrize("args,message", [
    (["task=dog"], "unknown robot 'dog'"),
    (["speed=3"], "unknown key 'speed'"),
    (["seeds=11"], "seeds=11 is not allowed: it must be an integer in [1, 10] (the reference has seeds 0-9)"),
    (["hopper"], "is not key=value"),
])
def test_cli_bad_arguments_exit_2_with_the_reason(args, message):
    proc = _cli(*args)
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr
