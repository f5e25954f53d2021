/* robot_config.c: YAML robot model loader on libyaml's document API. */
#include "config/robot_config.h"

#include "drivers/joint_map.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

#ifndef HEXFORCE_DEFAULT_ROBOT
#define HEXFORCE_DEFAULT_ROBOT "/etc/hexforce/paper-hexapod.yaml"
#endif

const char *RCFG_DefaultPath(void)
{
  return HEXFORCE_DEFAULT_ROBOT;
}

typedef struct {
  yaml_document_t *doc;
  const char *name;
  char *err;
  size_t err_len;
} loader;

static int fail_at(loader *ld, const yaml_node_t *node, const char *key, const char *fmt, ...)
{
  char msg[256];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  snprintf(ld->err, ld->err_len, "%s:%lu: %s: %s", ld->name,
           node ? (unsigned long)node->start_mark.line + 1 : 0ul, key, msg);
  return -1;
}

static const char *scalar(const yaml_node_t *n)
{
  return n && n->type == YAML_SCALAR_NODE ? (const char *)n->data.scalar.value : NULL;
}

static int get_double(loader *ld, yaml_node_t *n, const char *key, double *out)
{
  const char *s = scalar(n);
  if (!s)
    return fail_at(ld, n, key, "expected a number");
  char *end;
  errno = 0;
  const double v = strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v))
    return fail_at(ld, n, key, "'%s' is not a finite number", s);
  *out = v;
  return 0;
}

static int get_int(loader *ld, yaml_node_t *n, const char *key, int *out)
{
  const char *s = scalar(n);
  if (!s)
    return fail_at(ld, n, key, "expected an integer");
  char *end;
  errno = 0;
  const long v = strtol(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE || v < -1000000 || v > 1000000)
    return fail_at(ld, n, key, "'%s' is not an integer", s);
  *out = (int)v;
  return 0;
}

/* A sequence of exactly `count` numbers. */
static int get_vector(loader *ld, yaml_node_t *n, const char *key, double *out, int count)
{
  if (!n || n->type != YAML_SEQUENCE_NODE)
    return fail_at(ld, n, key, "expected a list of %d numbers", count);
  const int have = (int)(n->data.sequence.items.top - n->data.sequence.items.start);
  if (have != count)
    return fail_at(ld, n, key, "expected %d numbers, got %d", count, have);
  for (int i = 0; i < count; i++) {
    yaml_node_t *item = yaml_document_get_node(ld->doc, n->data.sequence.items.start[i]);
    if (get_double(ld, item, key, &out[i]) != 0)
      return -1;
  }
  return 0;
}

typedef int (*key_handler)(loader *ld, yaml_node_t *value, const char *key, void *ctx);

/* Calls handler for every key of a mapping; duplicate keys are errors. */
static int for_each_key(loader *ld, yaml_node_t *map, const char *where, key_handler handler,
                        void *ctx)
{
  if (!map || map->type != YAML_MAPPING_NODE)
    return fail_at(ld, map, where, "expected a mapping");
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(ld->doc, p->key);
    yaml_node_t *v = yaml_document_get_node(ld->doc, p->value);
    const char *ks = scalar(k);
    if (!ks || !*ks || strchr(ks, '.'))
      return fail_at(ld, k, where, "keys must be plain names (no dots)");
    for (yaml_node_pair_t *q = map->data.mapping.pairs.start; q < p; q++) {
      const char *prev = scalar(yaml_document_get_node(ld->doc, q->key));
      if (prev && strcmp(prev, ks) == 0)
        return fail_at(ld, k, ks, "duplicate key in %s", where);
    }
    char full[128];
    snprintf(full, sizeof full, "%s%s%s", where, *where ? "." : "", ks);
    if (handler(ld, v, full, ctx) != 0)
      return -1;
  }
  return 0;
}

static int last_is(const char *key, const char *name)
{
  const char *dot = strrchr(key, '.');
  return strcmp(dot ? dot + 1 : key, name) == 0;
}

#define UNKNOWN_KEY(ld, node, key) fail_at((ld), (node), (key), "unknown key")

typedef struct {
  hf_robot *robot;
  double a, b;
  int have_a, have_b;
} top_ctx;

static int body_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  top_ctx *c = vctx;
  if (last_is(key, "a")) {
    if (get_double(ld, v, key, &c->a) != 0)
      return -1;
    if (c->a <= 0.0)
      return fail_at(ld, v, key, "must be > 0");
    c->have_a = 1;
    return 0;
  }
  if (last_is(key, "b")) {
    if (get_double(ld, v, key, &c->b) != 0)
      return -1;
    if (c->b <= 0.0)
      return fail_at(ld, v, key, "must be > 0");
    c->have_b = 1;
    return 0;
  }
  return UNKNOWN_KEY(ld, v, key);
}

/* Joint limits and torque limits, shared by `leg` (all legs) and `legs`. */
static int leg_limit_key(loader *ld, yaml_node_t *v, const char *key, hf_leg_model *legs,
                         int nlegs)
{
  double vec[3];
  int which;
  if (last_is(key, "joint_min")) which = 0;
  else if (last_is(key, "joint_max")) which = 1;
  else if (last_is(key, "tau_max")) which = 2;
  else return 1;   /* not a limit key */
  if (get_vector(ld, v, key, vec, 3) != 0)
    return -1;
  for (int j = 0; j < nlegs; j++)
    for (int i = 0; i < 3; i++) {
      if (which == 0) legs[j].q_min[i] = vec[i];
      if (which == 1) legs[j].q_max[i] = vec[i];
      if (which == 2) legs[j].tau_max[i] = vec[i];
    }
  if (which == 2)
    for (int i = 0; i < 3; i++)
      if (vec[i] <= 0.0)
        return fail_at(ld, v, key, "torque limits must be > 0");
  return 0;
}

static int leg_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = ((top_ctx *)vctx)->robot;
  const int lim = leg_limit_key(ld, v, key, r->leg, HF_LEGS);
  if (lim <= 0)
    return lim;
  double *dst = NULL;
  if (last_is(key, "l1")) dst = &r->l1;
  else if (last_is(key, "l2")) dst = &r->l2;
  else if (last_is(key, "l3")) dst = &r->l3;
  else if (last_is(key, "femur_mass")) dst = &r->femur_mass;
  else if (last_is(key, "tibia_mass")) dst = &r->tibia_mass;
  if (dst) {
    if (get_double(ld, v, key, dst) != 0)
      return -1;
    const int may_be_zero = dst == &r->l1 || dst == &r->femur_mass || dst == &r->tibia_mass;
    if (may_be_zero ? *dst < 0.0 : *dst <= 0.0)
      return fail_at(ld, v, key, "must be %s", may_be_zero ? ">= 0" : "> 0");
    return 0;
  }
  if (last_is(key, "knee")) {
    const char *s = scalar(v);
    if (s && strcmp(s, "up") == 0) r->knee_up = 1;
    else if (s && strcmp(s, "down") == 0) r->knee_up = 0;
    else return fail_at(ld, v, key, "expected 'up' or 'down'");
    return 0;
  }
  return UNKNOWN_KEY(ld, v, key);
}

typedef struct {
  hf_robot *robot;
  hf_leg_model model;
  int leg;         /* 1..6, 0 until given */
  int have_hip, have_yaw;
  yaml_node_t *node;
} one_leg_ctx;

static int one_leg_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  one_leg_ctx *c = vctx;
  const int lim = leg_limit_key(ld, v, key, &c->model, 1);
  if (lim <= 0)
    return lim;
  if (last_is(key, "leg")) {
    if (get_int(ld, v, key, &c->leg) != 0)
      return -1;
    if (c->leg < 1 || c->leg > HF_LEGS)
      return fail_at(ld, v, key, "leg numbers are 1..6 (got %d)", c->leg);
    return 0;
  }
  if (last_is(key, "hip")) {
    c->have_hip = 1;
    return get_vector(ld, v, key, c->model.hip, 3);
  }
  if (last_is(key, "yaw")) {
    c->have_yaw = 1;
    if (get_double(ld, v, key, &c->model.yaw) != 0)
      return -1;
    return fabs(c->model.yaw) <= HF_PI ? 0 : fail_at(ld, v, key, "must be in [-pi, pi] rad");
  }
  return UNKNOWN_KEY(ld, v, key);
}

static int legs_list(loader *ld, yaml_node_t *v, const char *key, hf_robot *r)
{
  if (v->type != YAML_SEQUENCE_NODE)
    return fail_at(ld, v, key, "expected a list of per-leg entries");
  unsigned seen = 0;
  for (yaml_node_item_t *it = v->data.sequence.items.start; it < v->data.sequence.items.top; it++) {
    yaml_node_t *item = yaml_document_get_node(ld->doc, *it);
    one_leg_ctx c;
    memset(&c, 0, sizeof c);
    c.robot = r;
    c.node = item;
    /* start from that leg's current model once we know which leg it is:
     * read "leg" first */
    if (item->type == YAML_MAPPING_NODE)
      for (yaml_node_pair_t *p = item->data.mapping.pairs.start; p < item->data.mapping.pairs.top; p++) {
        const char *ks = scalar(yaml_document_get_node(ld->doc, p->key));
        if (ks && strcmp(ks, "leg") == 0 &&
            one_leg_key(ld, yaml_document_get_node(ld->doc, p->value), "legs[].leg", &c) != 0)
          return -1;
      }
    if (c.leg == 0)
      return fail_at(ld, item, key, "each entry needs 'leg: N' (1..6)");
    if (seen & (1u << c.leg))
      return fail_at(ld, item, key, "leg %d listed twice", c.leg);
    seen |= 1u << c.leg;
    c.model = r->leg[c.leg - 1];
    char where[32];
    snprintf(where, sizeof where, "legs[%d]", c.leg);
    if (for_each_key(ld, item, where, one_leg_key, &c) != 0)
      return -1;
    if (c.have_hip && !c.have_yaw)
      c.model.yaw = atan2(c.model.hip[1], c.model.hip[0]);
    r->leg[c.leg - 1] = c.model;
  }
  return 0;
}

static int contact_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = ((top_ctx *)vctx)->robot;
  if (last_is(key, "mu")) {
    if (get_double(ld, v, key, &r->mu) != 0)
      return -1;
    return r->mu > 0.0 ? 0 : fail_at(ld, v, key, "must be > 0");
  }
  if (last_is(key, "pyramid_facets")) {
    if (get_int(ld, v, key, &r->pyramid_facets) != 0)
      return -1;
    if (r->pyramid_facets < HF_MIN_FACETS || r->pyramid_facets > HF_MAX_FACETS)
      return fail_at(ld, v, key, "must be %d..%d", HF_MIN_FACETS, HF_MAX_FACETS);
    return 0;
  }
  if (last_is(key, "fz_max")) {
    const char *s = scalar(v);
    /* YAML's null spellings (null, Null, NULL, ~, empty), and "none" */
    if (s && (strcmp(s, "null") == 0 || strcmp(s, "Null") == 0 || strcmp(s, "NULL") == 0 ||
              strcmp(s, "~") == 0 || strcmp(s, "none") == 0 || !*s)) {
      r->fz_max = 0.0;
      return 0;
    }
    if (get_double(ld, v, key, &r->fz_max) != 0)
      return -1;
    return r->fz_max > 0.0 ? 0 : fail_at(ld, v, key, "must be > 0 (or null for none)");
  }
  return UNKNOWN_KEY(ld, v, key);
}

static int objective_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = ((top_ctx *)vctx)->robot;
  if (last_is(key, "weights")) {
    const char *s = scalar(v);
    if (s && strcmp(s, "identity") == 0) r->weights = HF_WEIGHTS_IDENTITY;
    else if (s && strcmp(s, "torque") == 0) r->weights = HF_WEIGHTS_TORQUE;
    else return fail_at(ld, v, key, "expected 'identity' or 'torque'");
    return 0;
  }
  if (last_is(key, "q")) {
    if (get_vector(ld, v, key, r->q_weight, 3) != 0)
      return -1;
    for (int i = 0; i < 3; i++)
      if (r->q_weight[i] <= 0.0)
        return fail_at(ld, v, key, "weights must be > 0 (q_j is positive definite)");
    return 0;
  }
  return UNKNOWN_KEY(ld, v, key);
}

static int solver_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = ((top_ctx *)vctx)->robot;
  if (last_is(key, "method")) {
    const char *s = scalar(v);
    if (s && strcmp(s, "auto") == 0) r->method = HF_METHOD_AUTO;
    else if (s && strcmp(s, "reduced") == 0) r->method = HF_METHOD_REDUCED;
    else if (s && strcmp(s, "qp") == 0) r->method = HF_METHOD_QP;
    else return fail_at(ld, v, key, "expected 'auto', 'reduced' or 'qp'");
    return 0;
  }
  return UNKNOWN_KEY(ld, v, key);
}

static int top_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  top_ctx *c = vctx;
  if (strcmp(key, "body") == 0) return for_each_key(ld, v, key, body_key, c);
  if (strcmp(key, "leg") == 0) return for_each_key(ld, v, key, leg_key, c);
  if (strcmp(key, "contact") == 0) return for_each_key(ld, v, key, contact_key, c);
  if (strcmp(key, "objective") == 0) return for_each_key(ld, v, key, objective_key, c);
  if (strcmp(key, "solver") == 0) return for_each_key(ld, v, key, solver_key, c);
  if (strcmp(key, "legs") == 0) return 0;   /* after the body: see load_document */
  /* the motors and buses: RCFG_LoadJointMap reads these */
  if (strcmp(key, "can") == 0 || strcmp(key, "joints") == 0 || strcmp(key, "motor_models") == 0)
    return 0;
  /* the daemon's loop and safety: RCFG_LoadDaemon reads it */
  if (strcmp(key, "daemon") == 0) return 0;
  if (strcmp(key, "name") == 0) return scalar(v) ? 0 : fail_at(ld, v, key, "expected a string");
  if (strcmp(key, "gravity") == 0) {
    if (get_double(ld, v, key, &c->robot->gravity) != 0)
      return -1;
    return c->robot->gravity >= 0.0 ? 0 : fail_at(ld, v, key, "must be >= 0");
  }
  return UNKNOWN_KEY(ld, v, key);
}

static int load_document(loader *ld, hf_robot *out)
{
  yaml_node_t *root = yaml_document_get_root_node(ld->doc);
  if (!root)
    return fail_at(ld, NULL, "(document)", "the file is empty");
  hf_robot r;
  ROB_SetPaperDefaults(&r);
  top_ctx c = {&r, 0.25, 0.61, 0, 0};
  if (for_each_key(ld, root, "", top_key, &c) != 0)
    return -1;
  /* body geometry first, then per-leg overrides on top of it */
  if (c.have_a || c.have_b)
    ROB_PlaceHips(&r, c.a, c.b);   /* moves hips and mount angles only */
  for (yaml_node_pair_t *p = root->data.mapping.pairs.start; p < root->data.mapping.pairs.top; p++) {
    const char *ks = scalar(yaml_document_get_node(ld->doc, p->key));
    if (ks && strcmp(ks, "legs") == 0 &&
        legs_list(ld, yaml_document_get_node(ld->doc, p->value), "legs", &r) != 0)
      return -1;
  }
  char why[200];
  if (ROB_Validate(&r, why, sizeof why) != 0)
    return fail_at(ld, root, "(model)", "%s", why);
  *out = r;
  return 0;
}

typedef int (*document_fn)(loader *ld, void *out);

static int load_robot_document(loader *ld, void *out)
{
  return load_document(ld, out);
}

/* Parses text as one YAML document and hands it to fn. */
static int parse_and_load(const char *text, size_t len, const char *name, document_fn fn,
                          void *out, char *err, size_t err_len)
{
  char dummy[1];
  if (!err || err_len == 0) {
    err = dummy;
    err_len = sizeof dummy;
  }
  err[0] = '\0';
  yaml_parser_t parser;
  yaml_document_t doc;
  if (!yaml_parser_initialize(&parser)) {
    snprintf(err, err_len, "%s: cannot initialise the YAML parser", name);
    return -1;
  }
  yaml_parser_set_input_string(&parser, (const unsigned char *)text, len);
  if (!yaml_parser_load(&parser, &doc)) {
    snprintf(err, err_len, "%s:%lu: YAML syntax: %s", name,
             (unsigned long)parser.problem_mark.line + 1,
             parser.problem ? parser.problem : "parse error");
    yaml_parser_delete(&parser);
    return -1;
  }
  loader ld = {&doc, name, err, err_len};
  const int rc = fn(&ld, out);
  yaml_document_delete(&doc);
  yaml_parser_delete(&parser);
  return rc;
}

int RCFG_LoadString(const char *text, size_t len, const char *name, hf_robot *robot, char *err,
                    size_t err_len)
{
  return parse_and_load(text, len, name, load_robot_document, robot, err, err_len);
}

static int load_file(const char *path, document_fn fn, void *out, char *err, size_t err_len)
{
  FILE *f = fopen(path, "rb");
  if (!f) {
    snprintf(err, err_len, "%s: cannot open: %s", path, strerror(errno));
    return -1;
  }
  char *buf = NULL;
  size_t len = 0, cap = 0;
  for (;;) {
    if (len + 4096 > cap) {
      cap = cap ? 2 * cap : 16384;
      if (cap > (1u << 24)) {
        snprintf(err, err_len, "%s: larger than 16 MiB, not a robot model", path);
        free(buf);
        fclose(f);
        return -1;
      }
      char *nb = realloc(buf, cap);
      if (!nb) {
        snprintf(err, err_len, "%s: out of memory", path);
        free(buf);
        fclose(f);
        return -1;
      }
      buf = nb;
    }
    const size_t got = fread(buf + len, 1, cap - len, f);
    len += got;
    if (got == 0)
      break;
  }
  const int read_error = ferror(f);
  fclose(f);
  if (read_error) {
    snprintf(err, err_len, "%s: read error", path);
    free(buf);
    return -1;
  }
  const int rc = parse_and_load(buf, len, path, fn, out, err, err_len);
  free(buf);
  return rc;
}

int RCFG_Load(const char *path, hf_robot *robot, char *err, size_t err_len)
{
  return load_file(path, load_robot_document, robot, err, err_len);
}

/* --- the joint map: can, motor_models, joints ------------------------------ */

typedef struct {
  jm_map *map;
  double bitrate;
  unsigned master_id;
  int declared;          /* can.interfaces given: joints may name only those */
} jm_ctx;

static int get_string(loader *ld, yaml_node_t *n, const char *key, char *out, size_t len)
{
  const char *s = scalar(n);
  if (!s || !*s)
    return fail_at(ld, n, key, "expected a name");
  if (strlen(s) >= len)
    return fail_at(ld, n, key, "'%s' is longer than %zu characters", s, len - 1);
  snprintf(out, len, "%s", s);
  return 0;
}

static int can_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  jm_ctx *c = vctx;
  if (last_is(key, "bitrate")) {
    if (get_double(ld, v, key, &c->bitrate) != 0)
      return -1;
    return c->bitrate >= 10000.0 && c->bitrate <= 1000000.0
               ? 0 : fail_at(ld, v, key, "classic CAN runs at 10 kbit/s to 1 Mbit/s");
  }
  if (last_is(key, "interfaces")) {
    if (v->type != YAML_SEQUENCE_NODE)
      return fail_at(ld, v, key, "expected a list of interface names");
    for (yaml_node_item_t *it = v->data.sequence.items.start; it < v->data.sequence.items.top; it++) {
      yaml_node_t *item = yaml_document_get_node(ld->doc, *it);
      char name[16];
      if (get_string(ld, item, key, name, sizeof name) != 0)
        return -1;
      if (JM_FindBus(c->map, name) >= 0)
        return fail_at(ld, item, key, "%s listed twice", name);
      if (JM_AddBus(c->map, name, c->bitrate) < 0)
        return fail_at(ld, item, key, "more than %d interfaces", JM_MAX_BUSES);
    }
    c->declared = 1;
    return 0;
  }
  if (last_is(key, "master_id")) {
    int id;
    if (get_int(ld, v, key, &id) != 0)
      return -1;
    if (id < 0 || id > 0x7FF)
      return fail_at(ld, v, key, "an 11-bit id is 0..2047");
    c->master_id = (unsigned)id;
    return 0;
  }
  return UNKNOWN_KEY(ld, v, key);
}

typedef struct {
  jm_ctx *jc;
  mit_ranges r;
  int have[6];
} model_ctx;

static int model_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  model_ctx *c = vctx;
  static const char *const fields[5] = {"p", "v", "kp", "kd", "t"};
  if (last_is(key, "name")) {
    c->have[5] = 1;
    return get_string(ld, v, key, c->r.name, sizeof c->r.name);
  }
  for (int i = 0; i < 5; i++) {
    if (!last_is(key, fields[i]))
      continue;
    double mm[2];
    if (get_vector(ld, v, key, mm, 2) != 0)
      return -1;
    if (!(mm[0] < mm[1]))
      return fail_at(ld, v, key, "expected [min, max] with min < max");
    double *dst[5][2] = {{&c->r.p_min, &c->r.p_max}, {&c->r.v_min, &c->r.v_max},
                         {&c->r.kp_min, &c->r.kp_max}, {&c->r.kd_min, &c->r.kd_max},
                         {&c->r.t_min, &c->r.t_max}};
    *dst[i][0] = mm[0];
    *dst[i][1] = mm[1];
    c->have[i] = 1;
    return 0;
  }
  return UNKNOWN_KEY(ld, v, key);
}

typedef struct {
  jm_ctx *jc;
  int leg, joint, id, direction, reply_bytes;
  double zero_offset, gear_ratio, rated_torque, counts_per_rad;
  char interface[16], protocol[16], model[16];
} joint_ctx;

static int joint_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  joint_ctx *c = vctx;
  int *ints[5] = {&c->leg, &c->joint, &c->id, &c->direction, &c->reply_bytes};
  static const char *const int_names[5] = {"leg", "joint", "id", "direction", "reply_bytes"};
  for (int i = 0; i < 5; i++)
    if (last_is(key, int_names[i]))
      return get_int(ld, v, key, ints[i]);
  double *dbls[4] = {&c->zero_offset, &c->gear_ratio, &c->rated_torque, &c->counts_per_rad};
  static const char *const dbl_names[4] = {"zero_offset", "gear_ratio", "rated_torque",
                                           "counts_per_rad"};
  for (int i = 0; i < 4; i++)
    if (last_is(key, dbl_names[i]))
      return get_double(ld, v, key, dbls[i]);
  if (last_is(key, "interface")) return get_string(ld, v, key, c->interface, sizeof c->interface);
  if (last_is(key, "protocol")) return get_string(ld, v, key, c->protocol, sizeof c->protocol);
  if (last_is(key, "model")) return get_string(ld, v, key, c->model, sizeof c->model);
  return UNKNOWN_KEY(ld, v, key);
}

static int load_joint_map_document(loader *ld, void *out)
{
  yaml_node_t *root = yaml_document_get_root_node(ld->doc);
  if (!root || root->type != YAML_MAPPING_NODE)
    return fail_at(ld, root, "(document)", "expected a mapping");
  jm_map map;
  JM_Init(&map);
  jm_ctx jc = {&map, 1000000.0, 0, 0};
  yaml_node_t *joints = NULL, *models = NULL, *can = NULL;
  for (yaml_node_pair_t *p = root->data.mapping.pairs.start; p < root->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(ld->doc, p->key);
    const char *ks = scalar(k);
    yaml_node_t *v = yaml_document_get_node(ld->doc, p->value);
    for (yaml_node_pair_t *q = root->data.mapping.pairs.start; ks && q < p; q++) {
      const char *prev = scalar(yaml_document_get_node(ld->doc, q->key));
      if (prev && strcmp(prev, ks) == 0)
        return fail_at(ld, k, ks, "duplicate key");
    }
    if (ks && strcmp(ks, "joints") == 0) joints = v;
    if (ks && strcmp(ks, "motor_models") == 0) models = v;
    if (ks && strcmp(ks, "can") == 0) can = v;
  }
  if (can && for_each_key(ld, can, "can", can_key, &jc) != 0)
    return -1;
  for (int b = 0; b < map.nbus; b++)   /* one bitrate for all, whatever the key order */
    map.buses[b].bitrate = jc.bitrate;
  if (models) {
    if (models->type != YAML_SEQUENCE_NODE)
      return fail_at(ld, models, "motor_models", "expected a list");
    for (yaml_node_item_t *it = models->data.sequence.items.start; it < models->data.sequence.items.top; it++) {
      yaml_node_t *item = yaml_document_get_node(ld->doc, *it);
      model_ctx mc;
      memset(&mc, 0, sizeof mc);
      mc.jc = &jc;
      if (for_each_key(ld, item, "motor_models[]", model_key, &mc) != 0)
        return -1;
      for (int i = 0; i < 6; i++)
        if (!mc.have[i])
          return fail_at(ld, item, "motor_models[]", "needs name, p, v, kp, kd and t");
      if (JM_FindModel(&map, mc.r.name))
        return fail_at(ld, item, "motor_models[].name", "'%s' defined twice", mc.r.name);
      if (map.nmodels >= JM_MAX_MODELS)
        return fail_at(ld, item, "motor_models", "more than %d models", JM_MAX_MODELS);
      map.models[map.nmodels++] = mc.r;
    }
  }
  if (!joints)
    return fail_at(ld, root, "joints", "missing: the joint map lists the 18 motors");
  if (joints->type != YAML_SEQUENCE_NODE)
    return fail_at(ld, joints, "joints", "expected a list of 18 motors");
  for (yaml_node_item_t *it = joints->data.sequence.items.start; it < joints->data.sequence.items.top; it++) {
    yaml_node_t *item = yaml_document_get_node(ld->doc, *it);
    joint_ctx c;
    memset(&c, 0, sizeof c);
    c.jc = &jc;
    c.direction = 1;
    c.gear_ratio = 1.0;
    c.reply_bytes = 6;
    c.id = -1;
    snprintf(c.protocol, sizeof c.protocol, "mit");
    snprintf(c.model, sizeof c.model, "AK80-9");
    if (for_each_key(ld, item, "joints[]", joint_key, &c) != 0)
      return -1;
    if (c.leg < 1 || c.leg > 6 || c.joint < 1 || c.joint > 3)
      return fail_at(ld, item, "joints[]", "each entry needs leg (1..6) and joint (1..3)");
    const int index = 3 * (c.leg - 1) + (c.joint - 1);
    jm_motor *m = &map.motors[index];
    if (m->present)
      return fail_at(ld, item, "joints[]", "leg %d joint %d listed twice (first at line %d)",
                     c.leg, c.joint, m->line);
    if (!c.interface[0])
      return fail_at(ld, item, "joints[].interface", "missing (the CAN interface, e.g. can0)");
    m->driver = MOT_FindDriver(c.protocol);
    if (!m->driver)
      return fail_at(ld, item, "joints[].protocol", "'%s' is not mit or cia402", c.protocol);
    if (c.direction != 1 && c.direction != -1)
      return fail_at(ld, item, "joints[].direction", "must be 1 or -1");
    if (!(c.gear_ratio > 0.0))
      return fail_at(ld, item, "joints[].gear_ratio", "must be > 0");
    m->bus = jc.declared ? JM_FindBus(&map, c.interface) : JM_AddBus(&map, c.interface, jc.bitrate);
    if (m->bus < 0)
      return fail_at(ld, item, "joints[].interface",
                     jc.declared ? "'%s' is not in can.interfaces" : "'%s': more than 16 interfaces",
                     c.interface);
    m->present = 1;
    m->line = (int)item->start_mark.line + 1;
    m->direction = c.direction;
    m->zero_offset = c.zero_offset;
    m->gear_ratio = c.gear_ratio;
    m->motor.node_id = (uint32_t)c.id;
    m->motor.master_id = jc.master_id;
    m->motor.reply_bytes = c.reply_bytes;
    m->motor.rated_torque = c.rated_torque;
    m->motor.counts_per_rad = c.counts_per_rad;
    const mit_ranges *r = JM_FindModel(&map, c.model);
    if (!r)
      return fail_at(ld, item, "joints[].model", "unknown motor model '%s'", c.model);
    m->motor.mit = *r;
    char why[160];
    const char *key = m->driver->check_config(&m->motor, why, sizeof why);
    if (key) {
      char where[48];
      snprintf(where, sizeof where, key[0] ? "joints[].%s" : "joints[]", key);
      return fail_at(ld, item, where, "%s", why);
    }
  }
  char why[256];
  if (JM_Check(&map, why, sizeof why) != 0)
    return fail_at(ld, joints, "joints", "%s", why);
  *(jm_map *)out = map;
  return 0;
}

int RCFG_LoadJointMapString(const char *text, size_t len, const char *name, jm_map *map,
                            char *err, size_t err_len)
{
  return parse_and_load(text, len, name, load_joint_map_document, map, err, err_len);
}

int RCFG_LoadJointMap(const char *path, jm_map *map, char *err, size_t err_len)
{
  return load_file(path, load_joint_map_document, map, err, err_len);
}

/* --- the daemon: section --------------------------------------------------- */

static int get_bool(loader *ld, yaml_node_t *n, const char *key, int *out)
{
  const char *s = scalar(n);
  if (s && (strcmp(s, "true") == 0 || strcmp(s, "yes") == 0 || strcmp(s, "on") == 0)) {
    *out = 1;
    return 0;
  }
  if (s && (strcmp(s, "false") == 0 || strcmp(s, "no") == 0 || strcmp(s, "off") == 0)) {
    *out = 0;
    return 0;
  }
  return fail_at(ld, n, key, "expected true or false");
}

/* A number in [lo, hi] (scaled by `scale` into *out: ms -> s). */
static int get_ranged(loader *ld, yaml_node_t *n, const char *key, double lo, double hi,
                      double scale, double *out)
{
  double v;
  if (get_double(ld, n, key, &v) != 0)
    return -1;
  if (v < lo || v > hi)
    return fail_at(ld, n, key, "%g is outside [%g, %g]", v, lo, hi);
  *out = v * scale;
  return 0;
}

static int get_ranged_int(loader *ld, yaml_node_t *n, const char *key, int lo, int hi, int *out)
{
  int v;
  if (get_int(ld, n, key, &v) != 0)
    return -1;
  if (v < lo || v > hi)
    return fail_at(ld, n, key, "%d is outside [%d, %d]", v, lo, hi);
  *out = v;
  return 0;
}

static int daemon_key(loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_daemon_settings *s = vctx;
  if (last_is(key, "rate_hz")) return get_ranged(ld, v, key, 10, 2000, 1, &s->rate_hz);
  if (last_is(key, "publish_divisor"))
    return get_ranged_int(ld, v, key, 1, 1000, &s->publish_divisor);
  if (last_is(key, "status_hz")) return get_ranged(ld, v, key, 0.1, 100, 1, &s->status_hz);
  if (last_is(key, "input_timeout_ms"))
    return get_ranged(ld, v, key, 1, 10000, 1e-3, &s->input_timeout_s);
  if (last_is(key, "infeasible_cycles"))
    return get_ranged_int(ld, v, key, 0, 100000, &s->infeasible_cycles);
  if (last_is(key, "motor_timeout_ms"))
    return get_ranged(ld, v, key, 0, 10000, 1e-3, &s->motor_timeout_s);
  if (last_is(key, "heartbeat_timeout_ms"))
    return get_ranged(ld, v, key, 0, 60000, 1e-3, &s->heartbeat_timeout_s);
  if (last_is(key, "bringup_timeout_ms"))
    return get_ranged(ld, v, key, 1, 60000, 1e-3, &s->bringup_timeout_s);
  if (last_is(key, "bringup_tries")) return get_ranged_int(ld, v, key, 1, 100, &s->bringup_tries);
  if (last_is(key, "auto_enable")) return get_bool(ld, v, key, &s->auto_enable);
  if (last_is(key, "auto_recover")) return get_bool(ld, v, key, &s->auto_recover);
  if (last_is(key, "damping_kd")) return get_ranged(ld, v, key, 0, 1000, 1, &s->damping_kd);
  if (last_is(key, "stance_kd")) return get_ranged(ld, v, key, 0, 1000, 1, &s->stance_kd);
  if (last_is(key, "swing_kp")) return get_ranged(ld, v, key, 0, 10000, 1, &s->swing_kp);
  if (last_is(key, "swing_kd")) return get_ranged(ld, v, key, 0, 1000, 1, &s->swing_kd);
  if (last_is(key, "quaternion_tolerance"))
    return get_ranged(ld, v, key, 1e-9, 0.1, 1, &s->quaternion_tolerance);
  if (last_is(key, "sched_priority")) return get_ranged_int(ld, v, key, 0, 99, &s->sched_priority);
  if (last_is(key, "cpu")) return get_ranged_int(ld, v, key, -1, 1023, &s->cpu);
  if (last_is(key, "lock_memory")) return get_bool(ld, v, key, &s->lock_memory);
  if (last_is(key, "lcm_url")) {
    if (get_string(ld, v, key, s->lcm_url, sizeof s->lcm_url) != 0)
      return -1;
    if (DSET_LcmTtl(s->lcm_url) == -2)
      return fail_at(ld, v, key, "'%s': ttl must be a whole number in 0..255", s->lcm_url);
    return 0;
  }
  if (last_is(key, "command_key"))
    return get_string(ld, v, key, s->command_key, sizeof s->command_key);
  if (last_is(key, "state_file"))
    return get_string(ld, v, key, s->state_file, sizeof s->state_file);
  if (last_is(key, "allow_unauthenticated_commands"))
    return get_bool(ld, v, key, &s->allow_unauthenticated);
  return UNKNOWN_KEY(ld, v, key);
}

static int load_daemon_document(loader *ld, void *out)
{
  yaml_node_t *root = yaml_document_get_root_node(ld->doc);
  if (!root)
    return fail_at(ld, NULL, "(document)", "the file is empty");
  if (root->type != YAML_MAPPING_NODE)
    return fail_at(ld, root, "(document)", "expected a mapping");
  hf_daemon_settings s;
  DSET_SetDefaults(&s);
  for (yaml_node_pair_t *p = root->data.mapping.pairs.start; p < root->data.mapping.pairs.top; p++) {
    const char *ks = scalar(yaml_document_get_node(ld->doc, p->key));
    if (ks && strcmp(ks, "daemon") == 0 &&
        for_each_key(ld, yaml_document_get_node(ld->doc, p->value), "daemon", daemon_key, &s) != 0)
      return -1;
  }
  *(hf_daemon_settings *)out = s;
  return 0;
}

int RCFG_LoadDaemonString(const char *text, size_t len, const char *name, hf_daemon_settings *s,
                          char *err, size_t err_len)
{
  return parse_and_load(text, len, name, load_daemon_document, s, err, err_len);
}

int RCFG_LoadDaemon(const char *path, hf_daemon_settings *s, char *err, size_t err_len)
{
  return load_file(path, load_daemon_document, s, err, err_len);
}
