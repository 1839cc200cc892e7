"""Robot specifications and their named physical quantities, computed in batch.

A `RobotSpec` says what is special about a robot (its model file, tracked parts, upright
test, reward constants, paper population and budget). A `RobotLayout` resolves those
names to indices in a compiled MjModel once. `measure` turns raw batched MuJoCo arrays
(qpos, qvel, sensordata, site_xpos, xmat; shape [B, ...]) into named quantities, and `observe`,
`upright` and `target_distance` compose them.

These numpy functions are the readable definition. What runs in the control loop — in
the dm_control task and in the population evaluator alike — is the compiled kernel
(`mjvar/kernel/kernel.c`), which computes the same formulas; tests/test_kernel.py holds the two
together on random states. `RobotPhysics.quantities()` uses them to name a Physics' state.
The numbers here (time step, target, clip, scales, the parts' count) are the kernel's
too: it receives them in its Robot struct (`make_robot`, below).
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Tuple

import mujoco
import numpy as np

from mjvar import rewards as R
from mjvar.kernel import native as _native
from mjvar.resources import resource
from mjvar.rewards import RewardParams
from mjvar.variations import NoiseConfig, init_noise

ASSETS = resource("assets")
CONTROL_DT = 0.0165       # one control step, seconds of simulated time (the original's)
N_SUBSTEPS = 4            # physics substeps per control step (timestep 0.004125 s)
TARGET = (1000.0, 0.0)    # the walking target on the floor
OBS_CLIP = 5.0
VELOCITY_SCALE = 0.3      # the observation's torso velocity is this x m/s
JOINT_SPEED_SCALE = 0.1   # the observation's joint speed is this x rad/s (also in R-RL's electricity)
PART_SITE_PREFIX = "part_"   # the model's sites that mark PyBullet's parts
# a torso speed (m/s) beyond any robot's reach: a step that ends faster is runaway physics
# (it ends the episode as a divergence, scoring only what came before; the fastest evolved
# robots make a few m/s)
RUNAWAY_SPEED = 100.0


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    name: str
    xml: str
    obs_size: int
    act_size: int
    contact_parts: Tuple[str, ...]   # bodies whose floor contact is observed
    upright_z: float | None          # torso z must exceed this (None: no height test)
    pitch_limit: float | None        # |pitch| must stay below this (None: no test)
    bad_contacts: Tuple[str, ...]    # parts that must not touch the floor (HalfCheetah)
    rewards: RewardParams
    obs_z0: float | None = None      # fixed z0 of the height observation (None: z at reset)
    # the paper's hidden units, population size and step budget: conf/task/<name>.yaml
    # (mjvar.config.paper_task)

    @property
    def xml_path(self) -> pathlib.Path:
        return ASSETS / self.xml

    @property
    def control_dt(self) -> float:
        """Seconds of simulated time per control step (every kernel robot's CONTROL_DT)."""
        return CONTROL_DT


class RobotLayout:
    """Indices of a robot's named parts in a compiled model."""

    def __init__(self, spec: RobotSpec, model: mujoco.MjModel):
        self.spec = spec
        if model.nu != spec.act_size:
            raise ValueError(f"{spec.xml}: {model.nu} actuators, expected {spec.act_size}")
        if not math.isclose(N_SUBSTEPS * model.opt.timestep, CONTROL_DT, rel_tol=1e-12):
            raise ValueError(f"{spec.xml}: timestep {model.opt.timestep:g} s x {N_SUBSTEPS} substeps is not the "
                             f"control step CONTROL_DT = {CONTROL_DT:g} s")
        joints = model.actuator_trnid[:, 0]
        self.joint_qpos = model.jnt_qposadr[joints].copy()
        self.joint_qvel = model.jnt_dofadr[joints].copy()
        lo, hi = model.jnt_range[joints].T
        self.joint_mid = 0.5 * (lo + hi)
        self.joint_half_range = 0.5 * (hi - lo)

        def sensor(name):
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if sid < 0:
                raise ValueError(f"{spec.xml} has no sensor {name!r}")
            adr, dim = model.sensor_adr[sid], model.sensor_dim[sid]
            return slice(int(adr), int(adr + dim))

        self.s_pos = sensor("torso_pos")
        self.s_linvel = sensor("torso_linvel")
        self.s_contacts = np.array([sensor(f"contact_{p}").start for p in spec.contact_parts])
        self.bad_contact_idx = np.array([spec.contact_parts.index(p) for p in spec.bad_contacts], dtype=int)
        self.contacts_idx = _as_slice(self.s_contacts)
        self.bad_idx = _as_slice(self.bad_contact_idx)
        self.qpos_idx = _as_slice(self.joint_qpos)
        self.qvel_idx = _as_slice(self.joint_qvel)
        self.part_sites = part_sites(model)
        if not len(self.part_sites):
            raise ValueError(f"{spec.xml} has no {PART_SITE_PREFIX}* sites (PyBullet's parts)")
        self.n_parts = n_parts(self.part_sites)
        self.torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key < 0:
            raise ValueError(f"{spec.xml} has no 'home' keyframe")
        self.home_qpos = model.key_qpos[key].copy()
        obs = 8 + 2 * spec.act_size + len(spec.contact_parts)
        if obs != spec.obs_size:
            raise ValueError(f"{spec.name}: observation has {obs} values, spec says {spec.obs_size}")

    def initial_qpos(self, noise: NoiseConfig, init_unit: np.ndarray) -> np.ndarray:
        """An episode's initial posture: the 'home' keyframe with the posture noise of
        unit draws `init_unit` [nu] on the actuated joints (velocities start at zero).
        The dm_control task and the evaluator both start their episodes here."""
        qpos = self.home_qpos.copy()
        qpos[self.joint_qpos] += init_noise(noise, init_unit)
        return qpos


# "the robot's floor position" as PyBullet computes it: the mean over its `parts`, which
# are every link's centre of mass, a massless link at every joint (for the planar robots'
# root joints: at the torso's file origin) and the floor at x = 0. The model marks all but
# the floor with sites named part_*.

def part_sites(model: mujoco.MjModel) -> np.ndarray:
    """The model's part_* sites: PyBullet's parts, less the floor."""
    return np.array([i for i in range(model.nsite)
                     if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i).startswith(PART_SITE_PREFIX)],
                    dtype=int)


def n_parts(sites) -> int:
    """How many parts PyBullet's floor position averages over: the part sites and the
    floor (at the origin, so it adds nothing to the sum, only to the count)."""
    return len(sites) + 1


def _as_slice(idx: np.ndarray):
    """A basic slice when the indices are contiguous (a view instead of a gather)."""
    idx = np.asarray(idx, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0] + idx.size))
    return idx


@dataclasses.dataclass
class Quantities:
    """Named physical quantities of a batch of robots, each [B, ...]."""

    torso_z: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    torso_velocity: np.ndarray   # [B, 3], world frame
    body_xy: np.ndarray          # [B, 2], PyBullet's floor position: mean of its parts
    joint_pos: np.ndarray        # [B, n] normalised to [-1, 1] between the limits
    joint_speed: np.ndarray      # [B, n] JOINT_SPEED_SCALE x joint velocity
    contacts: np.ndarray         # [B, k] 0/1 floor contact of each tracked part


def measure(layout: RobotLayout, qpos, qvel, sensordata, site_xpos, xmat) -> Quantities:
    """Named quantities from raw batched arrays: qpos [B, nq], qvel [B, nv],
    sensordata [B, ns], site_xpos [B, nsite, 3], xmat [B, nbody, 9]."""
    R = xmat[:, layout.torso]
    # roll/pitch/yaw as PyBullet's getEulerFromQuaternion (pitch through asin), read off
    # the torso's rotation matrix: the same angles in fewer operations
    roll = np.arctan2(R[:, 7], R[:, 8])
    pitch = np.arcsin(np.minimum(np.maximum(-R[:, 6], -1.0), 1.0))
    yaw = np.arctan2(R[:, 3], R[:, 0])
    parts = site_xpos[:, layout.part_sites, :2]
    return Quantities(
        torso_z=sensordata[:, layout.s_pos.start + 2],
        roll=roll, pitch=pitch, yaw=yaw,
        torso_velocity=sensordata[:, layout.s_linvel],
        body_xy=parts.sum(axis=1) / layout.n_parts,
        joint_pos=(qpos[:, layout.qpos_idx] - layout.joint_mid) / layout.joint_half_range,
        joint_speed=JOINT_SPEED_SCALE * qvel[:, layout.qvel_idx],
        contacts=(sensordata[:, layout.contacts_idx] > 0).astype(np.float64),
    )


def angle_to_target(q: Quantities) -> np.ndarray:
    """Target bearing minus torso yaw, wrapped to [-pi, pi)."""
    theta = np.arctan2(TARGET[1] - q.body_xy[:, 1], TARGET[0] - q.body_xy[:, 0])
    return np.mod(theta - q.yaw + np.pi, 2.0 * np.pi) - np.pi


def target_distance(q: Quantities) -> np.ndarray:
    return np.hypot(TARGET[0] - q.body_xy[:, 0], TARGET[1] - q.body_xy[:, 1])


def upright(spec: RobotSpec, layout: RobotLayout, q: Quantities) -> np.ndarray:
    ok = np.ones(q.torso_z.shape, dtype=bool)
    if spec.upright_z is not None:
        ok &= q.torso_z > spec.upright_z
    if spec.pitch_limit is not None:
        ok &= np.abs(q.pitch) < spec.pitch_limit
    if len(layout.bad_contact_idx):
        ok &= ~(q.contacts[:, layout.bad_idx] > 0).any(axis=1)
    return ok


OBS_GROUPS = ("height", "heading", "velocity", "roll_pitch", "joints", "contacts")


def observe_raw(q: Quantities, z0: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """The flat observation [B, obs_size] before clipping, in the order of docs/guide/tasks.md, "Observation":
    z - z0, sin/cos of the angle to the target, VELOCITY_SCALE x torso velocity in the
    yaw frame, roll, pitch, then per joint (normalised position, JOINT_SPEED_SCALE x
    velocity), then contacts."""
    B, n = q.joint_pos.shape
    out = np.empty((B, 8 + 2 * n + q.contacts.shape[1]))
    c, s = np.cos(q.yaw), np.sin(q.yaw)
    v = q.torso_velocity
    np.subtract(q.torso_z, z0, out=out[:, 0])
    np.sin(angle, out=out[:, 1])
    np.cos(angle, out=out[:, 2])
    out[:, 3] = VELOCITY_SCALE * (c * v[:, 0] + s * v[:, 1])
    out[:, 4] = VELOCITY_SCALE * (-s * v[:, 0] + c * v[:, 1])
    out[:, 5] = VELOCITY_SCALE * v[:, 2]
    out[:, 6] = q.roll
    out[:, 7] = q.pitch
    out[:, 8:8 + 2 * n:2] = q.joint_pos
    out[:, 9:9 + 2 * n:2] = q.joint_speed
    out[:, 8 + 2 * n:] = q.contacts
    return out


def group_slices(n_act: int, n_contacts: int):
    """Where each named component lies in the flat observation."""
    sizes = dict(height=1, heading=2, velocity=3, roll_pitch=2, joints=2 * n_act, contacts=n_contacts)
    out, i = {}, 0
    for k in OBS_GROUPS:
        out[k] = slice(i, i + sizes[k])
        i += sizes[k]
    return out


def observe_groups(q: Quantities, z0: np.ndarray, angle: np.ndarray):
    """The observation's named components (each [B, ...], unclipped)."""
    raw = observe_raw(q, z0, angle)
    return {k: raw[:, sl] for k, sl in group_slices(q.joint_pos.shape[1], q.contacts.shape[1]).items()}


def observe(q: Quantities, z0: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """The flat observation [B, obs_size], clipped to [-OBS_CLIP, OBS_CLIP]."""
    raw = observe_raw(q, z0, angle)
    # np.clip(raw, -OBS_CLIP, OBS_CLIP) as two ufunc calls (np.clip's wrapper costs more per step)
    np.maximum(raw, -OBS_CLIP, out=raw)
    return np.minimum(raw, OBS_CLIP, out=raw)


def observation_names(spec: RobotSpec, layout: RobotLayout | None = None, model=None) -> list[str]:
    """A name for every entry of the flat observation."""
    names = ["z_minus_z0", "sin_angle_to_target", "cos_angle_to_target", "vx", "vy", "vz", "roll", "pitch"]
    if model is None:
        model = mujoco.MjModel.from_xml_path(str(spec.xml_path))
    for a in range(model.nu):
        j = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[a, 0])
        names += [f"{j}_pos", f"{j}_speed"]
    names += [f"contact_{p}" for p in spec.contact_parts]
    return names


# -- the kernel's view of a robot ---------------------------------------------------------------
def make_robot(spec, layout, model: mujoco.MjModel, reward: str, weights=None) -> _native.Robot:
    """The kernel's description (its Robot struct) of robot `spec` under reward set `reward`, with the run's
    `weights` (mjvar.rewards.RewardWeights: reward.alive / reward.stall; None = the robot's
    own values) applied to its alive bonus and stall weight."""
    nu, nc = model.nu, len(spec.contact_parts)
    lim, kinds = _native.limits(), _native.reward_kinds()
    if nu > lim["MAXJ"] or nc > lim["MAXC"] or len(layout.part_sites) > lim["MAXP"]:
        raise ValueError(f"{spec.name}: the kernel handles at most {lim['MAXJ']} actuators, {lim['MAXC']} "
                         f"contacts and {lim['MAXP']} part sites")
    r = _native.Robot()
    r.nq, r.nbody, r.nu, r.obs_size = model.nq, model.nbody, nu, spec.obs_size
    r.torso, r.s_z, r.s_linvel = layout.torso, layout.s_pos.start + 2, layout.s_linvel.start
    r.ncontact, r.nbad = nc, len(layout.bad_contact_idx)
    for i, v in enumerate(layout.s_contacts):
        r.s_contact[i] = int(v)
    for i, v in enumerate(layout.bad_contact_idx):
        r.bad[i] = int(v)
    for j in range(nu):
        r.jq[j], r.jv[j] = int(layout.joint_qpos[j]), int(layout.joint_qvel[j])
        r.jmid[j], r.jhalf[j] = float(layout.joint_mid[j]), float(layout.joint_half_range[j])
    r.has_z, r.upright_z = spec.upright_z is not None, spec.upright_z or 0.0
    r.has_pitch, r.pitch_limit = spec.pitch_limit is not None, spec.pitch_limit or 0.0
    rw = R.weighted_params(spec.name, spec.rewards, reward, weights or R.RewardWeights())
    kind = R.formula(reward, rw)
    if kind not in kinds:
        raise ValueError(f"{spec.name}: reward formula {kind!r} is unknown; the kernel has {', '.join(kinds)}")
    r.reward_kind = kinds[kind][0]
    r.rl_ends_early = rw.rl_ends_early
    if reward == "rl":
        r.alive_bonus, r.stall_cost = rw.alive_bonus, rw.stall_cost
    else:   # R-EA's own (0 where its formula has no such term: the kernel then reads neither)
        r.alive_bonus, r.stall_cost = rw.ea_alive or 0.0, rw.ea_stall or 0.0
    r.electricity_cost = rw.electricity_cost
    r.dt, (r.target_x, r.target_y) = CONTROL_DT, TARGET
    r.obs_clip, r.joint_limit = OBS_CLIP, R.JOINT_LIMIT
    r.fallen_penalty, r.limit_cost, r.excess_cost, r.heading_cost = (
        R.FALLEN_PENALTY, R.LIMIT_COST, R.EXCESS_COST, R.HEADING_COST)
    r.velocity_scale, r.joint_speed_scale = VELOCITY_SCALE, JOINT_SPEED_SCALE
    r.nparts, r.npart_sites = layout.n_parts, len(layout.part_sites)
    for i, v in enumerate(layout.part_sites):
        r.part_site[i] = int(v)
    r.has_z0, r.z0 = spec.obs_z0 is not None, spec.obs_z0 or 0.0
    r.runaway_speed = RUNAWAY_SPEED
    return r
