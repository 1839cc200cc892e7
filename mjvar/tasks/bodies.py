"""Body and surface variations of an episode, applied to a compiled MjModel in place.

An episode's factors (mjvar.variations.draw_body_units / body_factors: drawn from the
episode's generator after its posture noise) change a model as follows, always starting from the robot's nominal model:

- friction: every robot geom's friction (sliding, torsional, rolling) times its factor,
  the floor's times the smallest factor. MuJoCo's contact takes the larger of the two
  geoms' coefficients, and the floor's and the parts' nominal coefficients are equal
  (every robot's file), so a part's contact with the floor has exactly its own factor;
  with `body_scope: global` the one factor scales the surface.
- mass: every link's mass and its inertia times the link's factor (its density scaled),
  then `mj_setConst` recomputes what the masses decide at qpos0 (subtree masses, the
  constraint solver's inverse weights, dof_M0, ...).
- strength: every actuator's gear times its factor (its torque per unit of action).
- length: every limb (each link but the root) has the positions in its frame (its
  geoms' ends, its sites, its joints, its children, its centre of mass) times its factor;
  radii are kept, its mass follows its geoms' volume (density kept) and its inertia the
  grown box of its geoms along its principal axes; the root is raised or lowered so that
  the robot's lowest point at the home posture stays where it was. A length change needs
  MuJoCo's compiler (`mujoco.MjSpec`): a compile costs a few milliseconds (hundreds on a
  loaded machine), several times a short episode, so each condition (amplitude, draw, scope) has a pool of
  LENGTH_VARIANTS bodies compiled once per process and each episode draws one of them
  (docs/guide/variations.md and docs/guide/performance.md have the measured costs).

Every model array a variation changes is in FIELDS; `apply` first writes back their
nominal values, so nothing leaks from one episode into the next, and `restore` leaves
the model bit-identical to a fresh compile.
"""
from __future__ import annotations

import threading

import mujoco
import numpy as np

from mjvar.variations import NoiseConfig, body_factors, body_units

# the arrays the kinds change directly
PRIMARY = ("geom_friction", "body_mass", "body_inertia", "actuator_gear")
# what mj_setConst recomputes from the masses (tests/test_bodies.py checks the list is whole)
SETCONST = ("body_subtreemass", "body_invweight0", "dof_invweight0", "dof_M0", "actuator_acc0",
            "cam_poscom0", "light_poscom0")
# what a compile of changed limb lengths changes besides those
GEOMETRY = ("body_pos", "body_ipos", "geom_pos", "geom_size", "geom_aabb", "geom_rbound", "bvh_aabb",
            "site_pos", "jnt_pos", "dof_length", "body_iquat", "geom_quat")
FIELDS = PRIMARY + SETCONST + GEOMETRY
# the generator of the length pool's variants: default_rng((variant, LENGTH_STREAM))
LENGTH_STREAM = 2
# what each kind writes: an episode's setup restores what the slot's previous one changed
KIND_FIELDS = {"friction": ("geom_friction",), "strength": ("actuator_gear",),
               "mass": ("body_mass", "body_inertia") + SETCONST, "length": FIELDS}


class BodyVariation:
    """The body and surface variations of one robot's model: its parts, the nominal
    values of FIELDS, and how an episode's factors change a model of it."""

    def __init__(self, model: mujoco.MjModel, xml_path):
        self.xml_path = str(xml_path)
        self.nominal = {f: getattr(model, f).copy() for f in FIELDS}
        self.robot_geoms = np.flatnonzero(model.geom_bodyid > 0)
        self.floor_geoms = np.flatnonzero(model.geom_bodyid == 0)
        # the limbs: every body but the world and the root(s)
        self.limbs = np.flatnonzero(model.body_parentid > 0)
        self.counts = {"friction": len(self.robot_geoms), "mass": model.nbody - 1, "strength": model.nu,
                       "length": len(self.limbs)}
        name = lambda i: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(i))  # noqa: E731
        self.limb_names = [name(i) for i in self.limbs]
        self.root_names = [name(i) for i in np.flatnonzero(model.body_parentid == 0)[1:]]
        self.lowest_point = _lowest_point(model)

    def plan(self, noise: NoiseConfig):
        """What an episode under `noise` draws (EpisodeDraws' `body`): (counts, dist,
        scope), or None when no body kind is on."""
        return (self.counts, noise.body_dist, noise.body_scope) if noise.body else None

    def factors(self, noise: NoiseConfig, units, progress: float = 0.0) -> dict:
        """The factors of an episode's unit draws `units` (None: none) for the kinds that
        are on ({} when none is): the length kind's entry names its pool variant."""
        if units is None:
            return {}
        out = body_factors(noise, units, progress)
        if "length" in out:
            out["length"] = (noise.body_amplitude("length", progress), noise.body_dist, noise.body_scope,
                             units["variant"])
        return out

    def vary(self, model: mujoco.MjModel, data: mujoco.MjData, noise: NoiseConfig, units, progress: float,
             changed: tuple) -> tuple:
        """An episode's body and surface variations (its unit draws `units`) applied to a
        task's own model, or the nominal model back when the episode has none after one
        that had (`changed`: what the last episode changed); returns what this one changed.
        The dm_control tasks' (mjvar.tasks.base, mjvar.tasks.dmc) setup of an episode."""
        factors = self.factors(noise, units, progress)
        if factors:
            changed = self.apply(model, data, factors, changed)
            mujoco.mj_resetData(model, data)   # mj_setConst used the data as scratch
        elif changed:
            self.restore(model, changed)
            changed = ()
        return changed

    def restore(self, model: mujoco.MjModel, fields=FIELDS) -> None:
        """The nominal values of `fields` (default: every array a variation changes)."""
        for f in fields:
            getattr(model, f)[...] = self.nominal[f]

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, factors: dict, changed=FIELDS) -> tuple:
        """`model` (a copy of this robot's, its arrays `changed` away from the nominal
        values, all of FIELDS by default) as an episode with `factors` meets it; `data` is
        scratch for mj_setConst (reset it before the episode). Returns the arrays it
        changed (the next episode's `changed`)."""
        self.restore(model, changed)
        if "length" in factors:
            for f, v in length_variant(self, *factors["length"]).items():
                getattr(model, f)[...] = v
        if "friction" in factors:
            f = factors["friction"]
            model.geom_friction[self.robot_geoms] *= f[:, None]
            model.geom_friction[self.floor_geoms] *= f.min()
        if "strength" in factors:
            model.actuator_gear[:, 0] *= factors["strength"]
        if "mass" in factors:
            f = factors["mass"]
            model.body_mass[1:] *= f
            model.body_inertia[1:] *= f[:, None]
        if "mass" in factors or "length" in factors:
            mujoco.mj_setConst(model, data)
        return tuple(dict.fromkeys(f for kind in factors for f in KIND_FIELDS[kind]))


_robots: dict = {}


def of_robot(xml_path) -> BodyVariation:
    """The variations of the robot in `xml_path`, its nominal values from a fresh compile
    of the file (once per process): a task's Physics may hold a varied model, even a copied
    one, so its nominal values are never read from it."""
    key = str(xml_path)
    with _pool_lock:
        if key not in _robots:
            _robots[key] = BodyVariation(mujoco.MjModel.from_xml_path(key), key)
        return _robots[key]


# ---- limb length: a pool of compiled variants per condition ---------------------------

# condition (robot, amplitude, dist, scope) -> {variant: FIELDS}, least recently used first:
# a schedule that moves the length amplitude (inc_generation, iv_target) makes a new
# condition every generation, so only the last POOL_CONDITIONS are kept
POOL_CONDITIONS = 4
_pool: dict = {}
_pool_lock = threading.Lock()


def length_variant(bodies: BodyVariation, amplitude: float, dist: str, scope: str, variant: int) -> dict:
    """The FIELDS of the pool's `variant` for this condition (compiled on first use, once
    per process)."""
    condition = (bodies.xml_path, float(amplitude), dist, scope)
    with _pool_lock:
        pool = _pool.pop(condition, None)
        if pool is None:
            pool = {}
            while len(_pool) >= POOL_CONDITIONS:   # the least recently used condition goes
                _pool.pop(next(iter(_pool)))
        _pool[condition] = pool                   # now the most recently used
        if int(variant) not in pool:
            pool[int(variant)] = compile_length_variant(bodies, amplitude, dist, scope, variant)
        return pool[int(variant)]


def compile_length_variant(bodies: BodyVariation, amplitude: float, dist: str, scope: str, variant: int) -> dict:
    """The FIELDS of the pool's `variant` for this condition, compiled afresh (no pool)."""
    units = body_units((int(variant), LENGTH_STREAM), bodies.counts, dist, scope)["length"]
    return compile_lengths(bodies, 1.0 + amplitude * units)


def _volume(g) -> float:
    """A spec geom's volume (capsule, cylinder, sphere, box, ellipsoid; others count 0)."""
    r = g.size[0]
    if g.type == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return np.pi * r * r * 2 * _half_length(g) + 4.0 / 3.0 * np.pi * r ** 3
    if g.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return np.pi * r * r * 2 * _half_length(g)
    if g.type == mujoco.mjtGeom.mjGEOM_SPHERE:
        return 4.0 / 3.0 * np.pi * r ** 3
    if g.type == mujoco.mjtGeom.mjGEOM_BOX:
        return 8.0 * float(np.prod(g.size))
    if g.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return 4.0 / 3.0 * np.pi * float(np.prod(g.size))
    return 0.0


def _has_fromto(g) -> bool:
    return bool(np.all(np.isfinite(g.fromto)))


def _half_length(g) -> float:
    if _has_fromto(g):
        return 0.5 * float(np.linalg.norm(g.fromto[3:] - g.fromto[:3]))
    return float(g.size[1])


def _extent(body, axes: np.ndarray) -> np.ndarray:
    """The extent of a spec body's geoms along the three `axes` (rows, body frame)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in body.geoms:
        r = g.size[0]
        pts = (g.fromto.reshape(2, 3) if _has_fromto(g) else np.array([g.pos]))
        p = pts @ axes.T
        lo, hi = np.minimum(lo, p.min(0) - r), np.maximum(hi, p.max(0) + r)
    return np.where(np.isfinite(hi - lo), hi - lo, 0.0)


def _scale_limb(body, f: float) -> None:
    """A spec limb with the positions in its frame times f (radii kept), its mass after
    its geoms' volume and its inertia after their grown box."""
    volume0 = sum(_volume(g) for g in body.geoms)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(body.iquat, dtype=float))
    axes = rot.reshape(3, 3).T   # the principal axes, as rows in the body frame
    extent0 = _extent(body, axes)
    for g in body.geoms:
        if _has_fromto(g):
            g.fromto = g.fromto * f
        else:
            g.pos = g.pos * f
    for s in body.sites:
        s.pos = s.pos * f
    for j in body.joints:
        j.pos = j.pos * f
    for c in body.bodies:
        c.pos = c.pos * f
    body.ipos = body.ipos * f
    mass0 = body.mass
    if volume0 > 0 and mass0 > 0:
        mass = mass0 * sum(_volume(g) for g in body.geoms) / volume0
        I = np.asarray(body.inertia, dtype=float)
        # the box of the same mass and inertia: I_k = m/12 (d_i^2 + d_j^2)
        d2 = 6.0 / mass0 * np.array([I[1] + I[2] - I[0], I[0] + I[2] - I[1], I[0] + I[1] - I[2]])
        d = np.sqrt(np.maximum(d2, 0.0)) + (_extent(body, axes) - extent0)
        d2 = d * d
        body.mass = mass
        body.inertia = mass / 12.0 * np.array([d2[1] + d2[2], d2[0] + d2[2], d2[0] + d2[1]])


def _lowest_point(model: mujoco.MjModel) -> float:
    """The lowest point of the robot's geoms at the home posture (qpos0)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    low = np.inf
    for g in np.flatnonzero(model.geom_bodyid > 0):
        r = model.geom_size[g, 0]
        if model.geom_type[g] in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g, 1]
            z = data.geom_xpos[g, 2] - abs(axis[2]) - r
        else:
            z = data.geom_xpos[g, 2] - r
        low = min(low, z)
    return low


def _physics_spec(path: str) -> mujoco.MjSpec:
    """The robot's spec without its textures (they cost most of a compile and no physics)."""
    spec = mujoco.MjSpec.from_file(path)
    for t in list(spec.textures):
        spec.delete(t)
    for mt in spec.materials:
        mt.textures = [""] * len(mt.textures)
    return spec


def compile_lengths(bodies: BodyVariation, factors: np.ndarray) -> dict:
    """FIELDS of the robot compiled with limb i's positions times factors[i] (the limbs in
    body order), the root moved so the lowest point at home stays put."""
    spec = _physics_spec(bodies.xml_path)
    spec_bodies = {b.name: b for b in spec.bodies}
    for name, f in zip(bodies.limb_names, factors):
        _scale_limb(spec_bodies[name], float(f))
    shift = bodies.lowest_point - _lowest_point(spec.compile())
    for name in bodies.root_names:   # the roots: raised or lowered
        root = spec_bodies[name]
        root.pos = root.pos + np.array([0.0, 0.0, shift])
    model = spec.compile()
    return {f: getattr(model, f).copy() for f in FIELDS}
