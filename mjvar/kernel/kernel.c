/* mjvar's compiled per-step work: observation, controller, action noise, reward and
 * termination of the five locomotion robots, and the control loop of an episode around
 * MuJoCo's own mj_step calls.
 *
 * This file is the one implementation of these computations: the dm_control task calls
 * mjv_observe / mjv_reward on its Physics, MLPPolicy.act calls mjv_policy, and the
 * population evaluator runs whole blocks of control steps with mjv_episode_steps. The
 * evaluator and the dm_control environment therefore agree to the last bit by
 * construction; mjvar/rewards.py and mjvar/tasks/robots.py keep the same formulas in
 * numpy as their readable reference (tests hold the two together).
 *
 * Each fact lives once. This file owns the shape of the computation: the array limits
 * and the reward formulas with their term names (REWARD_KINDS), which Python reads
 * through mjv_limits and mjv_reward_kinds. Python owns every number the formulas use
 * (weights, scales, clip, time step, target, the parts' count, the Humanoid's z0): they
 * arrive in the Robot struct, and no number of a formula is written here.
 *
 * MuJoCo is not linked: the caller passes the addresses of mj_resetData, mj_forward,
 * mj_step, mj_step1 and mj_step2 from the libmujoco the Python bindings loaded, and
 * the addresses of each MjData's arrays. Compiled without FMA contraction or fast-math,
 * every result is a fixed sequence of IEEE operations. MuJoCo's headers (the `mujoco`
 * package's include/) give its version and its warning counters' layout.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <time.h>
#include <stdint.h>
#include <string.h>
#include <stddef.h>
#include <mujoco/mujoco.h>

/* the kernel's facts, exported to Python by mjv_limits / mjv_reward_kinds below (as
 * mjv_layout exports the structs): mjvar/kernel/native.py reads them, nothing restates them */

/* the sizes of the Robot struct's arrays: actuated joints, tracked contacts, part sites */
#define LIMITS(X) X(MAXJ, 32) X(MAXC, 8) X(MAXP, 48)

/* the reward formulas reward_terms computes: each one's name (mjvar.rewards: "rl" for
 * R-RL, RewardParams.ea_kind for R-EA) and the names of its terms, in the order it fills
 * them; the kind's number (Robot.reward_kind) is its place in this list */
#define REWARD_KINDS(X) \
  X(RL, "rl", "progress,alive,electricity,stall,joints_at_limit") \
  X(EA_PROGRESS, "progress", "progress") \
  X(EA_HALFCHEETAH, "halfcheetah", "progress,joints_at_limit") \
  X(EA_ANT, "ant", "progress,alive,stall,joints_at_limit") \
  X(EA_HUMANOID, "humanoid", "progress,alive,stall,joints_at_limit,joint_excess,heading")

#define LIMIT_ENUM(name, value) name = value,
#define LIMIT_TEXT(name, value) #name "=" #value ","
#define KIND_ENUM(id, name, terms) id,
#define KIND_TEXT(id, name, terms) name ":" terms ";"
enum { LIMITS(LIMIT_ENUM) };
enum { REWARD_KINDS(KIND_ENUM) };

/* the digest of this file, given by the build (setup.py or mjvar/kernel/native.py) */
#ifndef MJVAR_SOURCE_DIGEST
#define MJVAR_SOURCE_DIGEST ""
#endif

/* Sim.warning is read as MuJoCo's mjWarningStat[mjNWARNING] (C99 has no static_assert:
 * an array of negative size stops the compile) */
typedef char mjv_check_warning_stat[(sizeof(mjWarningStat) == 2 * sizeof(int)) ? 1 : -1];

typedef struct {
  int nq, nbody, nu, obs_size;
  int torso;              /* body index of the torso */
  int s_z, s_linvel;      /* sensordata index of the torso's z; start of its velocity */
  int ncontact, nbad;
  int s_contact[MAXC];    /* sensordata index of each tracked part's contact sensor */
  int bad[MAXC];          /* tracked parts (indices into the contacts) that end the episode */
  int jq[MAXJ], jv[MAXJ]; /* qpos / qvel address of each actuated joint */
  double jmid[MAXJ], jhalf[MAXJ];
  int has_z, has_pitch;
  double upright_z, pitch_limit;
  int reward_kind, rl_ends_early;
  /* the reward set's alive bonus (R-RL: when upright) and stall weight, with the run's
   * reward.alive / reward.stall applied; R-RL's electricity weight */
  double alive_bonus, electricity_cost, stall_cost;
  double dt, target_x, target_y, obs_clip, joint_limit;
  /* the formulas' other numbers (mjvar.rewards, mjvar.tasks.robots): this file has none */
  double fallen_penalty, limit_cost, excess_cost, heading_cost, velocity_scale, joint_speed_scale;
  int nparts;             /* PyBullet's `parts`, the floor included (RobotLayout.n_parts) */
  int npart_sites;        /* the sites of the others: link centres of mass and joints */
  int part_site[MAXP];
  int has_z0;             /* 1: the height observation is z - z0 with this fixed z0 (Humanoid) */
  double z0;
  double runaway_speed;   /* a torso speed above this (m/s) is runaway physics, not locomotion */
} Robot;

typedef struct {          /* addresses of one MjData's arrays */
  void *data;
  double *qpos, *qvel, *ctrl, *sensordata, *site_xpos, *xmat;
  int *warning;           /* mjWarningStat[NWARN]: {lastinfo, number} */
} Sim;

typedef void (*mjfun)(const void *m, void *d);

typedef struct {          /* what every episode of one evaluation shares */
  const void *model;
  mjfun reset, forward, step, step1, step2;
  int nsub;               /* physics substeps per control step */
  int hidden;
  const double *norm_mean, *norm_std;
  double norm_clip;
  const double *sigma;    /* [T] action-noise sigma per control step */
} Ctx;

typedef struct {          /* an instrument's record of one episode (mjvar.bench): the evaluator's
                             recorder hook; training records nothing */
  double *ctrl_log;       /* [T, nu] applied controls, or NULL */
  int timing;             /* 1: add the time spent inside MuJoCo's step calls to physics_s */
  double physics_s;       /* seconds inside mj_step calls */
} Recorder;

typedef struct {          /* one episode's running state */
  const double *W1, *b1, *W2, *b2;   /* its controller: [obs, hidden], [hidden], [hidden, nu], [nu] */
  double *obs_log;        /* [T, obs] raw observations, or NULL */
  Recorder *rec;          /* or NULL */
  double z0, dist, angle, ret;
  int t, done, diverged;
} Episode;

typedef struct {
  double z, roll, pitch, yaw, v[3], bx, by;
  double jp[MAXJ], js[MAXJ], contact[MAXC];
} Quant;

/* numpy's float mod for a positive divisor: the result has the divisor's sign */
static double fmod_pos(double a, double b) {
  double m = fmod(a, b);
  if (m != 0.0) {
    if (m < 0.0) m += b;
  } else {
    m = 0.0;
  }
  return m;
}

static double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

static void measure(const Robot *r, const Sim *s, Quant *q) {
  const double *R = s->xmat + 9 * r->torso;
  q->roll = atan2(R[7], R[8]);
  q->pitch = asin(clip(-R[6], -1.0, 1.0));
  q->yaw = atan2(R[3], R[0]);
  q->z = s->sensordata[r->s_z];
  for (int k = 0; k < 3; k++) q->v[k] = s->sensordata[r->s_linvel + k];
  double sx = 0.0, sy = 0.0;
  for (int k = 0; k < r->npart_sites; k++) {   /* PyBullet's floor position: the parts' mean, */
    sx += s->site_xpos[3 * r->part_site[k]];    /* the floor (at 0) one of them */
    sy += s->site_xpos[3 * r->part_site[k] + 1];
  }
  q->bx = sx / r->nparts;
  q->by = sy / r->nparts;
  for (int j = 0; j < r->nu; j++) {
    q->jp[j] = (s->qpos[r->jq[j]] - r->jmid[j]) / r->jhalf[j];
    q->js[j] = r->joint_speed_scale * s->qvel[r->jv[j]];
  }
  for (int c = 0; c < r->ncontact; c++) q->contact[c] = s->sensordata[r->s_contact[c]] > 0.0 ? 1.0 : 0.0;
}

static double target_distance(const Robot *r, const Quant *q) {
  return hypot(r->target_x - q->bx, r->target_y - q->by);
}

static double angle_to_target(const Robot *r, const Quant *q) {
  const double pi = 3.14159265358979323846;
  double theta = atan2(r->target_y - q->by, r->target_x - q->bx);
  return fmod_pos(theta - q->yaw + pi, 2.0 * pi) - pi;
}

static int upright(const Robot *r, const Quant *q) {
  if (r->has_z && !(q->z > r->upright_z)) return 0;
  if (r->has_pitch && !(fabs(q->pitch) < r->pitch_limit)) return 0;
  for (int k = 0; k < r->nbad; k++)
    if (q->contact[r->bad[k]] > 0.0) return 0;
  return 1;
}

/* z - z0, sin/cos of the angle to the target, the scaled torso velocity in the yaw frame,
 * roll, pitch, (normalised position, scaled velocity) per joint, contacts; clipped */
static void observe(const Robot *r, const Quant *q, double z0, double angle, double *out) {
  double c = cos(q->yaw), s = sin(q->yaw);
  out[0] = q->z - z0;
  out[1] = sin(angle);
  out[2] = cos(angle);
  out[3] = r->velocity_scale * (c * q->v[0] + s * q->v[1]);
  out[4] = r->velocity_scale * (-s * q->v[0] + c * q->v[1]);
  out[5] = r->velocity_scale * q->v[2];
  out[6] = q->roll;
  out[7] = q->pitch;
  for (int j = 0; j < r->nu; j++) {
    out[8 + 2 * j] = q->jp[j];
    out[9 + 2 * j] = q->js[j];
  }
  for (int k = 0; k < r->ncontact; k++) out[8 + 2 * r->nu + k] = q->contact[k];
  for (int i = 0; i < r->obs_size; i++) out[i] = clip(out[i], -r->obs_clip, r->obs_clip);
}

/* the weighted reward terms, in REWARD_KINDS' order; returns their count */
static int reward_terms(const Robot *r, const Quant *q, double dist_prev, double dist, double angle,
                        int up, const double *action, double *terms) {
  int n = r->nu;
  double progress = (dist_prev - dist) / r->dt;
  double elec = 0.0, stall = 0.0, limits = 0.0, excess = 0.0;
  for (int j = 0; j < n; j++) {
    elec += fabs(action[j] * q->js[j]);
    stall += action[j] * action[j];
    double a = fabs(q->jp[j]);
    limits += a > r->joint_limit ? 1.0 : 0.0;
    excess += a - 1.0 > 0.0 ? a - 1.0 : 0.0;
  }
  elec /= n;
  stall /= n;
  terms[0] = progress;
  switch (r->reward_kind) {
    case RL:
      terms[1] = up ? r->alive_bonus : -r->fallen_penalty;
      terms[2] = -r->electricity_cost * elec;
      terms[3] = -r->stall_cost * stall;
      terms[4] = -r->limit_cost * limits;
      return 5;
    case EA_PROGRESS:
      return 1;
    case EA_HALFCHEETAH:
      terms[1] = -r->limit_cost * limits;
      return 2;
    case EA_ANT:
      terms[1] = r->alive_bonus;
      terms[2] = -r->stall_cost * stall;
      terms[3] = -r->limit_cost * limits;
      return 4;
    default: /* EA_HUMANOID */
      terms[1] = r->alive_bonus;
      terms[2] = -r->stall_cost * stall;
      terms[3] = -r->limit_cost * limits;
      terms[4] = -r->excess_cost * excess;
      terms[5] = -r->heading_cost * (angle * angle);
      return 6;
  }
}

static int terminated(const Robot *r, int up) {
  if (r->reward_kind == RL && !r->rl_ends_early) return 0;
  return !up;
}

/* the height observation's origin z0 of an episode that starts in state q: the robot's
 * fixed z0 (Humanoid), else the torso height at the start */
static double height_origin(const Robot *r, const Quant *q) { return r->has_z0 ? r->z0 : q->z; }

/* ---- called from Python for the dm_control task (one Physics) ---------------------- */

/* at the start of an episode (after the reset's forward): *z0 (the height origin) and
 * *dist (to the target) */
void mjv_start(const Robot *r, const Sim *s, double *z0, double *dist) {
  Quant q;
  measure(r, s, &q);
  *z0 = height_origin(r, &q);
  *dist = target_distance(r, &q);
}

/* raw observation into obs; *z (torso height), *dist (to the target) for the caller */
void mjv_observe(const Robot *r, const Sim *s, double z0, double *obs, double *z, double *dist) {
  Quant q;
  measure(r, s, &q);
  observe(r, &q, z0, angle_to_target(r, &q), obs);
  *z = q.z;
  *dist = target_distance(r, &q);
}

/* the step's reward after a physics step: fills terms, *dist and *done; returns the sum */
double mjv_reward(const Robot *r, const Sim *s, double dist_prev, const double *action, double *terms,
                  int *nterms, double *dist, int *done) {
  Quant q;
  measure(r, s, &q);
  double d = target_distance(r, &q);
  int up = upright(r, &q);
  int n = reward_terms(r, &q, dist_prev, d, angle_to_target(r, &q), up, action, terms);
  double total = terms[0];
  for (int i = 1; i < n; i++) total += terms[i];
  *nterms = n;
  *dist = d;
  *done = terminated(r, up);
  return total;
}

/* one controller forward: out[nu] = W2^T tanh(W1^T x + b1) + b2, sums in input order */
static void forward(int o, int h, int a, const double *x, const double *W1, const double *b1,
                    const double *W2, const double *b2, double *hid, double *out) {
  for (int j = 0; j < h; j++) hid[j] = 0.0;
  for (int i = 0; i < o; i++) {
    double xi = x[i];
    const double *w = W1 + (size_t)i * h;
    for (int j = 0; j < h; j++) hid[j] += xi * w[j];
  }
  for (int j = 0; j < h; j++) hid[j] = tanh(hid[j] + b1[j]);
  for (int k = 0; k < a; k++) out[k] = 0.0;
  for (int j = 0; j < h; j++) {
    double hj = hid[j];
    const double *w = W2 + (size_t)j * a;
    for (int k = 0; k < a; k++) out[k] += hj * w[k];
  }
  for (int k = 0; k < a; k++) out[k] += b2[k];
}

/* batched forward: row b uses the parameters at params + rows[b] * stride (flat layout
 * W1 | b1 | W2 | b2); hid is scratch of `h` doubles */
void mjv_policy(int B, int o, int h, int a, const double *x, const double *params, long stride,
                const int64_t *rows, double *hid, double *out) {
  for (int b = 0; b < B; b++) {
    const double *p = params + (size_t)rows[b] * stride;
    forward(o, h, a, x + (size_t)b * o, p, p + (size_t)o * h, p + (size_t)o * h + h,
            p + (size_t)o * h + h + (size_t)h * a, hid, out + (size_t)b * a);
  }
}

/* ---- the evaluator's episodes --------------------------------------------------------- */

/* reset the simulation to qpos (velocities zero), like dm_control's reset; start e */
void mjv_episode_begin(const Robot *r, const Ctx *c, const Sim *s, Episode *e, const double *qpos) {
  c->reset(c->model, s->data);
  memcpy(s->qpos, qpos, sizeof(double) * r->nq);
  c->forward(c->model, s->data);
  Quant q;
  measure(r, s, &q);
  e->z0 = height_origin(r, &q);
  e->dist = target_distance(r, &q);
  e->angle = angle_to_target(r, &q);
  e->ret = 0.0;
  e->t = 0;
  e->done = 0;
  e->diverged = 0;
}

/* run e's control steps t .. t_end-1 (or until it ends); unit: [t_end - t, nu] N(0,1)
 * action noise of those steps. Returns 1 when the episode has ended. scratch: at least
 * obs_size + hidden + 2 nu doubles. */
int mjv_episode_steps(const Robot *r, const Ctx *c, const Sim *s, Episode *e, int t_end,
                      const double *unit, double *scratch) {
  int o = r->obs_size, nu = r->nu;
  double *obs = scratch, *hid = scratch + o, *act = hid + c->hidden, *terms = act + nu;
  Recorder *rec = e->rec;
  Quant q;
  measure(r, s, &q);
  for (int t0 = e->t; e->t < t_end; e->t++) {
    int t = e->t;
    observe(r, &q, e->z0, e->angle, obs);
    if (e->obs_log) memcpy(e->obs_log + (size_t)t * o, obs, sizeof(double) * o);
    for (int i = 0; i < o; i++)
      obs[i] = clip((obs[i] - c->norm_mean[i]) / c->norm_std[i], -c->norm_clip, c->norm_clip);
    forward(o, c->hidden, nu, obs, e->W1, e->b1, e->W2, e->b2, hid, act);
    const double *u = unit + (size_t)(t - t0) * nu;
    for (int k = 0; k < nu; k++) {
      act[k] = act[k] + c->sigma[t] * u[k];
      s->ctrl[k] = clip(act[k], -1.0, 1.0);
    }
    /* dm_control's legacy Physics.step; an instrument's recorder sees its controls and times it */
    struct timespec t_a, t_b;
    int timing = rec && rec->timing;
    if (rec && rec->ctrl_log) memcpy(rec->ctrl_log + (size_t)t * nu, s->ctrl, sizeof(double) * nu);
    if (timing) clock_gettime(CLOCK_MONOTONIC, &t_a);
    c->step2(c->model, s->data);
    for (int k = 1; k < c->nsub; k++) c->step(c->model, s->data);
    c->step1(c->model, s->data);
    if (timing) {
      clock_gettime(CLOCK_MONOTONIC, &t_b);
      rec->physics_s += (double)(t_b.tv_sec - t_a.tv_sec) + 1e-9 * (double)(t_b.tv_nsec - t_a.tv_nsec);
    }

    measure(r, s, &q);
    double dist = target_distance(r, &q), angle = angle_to_target(r, &q);
    int up = upright(r, &q);
    int n = reward_terms(r, &q, e->dist, dist, angle, up, act, terms);
    double rew = terms[0];
    for (int i = 1; i < n; i++) rew += terms[i];
    int done = terminated(r, up);
    /* a divergence (a MuJoCo warning: NaN, inf or a runaway state; or a torso speed no
     * robot reaches, which runaway physics does before MuJoCo notices) ends the episode there,
     * scoring only what was earned before it */
    int warned = 0;
    for (int w = 0; w < mjNWARNING; w++) warned += s->warning[2 * w + 1];
    double speed2 = q.v[0] * q.v[0] + q.v[1] * q.v[1] + q.v[2] * q.v[2];
    if (warned > 0 || !isfinite(rew) || !(speed2 <= r->runaway_speed * r->runaway_speed)) {
      rew = 0.0;
      e->diverged = 1;
      done = 1;
    }
    e->ret += rew;
    e->dist = dist;
    e->angle = angle;
    if (done) {
      e->t++;
      e->done = 1;
      return 1;
    }
  }
  return 0;
}

/* ---- what this library was built from: mjvar/kernel/native.py checks it before any call --- */

/* every struct that crosses the ctypes boundary, field by field (X-macros: one list
 * gives the offsets, the counts and the names) */
#define ROBOT_FIELDS(X) \
  X(Robot, nq) X(Robot, nbody) X(Robot, nu) X(Robot, obs_size) X(Robot, torso) \
  X(Robot, s_z) X(Robot, s_linvel) X(Robot, ncontact) X(Robot, nbad) \
  X(Robot, s_contact) X(Robot, bad) X(Robot, jq) X(Robot, jv) X(Robot, jmid) \
  X(Robot, jhalf) X(Robot, has_z) X(Robot, has_pitch) X(Robot, upright_z) \
  X(Robot, pitch_limit) X(Robot, reward_kind) X(Robot, rl_ends_early) \
  X(Robot, alive_bonus) X(Robot, electricity_cost) X(Robot, stall_cost) X(Robot, dt) \
  X(Robot, target_x) X(Robot, target_y) X(Robot, obs_clip) X(Robot, joint_limit) \
  X(Robot, fallen_penalty) X(Robot, limit_cost) X(Robot, excess_cost) X(Robot, heading_cost) \
  X(Robot, velocity_scale) X(Robot, joint_speed_scale) \
  X(Robot, nparts) X(Robot, npart_sites) X(Robot, part_site) X(Robot, has_z0) X(Robot, z0) \
  X(Robot, runaway_speed)
#define SIM_FIELDS(X) \
  X(Sim, data) X(Sim, qpos) X(Sim, qvel) X(Sim, ctrl) X(Sim, sensordata) \
  X(Sim, site_xpos) X(Sim, xmat) X(Sim, warning)
#define CTX_FIELDS(X) \
  X(Ctx, model) X(Ctx, reset) X(Ctx, forward) X(Ctx, step) X(Ctx, step1) X(Ctx, step2) \
  X(Ctx, nsub) X(Ctx, hidden) X(Ctx, norm_mean) X(Ctx, norm_std) X(Ctx, norm_clip) \
  X(Ctx, sigma)
#define RECORDER_FIELDS(X) X(Recorder, ctrl_log) X(Recorder, timing) X(Recorder, physics_s)
#define EPISODE_FIELDS(X) \
  X(Episode, W1) X(Episode, b1) X(Episode, W2) X(Episode, b2) X(Episode, obs_log) \
  X(Episode, rec) X(Episode, z0) X(Episode, dist) X(Episode, angle) \
  X(Episode, ret) X(Episode, t) X(Episode, done) X(Episode, diverged)

#define OFFSET(T, f) (int)offsetof(T, f),
#define ONE(T, f) + 1
#define NAME(T, f) #f ","
#define STRUCT(T, FIELDS) (int)sizeof(T), 0 FIELDS(ONE), FIELDS(OFFSET)
/* per struct: its size, its number of fields, then each field's offset */
static const int layout[] = {
  STRUCT(Robot, ROBOT_FIELDS) STRUCT(Sim, SIM_FIELDS) STRUCT(Ctx, CTX_FIELDS) STRUCT(Recorder, RECORDER_FIELDS)
  STRUCT(Episode, EPISODE_FIELDS)
};
/* the same structs' names and field names: "Robot:nq,nbody,...;Sim:...;" */
static const char layout_names[] = "Robot:" ROBOT_FIELDS(NAME) ";Sim:" SIM_FIELDS(NAME) ";Ctx:" CTX_FIELDS(NAME)
                                   ";Recorder:" RECORDER_FIELDS(NAME) ";Episode:" EPISODE_FIELDS(NAME) ";";

/* copies up to cap entries of the layout table into out; returns its full length */
int mjv_layout(int *out, int cap) {
  int n = (int)(sizeof layout / sizeof layout[0]);
  for (int i = 0; i < n && i < cap; i++) out[i] = layout[i];
  return n;
}

const char *mjv_layout_names(void) { return layout_names; }

/* the array sizes: "MAXJ=32,MAXC=8,MAXP=48," */
const char *mjv_limits(void) { return LIMITS(LIMIT_TEXT); }

/* the reward formulas in kind order, each with its terms: "rl:progress,alive,...;progress:progress;..." */
const char *mjv_reward_kinds(void) { return REWARD_KINDS(KIND_TEXT); }

/* the MuJoCo whose headers this library was compiled with (mjVERSION_HEADER, e.g. 4000001) */
int mjv_mujoco_version(void) { return mjVERSION_HEADER; }

const char *mjv_source_digest(void) { return MJVAR_SOURCE_DIGEST; }
