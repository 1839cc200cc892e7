"""A robot of your own (mjvar.tasks.user): an MJCF and a task file beside it, no edit of
mjvar. The example (examples/quadruped) trains, evaluates and renders from the command
line; in Python it is the same task as the kernel's; an MJCF that does not fit is refused
in one line before any compute; a task file is data and reads no model from elsewhere."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import mjvar.tasks as T
from mjvar.evaluation.evaluator import PopulationEvaluator
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.tasks import registry, user
from mjvar.variations import NoiseConfig

REPO = pathlib.Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "quadruped"
TASK_FILE = EXAMPLE / "task" / "quadruped.yaml"


def _robot_dir(tmp_path, name="mine", xml=(), yaml=()):
    """A copy of the example as task `name` in tmp_path/conf, with (old, new) edits of its
    MJCF and its task file."""
    folder = tmp_path / "conf" / "task"
    folder.mkdir(parents=True)
    text = (EXAMPLE / "task" / "quadruped.xml").read_text()
    for old, new in xml:
        assert old in text, old
        text = text.replace(old, new)
    (folder / f"{name}.xml").write_text(text)
    spec = TASK_FILE.read_text().replace("name: quadruped", f"name: {name}").replace(
        "mjcf: quadruped.xml", f"mjcf: {name}.xml")
    for old, new in yaml:
        assert old in spec, old
        spec = spec.replace(old, new)
    (folder / f"{name}.yaml").write_text(spec)
    return folder / f"{name}.yaml"


def test_the_example_is_a_task_of_the_kernels_family():
    env = T.load(str(TASK_FILE))
    spec = env.task.spec
    assert (spec.name, spec.obs_size, spec.act_size) == ("quadruped", 36, 12)
    assert registry.get("quadruped") is spec and "quadruped" not in T.ROBOTS
    assert T.get_spec(spec) is spec and T.get_spec(TASK_FILE) is spec   # a spec, a path: the same robot
    assert pathlib.Path(spec.xml) == (EXAMPLE / "task" / "quadruped.xml").resolve()
    ts = env.reset()
    assert ts.observation["observations"].shape == (36,)


@pytest.mark.parametrize("noise", [dict(init=0.1, action=0.05), dict(friction=0.2), dict(mass=0.2),
                                   dict(strength=0.2), dict(length=0.2)], ids=lambda d: ",".join(d))
def test_its_episodes_in_the_evaluator_equal_the_dm_control_task_under_every_variation(noise):
    """The evaluator runs the user's robot in the compiled kernel, the dm_control task steps
    it in Python: for the same controller, seed and variations, the same return and length."""
    spec = T.get_spec(TASK_FILE)
    noise = NoiseConfig(**{"init": 0.0, "action": 0.0, **noise})
    policy = MLPPolicy(spec.obs_size, spec.act_size, 8)
    params = policy.init_params(np.random.default_rng(1))[None] * 3.0
    seeds = np.array([[12345]])
    ev = PopulationEvaluator(spec, "ea", noise, policy, workers=1)
    res = ev.evaluate(params, Normalizer(spec.obs_size), seeds)
    ev.close()
    env = T.load(spec, reward="ea", noise=noise)
    env.task.next_episode_seed = 12345
    ts, ret, n = env.reset(), 0.0, 0
    while not ts.last():
        obs = ts.observation["observations"][None]
        ts = env.step(policy.act(policy.unflatten(params[0]), Normalizer(spec.obs_size)(obs))[0])
        ret, n = ret + ts.reward, n + 1
    assert (res.returns[0, 0], res.lengths[0, 0]) == (ret, n)
    assert n < 1000 or noise.body   # the random controller falls (or the test saw no episode's end)


MISFITS = {
    "no actuators": (dict(xml=[("<actuator>", "<actuator>\n<!--"), ("</actuator>", "--></actuator>")],
                          yaml=[("obs_size: 36", "# obs_size: 36"), ("act_size: 12", "# act_size: 12")]),
                     "the model has no actuators; allowed: motors on hinge joints"),
    "a slide joint": (dict(xml=[('<joint name="fl_knee" axis="0 1 0"', '<joint name="fl_knee" type="slide" axis="0 0 1"')]),
                      "actuator 'fl_knee' drives joint 'fl_knee', a slide joint; allowed: hinge joints only"),
    "an unlimited hinge": (dict(xml=[('<joint name="fl_knee" axis="0 1 0" range="-110 10"/>',
                                      '<joint name="fl_knee" axis="0 1 0" limited="false"/>')]),
                           "joint 'fl_knee' has no range; allowed: limited hinge joints"),
    "a missing part": (dict(yaml=[("contact_parts: [fl_foot, fr_foot, bl_foot, br_foot]",
                                   "contact_parts: [fl_foot, fr_foot, bl_foot, tail]"), ("obs_size: 36", "obs_size: 36")]),
                       "robot.contact_parts names 'tail', which the model has no body of; its bodies: torso,"),
    "a part without its sensor": (dict(xml=[('<contact name="contact_br_foot"', '<contact name="contact_br_foot_x"')]),
                                  "the model has no sensor 'contact_br_foot'; add <contact name=\"contact_br_foot\""),
    "an observation size that disagrees": (dict(yaml=[("obs_size: 36", "obs_size: 30")]),
                                           "robot.obs_size=30, but the model's observation has 8 + 2 x 12 joints + "
                                           "4 contacts = 36 values; allowed: 36"),
    "too many contacts": (dict(yaml=[("contact_parts: [fl_foot, fr_foot, bl_foot, br_foot]",
                                      "contact_parts: [fl_foot, fr_foot, bl_foot, br_foot, fl_shin, fr_shin, bl_shin, "
                                      "br_shin, torso]"), ("obs_size: 36", "# obs_size: 36")]),
                          "robot.contact_parts has 9 parts; the kernel handles at most 8"),
    "a torso welded to the world": (dict(xml=[('<freejoint name="root"/>', ""), ('qpos="0 0 0.53 1 0 0 0 ', 'qpos="')]),
                                    "the body 'torso' is not free to move"),
    "another timestep": (dict(xml=[('timestep="0.004125"', 'timestep="0.002"')]),
                         "the model's timestep is 0.002 s; allowed: 0.004125"),
    "no home keyframe": (dict(xml=[('<key name="home"', '<key name="start"')]), "the model has no keyframe 'home'"),
    "an unknown key": (dict(yaml=[("  pitch_limit: null", "  _target_: os.system\n  pitch_limit: null")]),
                       "unknown key robot._target_; allowed: robot.mjcf, robot.contact_parts"),
    "a model outside the config folder": (dict(yaml=[("mjcf: mine.xml", "mjcf: ../../../x.xml")]),
                                          "outside the config folder"),
    "an absolute model path": (dict(yaml=[("mjcf: mine.xml", "mjcf: /etc/x.xml")]),
                               "robot.mjcf='/etc/x.xml' is not allowed: give a path relative to this file"),
}


@pytest.mark.parametrize("case", list(MISFITS))
def test_a_misfit_robot_is_refused_in_one_line_naming_what_is_missing_and_allowed(tmp_path, case):
    edits, fragment = MISFITS[case]
    path = _robot_dir(tmp_path, **edits)
    with pytest.raises(ValueError) as e:
        T.load(str(path))
    assert fragment in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_more_joints_than_the_kernel_handles_are_refused(tmp_path):
    from mjvar.kernel import native
    most = native.limits()["MAXJ"]
    legs = "".join(f'<body name="l{i}" pos="0 0 0"><joint name="j{i}" axis="0 1 0" range="-10 10"/>'
                   f'<geom type="sphere" size="0.01"/></body>' for i in range(most - 11))
    motors = "".join(f'<motor joint="j{i}"/>' for i in range(most - 11))
    path = _robot_dir(tmp_path, xml=[('<site name="part_0" class="part" pos="0 0 0"/>',
                                      '<site name="part_0" class="part" pos="0 0 0"/>' + legs),
                                     ("</actuator>", motors + "</actuator>"),
                                     ('0 0 0 0 0 0 0 0 0 0 0 0"/>', "0 " * (most - 11) + '0 0 0 0 0 0 0 0 0 0 0 0"/>')],
                      yaml=[("obs_size: 36", "# obs_size: 36"), ("act_size: 12", "# act_size: 12")])
    with pytest.raises(ValueError, match=rf"the model has {most + 1} actuated joints; the kernel handles at most {most}$"):
        T.load(str(path))


def _cli(args, cwd, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(REPO), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


def test_a_misfit_robot_on_the_command_line_is_one_line_and_nothing_written(tmp_path):
    _robot_dir(tmp_path, yaml=[("obs_size: 36", "obs_size: 30")])
    res = _cli(["-m", "mjvar.train", "--config-dir", str(tmp_path / "conf"), "task=mine", f"hydra.run.dir={tmp_path}/run"],
               tmp_path)
    err = [line for line in res.stderr.splitlines() if "GLFW" not in line and "warnings.warn" not in line]
    assert res.returncode != 0 and len(err) == 1, res.stderr
    assert "robot.obs_size=30" in err[0] and "allowed: 36" in err[0], err
    assert not (tmp_path / "run").exists()


def test_the_example_trains_evaluates_and_renders_from_another_folder_and_its_files_name_it(tmp_path):
    """From a folder outside the checkout, as the example's README says; then evaluate and
    ivscan in fresh processes, which know the robot only from the run's files."""
    run = tmp_path / "run"
    res = _cli(["-m", "mjvar.train", "--config-dir", str(EXAMPLE), "task=quadruped", "es.pop_size=4",
                "task.hidden=4", "es.max_steps=2000", "parallel.workers=1", "log.tensorboard=false",
                f"hydra.run.dir={run}"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    saved = json.loads((run / "run.json").read_text())
    assert saved["task"]["robot"]["mjcf"] == str((EXAMPLE / "task" / "quadruped.xml").resolve())
    res = _cli(["-c", "from mjvar.store.checkpoint import load_controller as l; "
                      f"c = l({str(run / 'best.npz')!r}); print(c.task, c.policy.obs_size)"], tmp_path)
    assert res.stdout.split() == ["quadruped", "36"], res.stderr[-2000:]   # the controller file alone names it
    res = _cli(["-m", "mjvar.evaluate", f"run={run}", "episodes=2"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert json.loads((run / "evaluation.json").read_text())["task"] == "quadruped"
    res = _cli(["-m", "mjvar.ivscan", f"controller={run / 'best.npz'}", "grid=[0,0.1]", "repeats=1", "pop_size=4",
                "variation=length"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]


def test_the_gymnasium_adapter_takes_a_task_file():
    from mjvar.gym import LocomotionEnv
    env = LocomotionEnv(robot=str(TASK_FILE), init_noise=0.1, mass=0.2)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (36,) and env.action_space.shape == (12,) and env.robot_spec is T.get_spec(TASK_FILE)
    obs, reward, terminated, truncated, _ = env.step(np.zeros(12, dtype=np.float32))
    again = LocomotionEnv(robot=str(TASK_FILE), init_noise=0.1, mass=0.2)
    assert np.array_equal(again.reset(seed=3)[0], env.reset(seed=3)[0])   # the same seed, the same start
    env.close()
    again.close()


def test_the_gymnasium_entry_point_runs_a_controller_of_the_robot(tmp_path):
    """make_env(controller=...) of a task file: the controller's robot is the file's."""
    from mjvar.gym import make_env
    from mjvar.store.checkpoint import Controller, save_controller, load_controller
    spec = T.get_spec(TASK_FILE)
    policy = MLPPolicy(spec.obs_size, spec.act_size, 4)
    save_controller(tmp_path / "best.npz", Controller(task="quadruped", reward="ea", hidden=4,
                                                      params=policy.init_params(np.random.default_rng(0)),
                                                      normalizer=Normalizer(spec.obs_size), noise=NoiseConfig()))
    c = load_controller(tmp_path / "best.npz")
    env = make_env(controller=c, robot=str(TASK_FILE))
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.controller.act(obs).shape == (12,)
    env.close()
    with pytest.raises(ValueError, match="is a quadruped controller and this environment is hopper"):
        make_env(controller=c, robot="hopper")


def test_a_user_robot_cannot_take_a_built_in_name(tmp_path):
    path = _robot_dir(tmp_path, name="hopper")
    with pytest.raises(ValueError, match="'hopper' is a name of mjvar's own; give your robot another name"):
        user.load_task_file(path)


def test_a_task_files_name_is_its_own(tmp_path):
    path = _robot_dir(tmp_path, yaml=[("name: mine", "name: other")])
    with pytest.raises(ValueError, match=r"name='other'; allowed: 'mine', the file's own name"):
        T.load(str(path))


def test_an_edited_task_file_is_read_anew(tmp_path):
    path = _robot_dir(tmp_path, name="edited")
    assert T.get_spec(path).upright_z == 0.25
    path.write_text(path.read_text().replace("upright_z: 0.25", "upright_z: 0.3"))
    assert T.get_spec(path).upright_z == 0.3 and registry.get("edited").upright_z == 0.3


def test_the_example_readme_commands_are_the_ones_tested():
    text = (EXAMPLE / "README.md").read_text()
    assert "python -m mjvar.train --config-dir examples/quadruped task=quadruped" in text
