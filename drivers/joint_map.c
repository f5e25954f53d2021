/* joint_map.c: the joint -> motor map and its checks (see joint_map.h). */
#include "drivers/joint_map.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const joint_names[3] = {"hip yaw", "femur", "knee"};

void JM_Init(jm_map *map)
{
  memset(map, 0, sizeof *map);
  map->models[0] = MOT_AK80_9;
  for (int i = 0; i < MOT_ROBSTRIDE_NMODELS; i++)
    map->models[1 + i] = MOT_ROBSTRIDE_MODELS[i];
  for (int i = 0; i < MOT_DAMIAO_NMODELS; i++)
    map->models[1 + MOT_ROBSTRIDE_NMODELS + i] = MOT_DAMIAO_MODELS[i];
  map->nmodels = JM_BUILTIN_MODELS;
}

const mit_ranges *JM_FindModel(const jm_map *map, const char *name)
{
  for (int i = 0; i < map->nmodels; i++)
    if (strcmp(map->models[i].name, name) == 0)
      return &map->models[i];
  return NULL;
}

int JM_FindBus(const jm_map *map, const char *name)
{
  for (int i = 0; i < map->nbus; i++)
    if (strcmp(map->buses[i].name, name) == 0)
      return i;
  return -1;
}

int JM_AddBus(jm_map *map, const char *name, double bitrate)
{
  const int have = JM_FindBus(map, name);
  if (have >= 0)
    return have;
  if (map->nbus >= JM_MAX_BUSES || strlen(name) >= sizeof map->buses[0].name)
    return -1;
  jm_bus *b = &map->buses[map->nbus];
  snprintf(b->name, sizeof b->name, "%s", name);
  b->bitrate = bitrate;
  return map->nbus++;
}

/* An id motors m and o both answer from (reply_ids, whole ids) into *id:
 * 1, else 0. */
static int shared_reply_id(const jm_motor *m, const jm_motor *o, uint32_t *id)
{
  uint32_t a[8], b[8];
  const int na = m->driver->reply_ids(&m->motor, a, 8), nb = o->driver->reply_ids(&o->motor, b, 8);
  for (int i = 0; i < na; i++)
    for (int j = 0; j < nb; j++)
      if (a[i] == b[j]) {
        *id = a[i];
        return 1;
      }
  return 0;
}

#define FAIL(...) do { if (err_len) snprintf(err, err_len, __VA_ARGS__); return -1; } while (0)

int JM_Check(const jm_map *map, char *err, size_t err_len)
{
  for (int i = 0; i < JM_MOTORS; i++) {
    const jm_motor *m = &map->motors[i];
    const int leg = i / 3 + 1;
    const char *jn = joint_names[i % 3];
    if (!m->present)
      FAIL("leg %d %s (joint %d.%d): missing from the joint map", leg, jn, leg, i % 3 + 1);
    if (m->bus < 0 || m->bus >= map->nbus)
      FAIL("leg %d %s (joint %d.%d): unknown interface", leg, jn, leg, i % 3 + 1);
    if (!m->driver)
      FAIL("leg %d %s (joint %d.%d): no protocol", leg, jn, leg, i % 3 + 1);
    if (m->direction != 1 && m->direction != -1)
      FAIL("leg %d %s (joint %d.%d): direction must be 1 or -1", leg, jn, leg, i % 3 + 1);
    if (!(m->gear_ratio > 0.0) || !isfinite(m->gear_ratio) || !isfinite(m->zero_offset))
      FAIL("leg %d %s (joint %d.%d): gear_ratio must be > 0 and zero_offset finite", leg, jn, leg,
           i % 3 + 1);
    const int shared = m->driver->shared_reply_id;
    const int ext = m->driver->extended_ids;
    for (int k = 0; k < i; k++) {
      const jm_motor *o = &map->motors[k];
      if (o->bus != m->bus || o->driver->extended_ids != ext)
        continue;   /* 11- and 29-bit identifiers never meet */
      if (o->driver != m->driver)
        FAIL("leg %d %s (joint %d.%d) and leg %d %s (joint %d.%d): %s and %s on one bus (%s): their "
             "identifiers overlap (MIT replies on 0x000 are CANopen NMT); give each protocol its "
             "own bus", k / 3 + 1, joint_names[k % 3], k / 3 + 1, k % 3 + 1, leg, jn, leg, i % 3 + 1, o->driver->name,
             m->driver->name, map->buses[m->bus].name);
      if (o->motor.node_id == m->motor.node_id)
        FAIL("leg %d %s (joint %d.%d) and leg %d %s (joint %d.%d): both id %u on %s", k / 3 + 1,
             joint_names[k % 3], k / 3 + 1, k % 3 + 1, leg, jn, leg, i % 3 + 1, m->motor.node_id, map->buses[m->bus].name);
      /* a shared-id reply (MIT) names its motor by the low byte of the id */
      if (shared && (o->motor.node_id & 0xFF) == (m->motor.node_id & 0xFF))
        FAIL("leg %d %s (joint %d.%d) and leg %d %s (joint %d.%d): ids %u and %u on %s share the low "
             "byte the replies carry", k / 3 + 1, joint_names[k % 3], k / 3 + 1, k % 3 + 1, leg, jn, leg, i % 3 + 1,
             o->motor.node_id, m->motor.node_id, map->buses[m->bus].name);
      uint32_t both;
      if (!shared && !m->driver->reply_mask && shared_reply_id(m, o, &both))
        FAIL("leg %d %s (joint %d.%d) and leg %d %s (joint %d.%d): both answer on id %u on %s", k / 3 + 1,
             joint_names[k % 3], k / 3 + 1, k % 3 + 1, leg, jn, leg, i % 3 + 1, both, map->buses[m->bus].name);
    }
    /* no motor listens on an id this one answers from (whole ids: a
     * masked protocol's ids carry the motor in their bits) */
    uint32_t replies[8];
    const int nr = m->driver->reply_mask ? 0 : m->driver->reply_ids(&m->motor, replies, 8);
    for (int r = 0; r < nr; r++)
      for (int k = 0; k < JM_MOTORS; k++) {
        const jm_motor *o = &map->motors[k];
        if (o->present && o->bus == m->bus && o->driver && o->driver->extended_ids == ext &&
            o->motor.node_id == replies[r])
          FAIL("leg %d %s (joint %d.%d): the replies' id %u on %s is also a motor's id", leg, jn, leg,
               i % 3 + 1, replies[r], map->buses[m->bus].name);
      }
    char why[120];
    if (m->driver->check_bitrate && m->driver->check_bitrate(map->buses[m->bus].bitrate, why, sizeof why))
      FAIL("leg %d %s (joint %d.%d) on %s: %s", leg, jn, leg, i % 3 + 1, map->buses[m->bus].name, why);
  }
  for (int b = 0; b < map->nbus; b++)
    if (!(map->buses[b].bitrate > 0.0))
      FAIL("interface %s: bitrate must be > 0", map->buses[b].name);
  return 0;
}

int JM_Budget(const jm_map *map, double rate_hz, double heartbeat_hz, bb_bus *buses)
{
  bb_motor motors[JM_MOTORS];
  for (int i = 0; i < JM_MOTORS; i++) {
    const jm_motor *m = &map->motors[i];
    motors[i].bus = m->bus;
    motors[i].protocol = (bb_protocol)m->driver->budget_protocol;
    motors[i].reply_bytes = m->motor.reply_bytes ? m->motor.reply_bytes : 6;
  }
  for (int b = 0; b < map->nbus; b++) {
    buses[b].name = map->buses[b].name;
    buses[b].bitrate = map->buses[b].bitrate;
  }
  return BB_Compute(motors, JM_MOTORS, rate_hz, heartbeat_hz, buses, map->nbus);
}

int JM_CheckTorqueLimits(const jm_map *map, const double tau_max[JM_MOTORS], char *err,
                         size_t err_len)
{
  static const char *const joint[3] = {"hip yaw", "femur", "knee"};
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &map->motors[m];
    const double drive = jm->driver->max_torque(&jm->motor) * jm->gear_ratio;
    if (tau_max[m] > drive * (1.0 + 1e-12)) {
      snprintf(err, err_len, "leg %d %s (joint %d.%d): tau_max %g N m is above what its %s drive can "
               "apply (%g N m = %g N m x gear ratio %g): a drive that saturates breaks the force "
               "balance", m / 3 + 1, joint[m % 3], m / 3 + 1, m % 3 + 1, tau_max[m], jm->driver->name, drive,
               jm->driver->max_torque(&jm->motor), jm->gear_ratio);
      return m + 1;
    }
  }
  return 0;
}

void JM_ToMotor(const jm_motor *m, const motor_setpoint *j, motor_setpoint *out)
{
  const double d = m->direction, g = m->gear_ratio;
  out->q = d * g * j->q + m->zero_offset;
  out->qd = d * g * j->qd;
  /* gains: joint N m/rad to motor N m/rad (torque / g, angle * g) */
  out->kp = j->kp / (g * g);
  out->kd = j->kd / (g * g);
  out->tau = d * j->tau / g;
}

void JM_ToJoint(const jm_motor *m, const motor_feedback *in, motor_feedback *out)
{
  const double d = m->direction, g = m->gear_ratio;
  *out = *in;
  out->q = (in->q - m->zero_offset) / (d * g);
  out->qd = in->qd / (d * g);
  out->tau = d * in->tau * g;
}

/* The ids one slot (reply_ids or listen_ids) gives for the motors on
 * `bus`, each once, with the driver's mask for each (masks may be NULL). */
static int bus_ids(const jm_map *map, int bus, const int *selected, int listen, uint32_t *ids,
                   uint32_t *masks, int max)
{
  int nids = 0;
  for (int i = 0; i < JM_MOTORS; i++) {
    const jm_motor *m = &map->motors[i];
    if ((selected && !selected[i]) || m->bus != bus)
      continue;
    uint32_t own[8];
    const int n = listen ? m->driver->listen_ids(&m->motor, own, 8)
                         : m->driver->reply_ids(&m->motor, own, 8);
    const uint32_t mask = listen ? m->driver->listen_mask : m->driver->reply_mask;
    if (n < 0)
      return -1;
    for (int j = 0; j < n; j++) {
      int have = 0;
      for (int k = 0; k < nids; k++)
        have |= ids[k] == own[j] && (!masks || masks[k] == mask);
      if (!have) {
        if (nids + 1 > max)
          return -1;
        if (masks)
          masks[nids] = mask;
        ids[nids++] = own[j];
      }
    }
  }
  return nids;
}

void JM_SetpointToJoint(const jm_motor *m, const motor_setpoint *in, motor_setpoint *out)
{
  const double d = m->direction, g = m->gear_ratio;
  out->q = (in->q - m->zero_offset) / (d * g);
  out->qd = in->qd / (d * g);
  out->kp = in->kp * g * g;
  out->kd = in->kd * g * g;
  out->tau = d * in->tau * g;
}

int JM_ReplyIds(const jm_map *map, int bus, const int *selected, uint32_t *ids, uint32_t *masks, int max)
{
  return bus_ids(map, bus, selected, 0, ids, masks, max);
}

int JM_ListenIds(const jm_map *map, int bus, uint32_t *ids, uint32_t *masks, int max)
{
  return bus_ids(map, bus, NULL, 1, ids, masks, max);
}
