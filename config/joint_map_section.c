/*
 * joint_map_section.c: the joint map's sections of the configuration file
 * (can, motor_models, joints): which motor drives each joint, on which
 * interface, with which protocol; read into jm_map and printed back. Each
 * joint's protocol rules (id range, reply length, scaling) are its driver's
 * (motor_driver.check_config).
 */
#include <stdio.h>
#include <string.h>

#include "config/sections.h"

static int can_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  cfg_build *c = vctx;
  if (CY_LastIs(key, "bitrate")) {
    if (CY_Double(ld, v, key, &c->bitrate) != 0)
      return -1;
    return c->bitrate >= 10000.0 && c->bitrate <= 1000000.0
               ? 0 : CY_Fail(ld, v, key, "classic CAN runs at 10 kbit/s to 1 Mbit/s");
  }
  if (CY_LastIs(key, "interfaces")) {
    if (v->type != YAML_SEQUENCE_NODE)
      return CY_Fail(ld, v, key, "expected a list of interface names");
    for (yaml_node_item_t *it = v->data.sequence.items.start; it < v->data.sequence.items.top; it++) {
      yaml_node_t *item = yaml_document_get_node(ld->doc, *it);
      char name[16];
      if (CY_String(ld, item, key, name, sizeof name) != 0)
        return -1;
      if (JM_FindBus(&c->cfg->map, name) >= 0)
        return CY_Fail(ld, item, key, "%s listed twice", name);
      if (JM_AddBus(&c->cfg->map, name, c->bitrate) < 0)
        return CY_Fail(ld, item, key, "more than %d interfaces", JM_MAX_BUSES);
    }
    c->declared = 1;
    return 0;
  }
  if (CY_LastIs(key, "master_id")) {
    int id;
    if (CY_Int(ld, v, key, &id) != 0)
      return -1;
    if (id < 0 || id > 0x7FF)
      return CY_Fail(ld, v, key, "an 11-bit id is 0..2047");
    c->master_id = (unsigned)id;
    c->cfg->map.master_id = (unsigned)id;
    return 0;
  }
  return CY_UnknownKey(ld, v, key);
}

typedef struct {
  mit_ranges r;
  int have[6];
} model_ctx;

static int model_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  model_ctx *c = vctx;
  static const char *const fields[5] = {"p", "v", "kp", "kd", "t"};
  if (CY_LastIs(key, "name")) {
    c->have[5] = 1;
    return CY_String(ld, v, key, c->r.name, sizeof c->r.name);
  }
  for (int i = 0; i < 5; i++) {
    if (!CY_LastIs(key, fields[i]))
      continue;
    double mm[2];
    if (CY_Vector(ld, v, key, mm, 2) != 0)
      return -1;
    if (!(mm[0] < mm[1]))
      return CY_Fail(ld, v, key, "expected [min, max] with min < max");
    double *dst[5][2] = {{&c->r.p_min, &c->r.p_max}, {&c->r.v_min, &c->r.v_max},
                         {&c->r.kp_min, &c->r.kp_max}, {&c->r.kd_min, &c->r.kd_max},
                         {&c->r.t_min, &c->r.t_max}};
    *dst[i][0] = mm[0];
    *dst[i][1] = mm[1];
    c->have[i] = 1;
    return 0;
  }
  return CY_UnknownKey(ld, v, key);
}

/* The defaults of the keys some protocols read (RobStride: host_id; RobStride and Damiao:
 * drive_timeout). */
#define JOINT_HOST_ID 0xFD          /* the vendor's examples' host id */
#define JOINT_DRIVE_TIMEOUT 0.1     /* s: a drive with a watchdog stops 0.1 s after the last command */

typedef struct {
  int leg, joint, id, direction, reply_bytes, host_id, master_id;
  double zero_offset, gear_ratio, rated_torque, counts_per_rad, drive_timeout;
  char interface[16], protocol[16], model[16];
} joint_ctx;

static int joint_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  joint_ctx *c = vctx;
  int *ints[7] = {&c->leg, &c->joint, &c->id, &c->direction, &c->reply_bytes, &c->host_id,
                  &c->master_id};
  static const char *const int_names[7] = {"leg", "joint", "id", "direction", "reply_bytes", "host_id",
                                           "master_id"};
  for (int i = 0; i < 7; i++)
    if (CY_LastIs(key, int_names[i]))
      return CY_Int(ld, v, key, ints[i]);
  double *dbls[5] = {&c->zero_offset, &c->gear_ratio, &c->rated_torque, &c->counts_per_rad,
                     &c->drive_timeout};
  static const char *const dbl_names[5] = {"zero_offset", "gear_ratio", "rated_torque",
                                           "counts_per_rad", "drive_timeout"};
  for (int i = 0; i < 5; i++)
    if (CY_LastIs(key, dbl_names[i]))
      return CY_Double(ld, v, key, dbls[i]);
  if (CY_LastIs(key, "interface")) return CY_String(ld, v, key, c->interface, sizeof c->interface);
  if (CY_LastIs(key, "protocol")) return CY_String(ld, v, key, c->protocol, sizeof c->protocol);
  if (CY_LastIs(key, "model")) return CY_String(ld, v, key, c->model, sizeof c->model);
  return CY_UnknownKey(ld, v, key);
}


int JMSEC_Can(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return CY_ForEachKey(ld, v, key, can_key, b);
}

void JMSEC_ApplyBitrate(cfg_build *b)
{
  jm_map *map = &b->cfg->map;
  for (int i = 0; i < map->nbus; i++)   /* one bitrate for all, whatever the key order */
    map->buses[i].bitrate = b->bitrate;
}

int JMSEC_Models(cy_loader *ld, yaml_node_t *models, const char *key, cfg_build *b)
{
  jm_map *map = &b->cfg->map;
  if (models->type != YAML_SEQUENCE_NODE)
    return CY_Fail(ld, models, key, "expected a list");
  for (yaml_node_item_t *it = models->data.sequence.items.start; it < models->data.sequence.items.top; it++) {
    yaml_node_t *item = yaml_document_get_node(ld->doc, *it);
    model_ctx mc;
    memset(&mc, 0, sizeof mc);
    if (CY_ForEachKey(ld, item, "motor_models[]", model_key, &mc) != 0)
      return -1;
    for (int i = 0; i < 6; i++)
      if (!mc.have[i])
        return CY_Fail(ld, item, "motor_models[]", "needs name, p, v, kp, kd and t");
    if (JM_FindModel(map, mc.r.name))
      return CY_Fail(ld, item, "motor_models[].name", "'%s' defined twice", mc.r.name);
    if (map->nmodels >= JM_MAX_MODELS)
      return CY_Fail(ld, item, "motor_models", "more than %d models", JM_MAX_MODELS - JM_BUILTIN_MODELS);
    map->models[map->nmodels++] = mc.r;
  }
  return 0;
}

/* One entry of joints: read, checked, into its motor's slot. */
static int load_joint(cy_loader *ld, yaml_node_t *item, cfg_build *b)
{
  jm_map *map = &b->cfg->map;
  joint_ctx c;
  memset(&c, 0, sizeof c);
  c.direction = 1;
  c.gear_ratio = 1.0;
  c.reply_bytes = 0;   /* the protocol's own (MIT: 6) */
  c.id = -1;
  c.host_id = JOINT_HOST_ID;
  c.master_id = -1;   /* the bus's (can.master_id) */
  c.drive_timeout = JOINT_DRIVE_TIMEOUT;
  snprintf(c.protocol, sizeof c.protocol, "mit");
  snprintf(c.model, sizeof c.model, "AK80-9");
  if (CY_ForEachKey(ld, item, "joints[]", joint_key, &c) != 0)
    return -1;
  if (c.leg < 1 || c.leg > 6 || c.joint < 1 || c.joint > 3)
    return CY_Fail(ld, item, "joints[]", "each entry needs leg (1..6) and joint (1..3)");
  jm_motor *m = &map->motors[3 * (c.leg - 1) + (c.joint - 1)];
  if (m->present)
    return CY_Fail(ld, item, "joints[]", "leg %d joint %d listed twice (first at line %d)",
                   c.leg, c.joint, m->line);
  if (!c.interface[0])
    return CY_Fail(ld, item, "joints[].interface", "missing (the CAN interface, e.g. can0)");
  m->driver = MOT_FindDriver(c.protocol);
  if (!m->driver)
    return CY_Fail(ld, item, "joints[].protocol", "'%s' is not %s", c.protocol, MOT_DriverNames());
  if (c.direction != 1 && c.direction != -1)
    return CY_Fail(ld, item, "joints[].direction", "must be 1 or -1");
  if (!(c.gear_ratio > 0.0))
    return CY_Fail(ld, item, "joints[].gear_ratio", "must be > 0");
  m->bus = b->declared ? JM_FindBus(map, c.interface) : JM_AddBus(map, c.interface, b->bitrate);
  if (m->bus < 0)
    return CY_Fail(ld, item, "joints[].interface",
                   b->declared ? "'%s' is not in can.interfaces" : "'%s': more than 16 interfaces",
                   c.interface);
  m->present = 1;
  m->line = (int)item->start_mark.line + 1;
  m->direction = c.direction;
  m->zero_offset = c.zero_offset;
  m->gear_ratio = c.gear_ratio;
  m->motor.node_id = (uint32_t)c.id;
  /* a joint's own (Damiao: each drive answers on its own), else the bus's;
   * out of range: the driver says so */
  m->motor.master_id = c.master_id < 0 ? b->master_id : c.master_id > 0x7FF ? 0x800u : (uint32_t)c.master_id;
  m->motor.reply_bytes = c.reply_bytes;
  m->motor.rated_torque = c.rated_torque;
  m->motor.counts_per_rad = c.counts_per_rad;
  m->motor.host_id = c.host_id < 0 ? 0x100u : (uint32_t)c.host_id;   /* out of range: the driver says so */
  m->motor.drive_timeout = c.drive_timeout;
  const mit_ranges *r = JM_FindModel(map, c.model);
  if (!r)
    return CY_Fail(ld, item, "joints[].model", "unknown motor model '%s'", c.model);
  m->motor.mit = *r;
  char why[160];
  const char *bad = m->driver->check_config(&m->motor, why, sizeof why);
  if (bad) {
    char where[48];
    snprintf(where, sizeof where, bad[0] ? "joints[].%s" : "joints[]", bad);
    return CY_Fail(ld, item, where, "%s", why);
  }
  return 0;
}

int JMSEC_Joints(cy_loader *ld, yaml_node_t *joints, const char *key, cfg_build *b)
{
  if (joints->type != YAML_SEQUENCE_NODE)
    return CY_Fail(ld, joints, key, "expected a list of 18 motors");
  for (yaml_node_item_t *it = joints->data.sequence.items.start; it < joints->data.sequence.items.top; it++)
    if (load_joint(ld, yaml_document_get_node(ld->doc, *it), b) != 0)
      return -1;
  char why[256];
  if (JM_Check(&b->cfg->map, why, sizeof why) != 0)
    return CY_Fail(ld, joints, key, "%s", why);
  b->cfg->have_joint_map = 1;
  return 0;
}

static void pair(FILE *out, const char *name, double min, double max)
{
  fprintf(out, ", %s: [", name);
  CY_PrintNumber(out, min);
  fputs(", ", out);
  CY_PrintNumber(out, max);
  fputc(']', out);
}

void JMSEC_Print(const hf_config *cfg, FILE *out)
{
  const jm_map *map = &cfg->map;
  if (!cfg->have_joint_map)
    return;
  fputs("can:\n  bitrate: ", out);
  CY_PrintNumber(out, map->nbus ? map->buses[0].bitrate : 1e6);
  fprintf(out, "\n  master_id: %u\n  interfaces: [", map->master_id);
  for (int i = 0; i < map->nbus; i++)
    fprintf(out, "%s%s", i ? ", " : "", map->buses[i].name);
  fputs("]\n", out);
  if (map->nmodels > JM_BUILTIN_MODELS) {
    fputs("motor_models:\n", out);
    for (int i = JM_BUILTIN_MODELS; i < map->nmodels; i++) {
      const mit_ranges *r = &map->models[i];
      fprintf(out, "  - {name: \"%s\"", r->name);
      pair(out, "p", r->p_min, r->p_max);
      pair(out, "v", r->v_min, r->v_max);
      pair(out, "kp", r->kp_min, r->kp_max);
      pair(out, "kd", r->kd_min, r->kd_max);
      pair(out, "t", r->t_min, r->t_max);
      fputs("}\n", out);
    }
  }
  fputs("joints:\n", out);
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &map->motors[m];
    fprintf(out, "  - {leg: %d, joint: %d, interface: %s, id: %u, protocol: %s, model: \"%s\", "
            "direction: %d, zero_offset: ", m / 3 + 1, m % 3 + 1,
            map->buses[jm->bus].name, jm->motor.node_id, jm->driver->name, jm->motor.mit.name,
            jm->direction);
    CY_PrintNumber(out, jm->zero_offset);
    fputs(", gear_ratio: ", out);
    CY_PrintNumber(out, jm->gear_ratio);
    if (jm->motor.rated_torque > 0) {
      fputs(", rated_torque: ", out);
      CY_PrintNumber(out, jm->motor.rated_torque);
    }
    if (jm->motor.counts_per_rad > 0) {
      fputs(", counts_per_rad: ", out);
      CY_PrintNumber(out, jm->motor.counts_per_rad);
    }
    if (jm->motor.reply_bytes)
      fprintf(out, ", reply_bytes: %d", jm->motor.reply_bytes);
    if (jm->motor.master_id != map->master_id)
      fprintf(out, ", master_id: %u", jm->motor.master_id);
    if (jm->motor.host_id != JOINT_HOST_ID)
      fprintf(out, ", host_id: %u", jm->motor.host_id);
    if (jm->motor.drive_timeout != JOINT_DRIVE_TIMEOUT) {
      fputs(", drive_timeout: ", out);
      CY_PrintNumber(out, jm->motor.drive_timeout);
    }
    fputs("}\n", out);
  }
}
