"""A robot of your own: its MJCF and a YAML file beside it, no edit of mjvar.

A robot of the locomotion family the kernel computes (a torso free to move, actuated
hinge joints, floor-contact parts, an upright test) is a task file `DIR/task/NAME.yaml`::

    name: NAME                 # the file's own name
    hidden: 32                 # the controller's hidden units
    pop_size: 40               # es.pop_size's default (even)
    max_steps: 5000000         # es.max_steps's default
    small_steps: 500000        # scale=small's budget
    robot:
      mjcf: NAME.xml           # relative to this YAML, inside DIR
      contact_parts: [foot_1, foot_2]   # bodies whose floor contact is observed
      upright_z: 0.2           # torso z must exceed this (null: no height test)
      pitch_limit: null        # |pitch| must stay below this (null: no test)
      bad_contacts: []         # of contact_parts: must not touch the floor
      obs_z0: null             # fixed z0 of the height observation (null: z at reset)
      obs_size: 32             # optional: checked against the model (8 + 2 x joints + contacts)
      act_size: 12             # optional: checked against the model's actuators
      rewards: {ea_kind: ant, ea_alive: 0.01, ea_stall: 0.01}   # optional, see REWARD_DEFAULTS

The model must have what the kernel reads (`check_fit` refuses, in one line naming what
is missing and what is allowed, anything else): a body `torso` that is not welded to the
world, sensors `torso_pos` (framepos) and `torso_linvel` (framelinvel) of it and
`contact_<part>` (a contact sensor of each contact part with the floor), `part_*` sites
(the parts whose mean is the robot's floor position), a keyframe `home`, a time step of
CONTROL_DT / N_SUBSTEPS, and actuators on limited hinge joints, no more joints, contacts
or part sites than the kernel's limits (`mjvar.kernel.native.limits()`).

A task file is data: its keys are the short list above (nothing is instantiated, no
`_target_`), and its MJCF is read from a path inside the task file's config folder.
"""
from __future__ import annotations

import math
import pathlib
from typing import Any, Mapping, Optional

import mujoco

from mjvar.rewards import RewardParams
from mjvar.tasks import registry
from mjvar.tasks.robots import CONTROL_DT, N_SUBSTEPS, PART_SITE_PREFIX, RobotSpec, part_sites

TASK_KEYS = ("name", "hidden", "pop_size", "max_steps", "small_steps", "robot")
ROBOT_KEYS = ("mjcf", "contact_parts", "upright_z", "pitch_limit", "bad_contacts", "obs_z0", "obs_size",
              "act_size", "rewards")
# a user robot's reward constants when its file leaves them out: the built-in robots' R-RL
# weights, R-EA's `progress` formula (Hopper's and Walker2d's), no R-EA alive bonus or stall
REWARD_DEFAULTS = dict(alive_bonus=1.0, electricity_cost=2.0, stall_cost=0.1, rl_ends_early=True,
                       ea_kind="progress", ea_alive=None, ea_stall=None)
EA_KINDS = ("progress", "halfcheetah", "ant", "humanoid")


def _fail(where: str, msg: str):
    raise ValueError(f"{where}: {msg}")


def _number(where, key, v, optional=True):
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(where, f"robot.{key}={v!r} is not allowed: it must be a finite number{' or null' * optional}")
    return float(v)


def _names(where, key, v):
    if v is None:
        return ()
    if isinstance(v, str) or not all(isinstance(x, str) and x for x in v):
        _fail(where, f"robot.{key}={v!r} is not allowed: it must be a list of body names")
    return tuple(v)


def _count(where, key, v):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        _fail(where, f"robot.{key}={v!r} is not allowed: it must be an integer >= 1 (or left out)")
    return v


def mjcf_path(mjcf, task_file: pathlib.Path, config_dir: pathlib.Path) -> pathlib.Path:
    """The MJCF a task file names: `mjcf` relative to the file's folder, which must stay
    inside `config_dir` (a config folder reads no model from elsewhere)."""
    where = str(task_file)
    if not isinstance(mjcf, str) or not mjcf:
        _fail(where, f"robot.mjcf={mjcf!r} is not allowed: it must be the model's file name, relative to this file")
    if pathlib.PurePath(mjcf).is_absolute() or mjcf.startswith("~"):
        _fail(where, f"robot.mjcf={mjcf!r} is not allowed: give a path relative to this file, inside {config_dir}")
    path = (task_file.parent / mjcf).resolve()
    root = config_dir.resolve()
    if root not in path.parents:
        _fail(where, f"robot.mjcf={mjcf!r} leads to {path}, outside the config folder {root}; allowed: a model "
                     "file inside it")
    if path.suffix.lower() != ".xml":
        _fail(where, f"robot.mjcf={mjcf!r} is not allowed: it must be an MJCF file (.xml)")
    if not path.is_file():
        _fail(where, f"robot.mjcf={mjcf!r}: there is no file {path}")
    return path


def spec_of(name: str, robot: Mapping[str, Any], where: Optional[str] = None) -> RobotSpec:
    """The RobotSpec of a user robot's definition (a task file's `robot` block with
    `mjcf` an absolute path), its model checked to fit the kernel (`check_fit`)."""
    if where is None:   # the model's file names the robot best (a config error adds task=NAME)
        where = str(robot.get("mjcf")) if isinstance(robot, Mapping) and robot.get("mjcf") else f"task={name}"
    if not isinstance(robot, Mapping):
        _fail(where, f"robot={robot!r} is not allowed: it is a group of keys ({', '.join(ROBOT_KEYS)})")
    unknown = sorted(set(robot) - set(ROBOT_KEYS))
    if unknown:
        _fail(where, f"unknown key robot.{unknown[0]}; allowed: {', '.join('robot.' + k for k in ROBOT_KEYS)}")
    if "mjcf" not in robot or "contact_parts" not in robot:
        _fail(where, f"robot.{'mjcf' if 'mjcf' not in robot else 'contact_parts'} is missing; a robot names its "
                     "model (robot.mjcf) and its floor-contact parts (robot.contact_parts)")
    mjcf = robot["mjcf"]
    if not isinstance(mjcf, str) or not pathlib.Path(mjcf).is_absolute():
        _fail(where, f"robot.mjcf={mjcf!r} is not resolved: load the robot from its task file "
                     "(mjvar.tasks.load('DIR/task/NAME.yaml') or --config-dir DIR task=NAME)")
    rewards = robot.get("rewards") or {}
    if not isinstance(rewards, Mapping) or set(rewards) - set(REWARD_DEFAULTS):
        bad = sorted(set(rewards) - set(REWARD_DEFAULTS)) if isinstance(rewards, Mapping) else [rewards]
        _fail(where, f"robot.rewards has {bad[0]!r}; allowed keys: {', '.join(REWARD_DEFAULTS)}")
    params = {**REWARD_DEFAULTS, **rewards}
    if params["ea_kind"] not in EA_KINDS:
        _fail(where, f"robot.rewards.ea_kind={params['ea_kind']!r} is unknown; allowed: {', '.join(EA_KINDS)}")
    if not isinstance(params["rl_ends_early"], bool):
        _fail(where, f"robot.rewards.rl_ends_early={params['rl_ends_early']!r} is not allowed: true or false")
    for k in ("alive_bonus", "electricity_cost", "stall_cost", "ea_alive", "ea_stall"):
        params[k] = _number(where, f"rewards.{k}", params[k], optional=k.startswith("ea_"))
    contact = _names(where, "contact_parts", robot["contact_parts"])
    bad = _names(where, "bad_contacts", robot.get("bad_contacts"))
    if set(bad) - set(contact):
        _fail(where, f"robot.bad_contacts names {sorted(set(bad) - set(contact))[0]!r}, which is not one of "
                     f"robot.contact_parts ({', '.join(contact) or 'none'}); allowed: a subset of them")
    model = _compile(where, pathlib.Path(mjcf))
    obs = 8 + 2 * model.nu + len(contact)
    spec = RobotSpec(name=name, xml=str(mjcf), obs_size=obs, act_size=model.nu, contact_parts=contact,
                     upright_z=_number(where, "upright_z", robot.get("upright_z")),
                     pitch_limit=_number(where, "pitch_limit", robot.get("pitch_limit")),
                     bad_contacts=bad, rewards=RewardParams(**params),
                     obs_z0=_number(where, "obs_z0", robot.get("obs_z0")))
    check_fit(spec, model, where, obs_size=_count(where, "obs_size", robot.get("obs_size")),
              act_size=_count(where, "act_size", robot.get("act_size")))
    return spec


def _compile(where: str, path: pathlib.Path) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as e:   # MuJoCo's own parse or compile error
        _fail(where, f"MuJoCo cannot compile {path}: {' '.join(str(e).split())}")


def _name(model, kind, i) -> str:
    return mujoco.mj_id2name(model, kind, int(i)) or f"#{int(i)}"


def check_fit(spec: RobotSpec, model: mujoco.MjModel, where: Optional[str] = None, *,
              obs_size: Optional[int] = None, act_size: Optional[int] = None) -> None:
    """ValueError (one line: what is missing, what is allowed) unless `model` is of the
    locomotion family the kernel computes, with the parts `spec` names."""
    from mjvar.kernel import native
    where = where or spec.xml
    obj, jt = mujoco.mjtObj, mujoco.mjtJoint
    if model.nu == 0:
        _fail(where, "the model has no actuators; allowed: motors on hinge joints (<motor joint=.../>), "
                     "at least one")
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            _fail(where, f"actuator {_name(model, obj.mjOBJ_ACTUATOR, a)!r} does not drive a joint; allowed: "
                         "actuators on hinge joints only")
        j = model.actuator_trnid[a, 0]
        if model.jnt_type[j] != jt.mjJNT_HINGE:
            kind = {int(jt.mjJNT_FREE): "free", int(jt.mjJNT_BALL): "ball", int(jt.mjJNT_SLIDE): "slide"}[int(model.jnt_type[j])]
            _fail(where, f"actuator {_name(model, obj.mjOBJ_ACTUATOR, a)!r} drives joint "
                         f"{_name(model, obj.mjOBJ_JOINT, j)!r}, a {kind} joint; allowed: hinge joints only")
        if not model.jnt_limited[j] or not model.jnt_range[j, 1] > model.jnt_range[j, 0]:
            _fail(where, f"joint {_name(model, obj.mjOBJ_JOINT, j)!r} has no range; allowed: limited hinge "
                         "joints (range=\"lo hi\"): the observation normalises each angle between its limits")
    lim = native.limits()
    if model.nu > lim["MAXJ"]:
        _fail(where, f"the model has {model.nu} actuated joints; the kernel handles at most {lim['MAXJ']}")
    if len(spec.contact_parts) > lim["MAXC"]:
        _fail(where, f"robot.contact_parts has {len(spec.contact_parts)} parts; the kernel handles at most "
                     f"{lim['MAXC']}")
    torso = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "torso")
    if torso < 0:
        _fail(where, "the model has no body 'torso'; allowed: a model whose root body is named torso")
    if model.body_jntnum[torso] == 0 or model.body_parentid[torso] != 0:
        _fail(where, "the body 'torso' is not free to move; allowed: a child of the world on a free joint "
                     "(<freejoint/>) or on unactuated slide/hinge root joints")
    bodies = [_name(model, obj.mjOBJ_BODY, b) for b in range(1, model.nbody)]
    for part in spec.contact_parts:
        if mujoco.mj_name2id(model, obj.mjOBJ_BODY, part) < 0:
            _fail(where, f"robot.contact_parts names {part!r}, which the model has no body of; its bodies: "
                         f"{', '.join(bodies)}")
    for sensor, what in [("torso_pos", "<framepos name=\"torso_pos\" objtype=\"xbody\" objname=\"torso\"/>"),
                         ("torso_linvel", "<framelinvel name=\"torso_linvel\" objtype=\"xbody\" objname=\"torso\"/>")] + \
            [(f"contact_{p}", f"<contact name=\"contact_{p}\" body1=\"{p}\" geom2=\"floor\" data=\"found\" "
                              "num=\"1\" reduce=\"mindist\"/>") for p in spec.contact_parts]:
        if mujoco.mj_name2id(model, obj.mjOBJ_SENSOR, sensor) < 0:
            _fail(where, f"the model has no sensor {sensor!r}; add {what}")
    sites = part_sites(model)
    if not len(sites):
        _fail(where, f"the model has no {PART_SITE_PREFIX}* sites; allowed: one or more (at each link's centre "
                     "of mass and joint: their mean is the robot's floor position)")
    if len(sites) > lim["MAXP"]:
        _fail(where, f"the model has {len(sites)} {PART_SITE_PREFIX}* sites; the kernel handles at most {lim['MAXP']}")
    if mujoco.mj_name2id(model, obj.mjOBJ_KEY, "home") < 0:
        _fail(where, "the model has no keyframe 'home'; add <keyframe><key name=\"home\" qpos=\"...\"/></keyframe> "
                     "(each episode starts there)")
    if not math.isclose(N_SUBSTEPS * model.opt.timestep, CONTROL_DT, rel_tol=1e-12):
        _fail(where, f"the model's timestep is {model.opt.timestep:g} s; allowed: {CONTROL_DT / N_SUBSTEPS:g} "
                     f"(<option timestep=\"{CONTROL_DT / N_SUBSTEPS:g}\"/>: {N_SUBSTEPS} substeps per control step "
                     f"of {CONTROL_DT:g} s)")
    obs = 8 + 2 * model.nu + len(spec.contact_parts)
    if obs_size is not None and obs_size != obs:
        _fail(where, f"robot.obs_size={obs_size}, but the model's observation has 8 + 2 x {model.nu} joints + "
                     f"{len(spec.contact_parts)} contacts = {obs} values; allowed: {obs} (or leave it out)")
    if act_size is not None and act_size != model.nu:
        _fail(where, f"robot.act_size={act_size}, but the model has {model.nu} actuators; allowed: {model.nu} "
                     "(or leave it out)")


# -- task files ------------------------------------------------------------------------------------
def read_task_file(path, config_dir=None) -> dict:
    """A task file `DIR/task/NAME.yaml` as the `task` section of a config, its MJCF path
    made absolute (`config_dir`: DIR, default the file's grandparent folder)."""
    import yaml
    path = pathlib.Path(path).expanduser().resolve()
    if not path.is_file():
        raise ValueError(f"task file {path} does not exist; a robot of your own is DIR/task/NAME.yaml beside its MJCF")
    config_dir = pathlib.Path(config_dir) if config_dir is not None else path.parent.parent
    try:
        node = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise ValueError(f"{path} is not YAML: {' '.join(str(e).split())[:200]}") from None
    return absolute_task(node, path, config_dir)


def absolute_task(node, path: pathlib.Path, config_dir: pathlib.Path) -> dict:
    """A task file's `task` section (`node`, as read or composed) with its MJCF resolved."""
    where = str(path)
    if not isinstance(node, Mapping):
        _fail(where, f"holds a {type(node).__name__}; a task file is a group of keys ({', '.join(TASK_KEYS)})")
    unknown = sorted(set(node) - set(TASK_KEYS))
    if unknown:
        _fail(where, f"unknown key {unknown[0]}; allowed: {', '.join(TASK_KEYS)} (a task file is data: "
                     "nothing in it is instantiated)")
    if node.get("name") != path.stem:
        _fail(where, f"name={node.get('name')!r}; allowed: {path.stem!r}, the file's own name")
    robot = node.get("robot")
    if not isinstance(robot, Mapping):
        _fail(where, "has no robot block (robot.mjcf, robot.contact_parts, ...): see mjvar.tasks.user")
    robot = dict(robot)
    robot["mjcf"] = str(mjcf_path(robot.get("mjcf"), path, config_dir))
    return {**dict(node), "robot": robot}


def register(name: str, robot: Mapping[str, Any], where: Optional[str] = None) -> RobotSpec:
    """The spec of a user robot's (absolute) definition, registered under `name`."""
    if name in registry.names(registry.PAPER) or name.startswith(registry.DMC_PREFIX):
        raise ValueError(f"{where or 'task=' + name}: {name!r} is a name of mjvar's own; give your robot "
                         "another name (its file's name)")
    definition = registry.definition(name)
    if definition is not None and definition == _plain(robot):
        return registry.get(name)
    spec = spec_of(name, robot, where)
    return registry.add(spec, "user", definition=_plain(robot), replace=True)


def register_spec(spec: RobotSpec) -> RobotSpec:
    """A RobotSpec made in Python (mjvar.tasks.load of a spec): its model checked to fit
    the kernel, then registered (the same spec as a registered one is that one)."""
    if spec.name in registry.names() and registry.get(spec.name) == spec:
        return spec
    check_fit(spec, _compile(f"task={spec.name}", spec.xml_path), f"task={spec.name}", obs_size=spec.obs_size,
              act_size=spec.act_size)
    return registry.add(spec, "user")


def _plain(robot: Mapping) -> dict:
    """The definition as plain JSON values (lists, not tuples: what run.json reads back)."""
    def plain(v):
        if isinstance(v, Mapping):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v
    return plain(dict(robot))


def load_task_file(path, config_dir=None) -> RobotSpec:
    """The registered spec of the robot of task file `path`."""
    node = read_task_file(path, config_dir)
    return register(node["name"], node["robot"], str(path))


def composed_task(cfg):
    """A config Hydra composed (DictConfig or dict), its `task.robot.mjcf` made absolute:
    relative to the task file Hydra read it from, `DIR/task/NAME.yaml` of the config folder
    (`--config-dir DIR`) that holds it (the task file's own rules, `absolute_task`, apply).
    Unchanged when the task has no `robot` block."""
    from omegaconf import DictConfig, OmegaConf
    task = cfg.get("task") if isinstance(cfg, (Mapping, DictConfig)) else None
    if task is None or not isinstance(task, (Mapping, DictConfig)) or task.get("robot") is None:
        return cfg
    plain = OmegaConf.to_container(task, resolve=True) if isinstance(task, DictConfig) else dict(task)
    name = plain.get("name")
    path, config_dir = _task_file(name)
    if path is None:
        raise ValueError(f"task={name!r} has a robot block, and mjvar cannot tell which task file it was read from: "
                         "give its folder with --config-dir DIR (DIR/task/NAME.yaml), or load it with "
                         "mjvar.tasks.load('DIR/task/NAME.yaml')")
    resolved = absolute_task(plain, path, config_dir)
    if isinstance(cfg, DictConfig):
        out = cfg.copy()
        from omegaconf import open_dict
        with open_dict(out):
            out.task.robot.mjcf = resolved["robot"]["mjcf"]
        return out
    return {**cfg, "task": resolved}


def _task_file(name):
    """(DIR/task/NAME.yaml, DIR) of the config folder Hydra composed task NAME from: the
    composition's config sources other than mjvar's own (None, None where none has it, or
    where no composition is under way)."""
    from hydra.core.hydra_config import HydraConfig
    if not isinstance(name, str) or not HydraConfig.initialized():
        return None, None
    runtime = HydraConfig.get().runtime
    choice = runtime.choices.get("task") or name
    for source in runtime.config_sources:
        if source.schema != "file" or source.provider == "main":
            continue
        path = pathlib.Path(source.path) / "task" / f"{choice}.yaml"
        if path.is_file():
            return path.resolve(), pathlib.Path(source.path).resolve()
    return None, None
