/*
 * mujoco_world.c: the robot in MuJoCo (see mujoco_world.h), here or at the
 * other end of a world link (physics_link.h): then every report is the
 * snapshot the last PLACE or STEP answered.
 */
#include "sim_replay/sim/mujoco_world.h"

#include <errno.h>
#include <math.h>
#include <mujoco/mujoco.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* how long a remote world may take to answer: the far end is fast (a step
 * is 14 us natively), but the guest of tests/vm stalls for up to about a
 * second now and then (tests/lib/hftest/timing.py) */
#define SW_REPLY_TIMEOUT_MS 30000

struct mujoco_world {
  int link;                           /* the world link's fd, or -1: MuJoCo here */
  uint64_t session;                   /* remote: this client's, in every snapshot */
  wl_snapshot snap;                   /* remote: the last answer */
  double push[3];                     /* remote: sent with each STEP */
  char error[256];                    /* remote: why the link failed ("" while it works) */
  mjModel *m;
  mjData *d;
  int torso;                          /* body id */
  int qpos[HF_LEGS][HF_JOINTS];       /* address of each joint in qpos */
  int dof[HF_LEGS][HF_JOINTS];        /* ... and in qvel */
  int foot[HF_LEGS];                  /* geom ids */
  int ground;
  int belly;                          /* geom id: resting on it is no fall */
};

/* The model's MJCF in xml; 0, or -1 with the reason. */
static int model_xml(const hf_robot *robot, const smd_params *p, char *xml, size_t len, char *err,
                     size_t err_len)
{
  if (SMD_Write(robot, p, xml, len) >= (int)len) {
    snprintf(err, err_len, "model: MJCF longer than %zu bytes", len);
    return -1;
  }
  return 0;
}

mujoco_world *SW_Create(const hf_robot *robot, const smd_params *p, char *err, size_t err_len)
{
  static char xml[1 << 16];
  if (model_xml(robot, p, xml, sizeof xml, err, err_len) != 0)
    return NULL;
  return SW_CreateFromXML(xml, err, err_len);
}

mujoco_world *SW_CreateFromXML(const char *xml, char *err, size_t err_len)
{
  char why[1024] = "";
  mjSpec *spec = mj_parseXMLString(xml, NULL, why, sizeof why);
  if (!spec) {
    snprintf(err, err_len, "MuJoCo: %s", why);
    return NULL;
  }
  mjModel *m = mj_compile(spec, NULL);
  mj_deleteSpec(spec);
  if (!m) {
    snprintf(err, err_len, "MuJoCo: the model does not compile");
    return NULL;
  }
  mujoco_world *w = calloc(1, sizeof *w);
  if (!w) {
    mj_deleteModel(m);
    snprintf(err, err_len, "out of memory");
    return NULL;
  }
  w->link = -1;
  w->m = m;
  w->d = mj_makeData(m);
  w->torso = mj_name2id(m, mjOBJ_BODY, "torso");
  w->ground = mj_name2id(m, mjOBJ_GEOM, "ground");
  w->belly = mj_name2id(m, mjOBJ_GEOM, "belly");
  if (!w->d || w->torso < 0 || w->ground < 0) {
    snprintf(err, err_len, "MuJoCo: %s", w->d ? "the model lacks its torso or ground" : "out of memory");
    SW_Destroy(w);
    return NULL;
  }
  for (int j = 0; j < HF_LEGS; j++) {
    char name[16];
    for (int i = 0; i < HF_JOINTS; i++) {
      snprintf(name, sizeof name, "q%d%d", j + 1, i + 1);
      const int id = mj_name2id(m, mjOBJ_JOINT, name);
      if (id < 0) {
        snprintf(err, err_len, "MuJoCo: the model lacks joint %s", name);
        SW_Destroy(w);
        return NULL;
      }
      w->qpos[j][i] = m->jnt_qposadr[id];
      w->dof[j][i] = m->jnt_dofadr[id];
    }
    snprintf(name, sizeof name, "foot%d", j + 1);
    w->foot[j] = mj_name2id(m, mjOBJ_GEOM, name);
  }
  return w;
}

/* Sends one request and takes the snapshot that answers it. 0, or -1 with
 * the reason in w->error (and every later request refused). */
static int ask(mujoco_world *w, uint32_t type, const void *payload, size_t len)
{
  if (w->error[0])
    return -1;
  static char reply[WL_MAX_PAYLOAD];
  uint32_t rtype = 0;
  size_t rlen = 0;
  int r = WL_Send(w->link, type, payload, len);
  do {   /* an earlier session's answers (snapshots, errors) are passed over */
    if (r == 0)
      r = WL_Receive(w->link, &rtype, reply, sizeof reply - 1, &rlen, SW_REPLY_TIMEOUT_MS);
  } while (r == 0 && (rtype == WL_SNAPSHOT || rtype == WL_ERROR) && rlen >= sizeof w->session &&
           memcmp(reply, &w->session, sizeof w->session) != 0);
  if (r != 0) {
    snprintf(w->error, sizeof w->error, "the world link: %s",
             r == -ETIMEDOUT ? "no answer in 30 s" : r == -EPIPE ? "closed by the world" : strerror(-r));
    return -1;
  }
  if (rtype == WL_ERROR && rlen >= sizeof w->session) {
    reply[rlen] = '\0';
    snprintf(w->error, sizeof w->error, "the world: %.200s", reply + sizeof w->session);
    return -1;
  }
  if (rtype != WL_SNAPSHOT || rlen != sizeof w->snap) {
    snprintf(w->error, sizeof w->error, "the world link: a message of type %u and %zu bytes where a "
             "snapshot of %zu was due", rtype, rlen, sizeof w->snap);
    return -1;
  }
  memcpy(&w->snap, reply, sizeof w->snap);
  return 0;
}

mujoco_world *SW_Connect(const char *path, const hf_robot *robot, const smd_params *p, char *err,
                      size_t err_len)
{
  static char msg[sizeof(wl_hello) + (1 << 16)];
  mujoco_world *w = calloc(1, sizeof *w);
  if (!w) {
    snprintf(err, err_len, "out of memory");
    return NULL;
  }
  struct timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  w->session = ((uint64_t)getpid() << 32) ^ ((uint64_t)now.tv_sec << 20) ^ (uint64_t)now.tv_nsec;
  const wl_hello hello = {WL_VERSION, (uint32_t)sizeof(wl_snapshot), w->session};
  memcpy(msg, &hello, sizeof hello);
  if (model_xml(robot, p, msg + sizeof hello, sizeof msg - sizeof hello, err, err_len) != 0) {
    free(w);
    return NULL;
  }
  char why[200];
  w->link = WL_Open(path, why, sizeof why);
  if (w->link < 0) {
    snprintf(err, err_len, "the world link: %s", why);
    free(w);
    return NULL;
  }
  if (ask(w, WL_CREATE, msg, sizeof hello + strlen(msg + sizeof hello) + 1) != 0) {
    snprintf(err, err_len, "%s: %s", path, w->error);
    SW_Destroy(w);
    return NULL;
  }
  return w;
}

const char *SW_Error(const mujoco_world *w)
{
  return w->error;
}

void SW_Destroy(mujoco_world *w)
{
  if (!w)
    return;
  if (w->link >= 0)
    close(w->link);
  if (w->d)
    mj_deleteData(w->d);
  if (w->m)
    mj_deleteModel(w->m);
  free(w);
}

int SW_Place(mujoco_world *w, const double pos[3], double heading, const double q[HF_LEGS][HF_JOINTS])
{
  if (w->link >= 0) {
    wl_place pl;
    memcpy(pl.pos, pos, sizeof pl.pos);
    pl.heading = heading;
    memcpy(pl.q, q, sizeof pl.q);
    return ask(w, WL_PLACE, &pl, sizeof pl);
  }
  mj_resetData(w->m, w->d);
  const int a = w->m->jnt_qposadr[w->m->body_jntadr[w->torso]];
  w->d->qpos[a + 0] = pos[0];
  w->d->qpos[a + 1] = pos[1];
  w->d->qpos[a + 2] = pos[2];
  w->d->qpos[a + 3] = cos(heading / 2);
  w->d->qpos[a + 4] = 0;
  w->d->qpos[a + 5] = 0;
  w->d->qpos[a + 6] = sin(heading / 2);
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < HF_JOINTS; i++)
      w->d->qpos[w->qpos[j][i]] = q[j][i];
  mj_forward(w->m, w->d);
  return 0;
}

int SW_Step(mujoco_world *w, const double tau[HF_LEGS][HF_JOINTS])
{
  if (w->link >= 0) {
    wl_step st;
    memcpy(st.tau, tau, sizeof st.tau);
    memcpy(st.push, w->push, sizeof st.push);
    return ask(w, WL_STEP, &st, sizeof st);
  }
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < HF_JOINTS; i++)
      w->d->qfrc_applied[w->dof[j][i]] = tau[j][i];
  mj_step(w->m, w->d);
  return 0;
}

double SW_Time(const mujoco_world *w) { return w->link >= 0 ? w->snap.time : w->d->time; }
double SW_Timestep(const mujoco_world *w) { return w->link >= 0 ? w->snap.timestep : w->m->opt.timestep; }

void SW_Joints(const mujoco_world *w, double q[HF_LEGS][HF_JOINTS], double qd[HF_LEGS][HF_JOINTS])
{
  if (w->link >= 0) {
    memcpy(q, w->snap.q, sizeof w->snap.q);
    memcpy(qd, w->snap.qd, sizeof w->snap.qd);
    return;
  }
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < HF_JOINTS; i++) {
      q[j][i] = w->d->qpos[w->qpos[j][i]];
      qd[j][i] = w->d->qvel[w->dof[j][i]];
    }
}

void SW_Body(const mujoco_world *w, double pos[3], double quat[4], double vel[3], double omega[3])
{
  if (w->link >= 0) {
    memcpy(pos, w->snap.pos, sizeof w->snap.pos);
    memcpy(quat, w->snap.quat, sizeof w->snap.quat);
    memcpy(vel, w->snap.vel, sizeof w->snap.vel);
    memcpy(omega, w->snap.omega, sizeof w->snap.omega);
    return;
  }
  const int a = w->m->jnt_qposadr[w->m->body_jntadr[w->torso]];
  const int v = w->m->jnt_dofadr[w->m->body_jntadr[w->torso]];
  for (int k = 0; k < 3; k++)
    pos[k] = w->d->qpos[a + k];
  for (int k = 0; k < 4; k++)
    quat[k] = w->d->qpos[a + 3 + k];
  /* the free joint's velocity: linear in the world, angular in the body */
  double local[3] = {w->d->qvel[v + 3], w->d->qvel[v + 4], w->d->qvel[v + 5]};
  double R[9];
  mju_quat2Mat(R, quat);
  for (int k = 0; k < 3; k++) {
    vel[k] = w->d->qvel[v + k];
    omega[k] = R[3 * k] * local[0] + R[3 * k + 1] * local[1] + R[3 * k + 2] * local[2];
  }
}

void SW_Feet(const mujoco_world *w, double feet[HF_LEGS][3], double force[HF_LEGS][3])
{
  if (w->link >= 0) {
    memcpy(feet, w->snap.feet, sizeof w->snap.feet);
    memcpy(force, w->snap.force, sizeof w->snap.force);
    return;
  }
  for (int j = 0; j < HF_LEGS; j++)
    for (int k = 0; k < 3; k++) {
      feet[j][k] = w->d->geom_xpos[3 * w->foot[j] + k];
      force[j][k] = 0.0;
    }
  for (int c = 0; c < w->d->ncon; c++) {
    const mjContact *con = &w->d->contact[c];
    int leg = -1, sign = 1;
    for (int j = 0; j < HF_LEGS; j++) {
      if (con->geom[0] == w->foot[j]) { leg = j; sign = -1; }   /* normal from the foot */
      if (con->geom[1] == w->foot[j]) { leg = j; sign = 1; }    /* normal into the foot */
    }
    if (leg < 0)
      continue;
    mjtNum f[6];
    mj_contactForce(w->m, w->d, c, f);   /* contact frame: normal, then tangents */
    for (int k = 0; k < 3; k++)
      force[leg][k] += sign * (con->frame[k] * f[0] + con->frame[3 + k] * f[1] + con->frame[6 + k] * f[2]);
  }
}

void SW_FootSlip(const mujoco_world *w, double slip[HF_LEGS][3])
{
  if (w->link >= 0) {
    memcpy(slip, w->snap.slip, sizeof w->snap.slip);
    return;
  }
  for (int j = 0; j < HF_LEGS; j++) {
    mjtNum v[6];   /* rotation, then translation, world frame, at the geom's centre */
    mj_objectVelocity(w->m, w->d, mjOBJ_GEOM, w->foot[j], v, 0);
    const mjtNum r = w->m->geom_size[3 * w->foot[j]];
    /* the lowest point: -r z; its velocity v + omega x (-r z) */
    slip[j][0] = v[3] + (-r) * v[1];
    slip[j][1] = v[4] - (-r) * v[0];
    slip[j][2] = v[5];
  }
}

int SW_BodyTouches(const mujoco_world *w, char *what, size_t len)
{
  if (w->link >= 0) {
    if (w->snap.touches)
      snprintf(what, len, "%.*s", (int)sizeof w->snap.what, w->snap.what);
    return w->snap.touches != 0;
  }
  for (int c = 0; c < w->d->ncon; c++) {
    const mjContact *con = &w->d->contact[c];
    int foot = 0;
    for (int j = 0; j < HF_LEGS; j++)
      foot |= con->geom[0] == w->foot[j] || con->geom[1] == w->foot[j];
    /* a foot, or the belly the robot rests on (a fall onto it leaves the
     * body below half its planned height: sim_metrics' own judge) */
    if (foot || con->geom[0] == w->belly || con->geom[1] == w->belly)
      continue;
    const int other = con->geom[0] == w->ground ? con->geom[1] : con->geom[0];
    const int body = w->m->geom_bodyid[other];
    const char *name = mj_id2name(w->m, mjOBJ_BODY, body);
    snprintf(what, len, "%s at (%.3f, %.3f, %.3f) m", name ? name : "a body", con->pos[0], con->pos[1],
             con->pos[2]);
    return 1;
  }
  return 0;
}

void SW_Push(mujoco_world *w, const double force[3])
{
  if (w->link >= 0) {
    memcpy(w->push, force, sizeof w->push);
    return;
  }
  for (int k = 0; k < 3; k++)
    w->d->xfrc_applied[6 * w->torso + k] = force[k];
}

void SW_Snapshot(const mujoco_world *w, wl_snapshot *s)
{
  memset(s, 0, sizeof *s);
  s->time = SW_Time(w);
  s->timestep = SW_Timestep(w);
  SW_Joints(w, s->q, s->qd);
  SW_Body(w, s->pos, s->quat, s->vel, s->omega);
  SW_Feet(w, s->feet, s->force);
  SW_FootSlip(w, s->slip);
  s->touches = SW_BodyTouches(w, s->what, sizeof s->what);
}
