/*
 * sim_world.c: the robot in MuJoCo (see sim_world.h).
 */
#include "sim_replay/sim_world.h"

#include <math.h>
#include <mujoco/mujoco.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct sim_world {
  mjModel *m;
  mjData *d;
  int torso;                          /* body id */
  int qpos[HF_LEGS][HF_JOINTS];       /* address of each joint in qpos */
  int dof[HF_LEGS][HF_JOINTS];        /* ... and in qvel */
  int foot[HF_LEGS];                  /* geom ids */
  int ground;
};

sim_world *SW_Create(const hf_robot *robot, const smd_params *p, char *err, size_t err_len)
{
  static char xml[1 << 16];
  if (SMD_Write(robot, p, xml, sizeof xml) >= (int)sizeof xml) {
    snprintf(err, err_len, "model: MJCF longer than %zu bytes", sizeof xml);
    return NULL;
  }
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
  sim_world *w = calloc(1, sizeof *w);
  if (!w) {
    mj_deleteModel(m);
    snprintf(err, err_len, "out of memory");
    return NULL;
  }
  w->m = m;
  w->d = mj_makeData(m);
  w->torso = mj_name2id(m, mjOBJ_BODY, "torso");
  w->ground = mj_name2id(m, mjOBJ_GEOM, "ground");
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

void SW_Destroy(sim_world *w)
{
  if (!w)
    return;
  if (w->d)
    mj_deleteData(w->d);
  mj_deleteModel(w->m);
  free(w);
}

void SW_Place(sim_world *w, const double pos[3], double heading, const double q[HF_LEGS][HF_JOINTS])
{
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
}

void SW_Step(sim_world *w, const double tau[HF_LEGS][HF_JOINTS])
{
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < HF_JOINTS; i++)
      w->d->qfrc_applied[w->dof[j][i]] = tau[j][i];
  mj_step(w->m, w->d);
}

double SW_Time(const sim_world *w) { return w->d->time; }
double SW_Timestep(const sim_world *w) { return w->m->opt.timestep; }

void SW_Joints(const sim_world *w, double q[HF_LEGS][HF_JOINTS], double qd[HF_LEGS][HF_JOINTS])
{
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < HF_JOINTS; i++) {
      q[j][i] = w->d->qpos[w->qpos[j][i]];
      qd[j][i] = w->d->qvel[w->dof[j][i]];
    }
}

void SW_Body(const sim_world *w, double pos[3], double quat[4], double vel[3], double omega[3])
{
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

void SW_Feet(const sim_world *w, double feet[HF_LEGS][3], double force[HF_LEGS][3])
{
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

void SW_FootSlip(const sim_world *w, double slip[HF_LEGS][3])
{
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

int SW_BodyTouches(const sim_world *w, char *what, size_t len)
{
  for (int c = 0; c < w->d->ncon; c++) {
    const mjContact *con = &w->d->contact[c];
    int foot = 0;
    for (int j = 0; j < HF_LEGS; j++)
      foot |= con->geom[0] == w->foot[j] || con->geom[1] == w->foot[j];
    if (foot)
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

void SW_Push(sim_world *w, const double force[3])
{
  for (int k = 0; k < 3; k++)
    w->d->xfrc_applied[6 * w->torso + k] = force[k];
}
