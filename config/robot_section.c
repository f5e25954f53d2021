/*
 * robot_section.c: the robot model's sections of the configuration file
 * (name, gravity, body, leg, legs, contact, objective, solver), read into
 * hf_robot over the paper's defaults and printed back. Keys, types and
 * units are documented in config/paper-hexapod.yaml.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "config/sections.h"

static int body_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  cfg_build *c = vctx;
  if (CY_LastIs(key, "a")) {
    if (CY_Double(ld, v, key, &c->a) != 0)
      return -1;
    if (c->a <= 0.0)
      return CY_Fail(ld, v, key, "must be > 0");
    c->have_a = 1;
    return 0;
  }
  if (CY_LastIs(key, "b")) {
    if (CY_Double(ld, v, key, &c->b) != 0)
      return -1;
    if (c->b <= 0.0)
      return CY_Fail(ld, v, key, "must be > 0");
    c->have_b = 1;
    return 0;
  }
  return CY_UnknownKey(ld, v, key);
}

/* Joint limits and torque limits, shared by `leg` (all legs) and `legs`. */
static int leg_limit_key(cy_loader *ld, yaml_node_t *v, const char *key, hf_leg_model *legs,
                         int nlegs)
{
  double vec[3];
  int which;
  if (CY_LastIs(key, "joint_min")) which = 0;
  else if (CY_LastIs(key, "joint_max")) which = 1;
  else if (CY_LastIs(key, "tau_max")) which = 2;
  else return 1;   /* not a limit key */
  if (CY_Vector(ld, v, key, vec, 3) != 0)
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
        return CY_Fail(ld, v, key, "torque limits must be > 0");
  return 0;
}

static int leg_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = &((cfg_build *)vctx)->cfg->robot;
  const int lim = leg_limit_key(ld, v, key, r->leg, HF_LEGS);
  if (lim <= 0)
    return lim;
  double *dst = NULL;
  if (CY_LastIs(key, "l1")) dst = &r->l1;
  else if (CY_LastIs(key, "l2")) dst = &r->l2;
  else if (CY_LastIs(key, "l3")) dst = &r->l3;
  else if (CY_LastIs(key, "femur_mass")) dst = &r->femur_mass;
  else if (CY_LastIs(key, "tibia_mass")) dst = &r->tibia_mass;
  else if (CY_LastIs(key, "joint_friction")) dst = &r->joint_friction;
  if (dst) {
    if (CY_Double(ld, v, key, dst) != 0)
      return -1;
    const int may_be_zero = dst == &r->l1 || dst == &r->femur_mass || dst == &r->tibia_mass ||
                            dst == &r->joint_friction;
    if (may_be_zero ? *dst < 0.0 : *dst <= 0.0)
      return CY_Fail(ld, v, key, "must be %s", may_be_zero ? ">= 0" : "> 0");
    return 0;
  }
  if (CY_LastIs(key, "knee")) {
    const char *s = CY_Scalar(v);
    if (s && strcmp(s, "up") == 0) r->knee_up = 1;
    else if (s && strcmp(s, "down") == 0) r->knee_up = 0;
    else return CY_Fail(ld, v, key, "expected 'up' or 'down'");
    return 0;
  }
  return CY_UnknownKey(ld, v, key);
}

typedef struct {
  hf_robot *robot;
  hf_leg_model model;
  int leg;         /* 1..6, 0 until given */
  int have_hip, have_yaw;
  yaml_node_t *node;
} one_leg_ctx;

static int one_leg_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  one_leg_ctx *c = vctx;
  const int lim = leg_limit_key(ld, v, key, &c->model, 1);
  if (lim <= 0)
    return lim;
  if (CY_LastIs(key, "leg")) {
    if (CY_Int(ld, v, key, &c->leg) != 0)
      return -1;
    if (c->leg < 1 || c->leg > HF_LEGS)
      return CY_Fail(ld, v, key, "leg numbers are 1..6 (got %d)", c->leg);
    return 0;
  }
  if (CY_LastIs(key, "hip")) {
    c->have_hip = 1;
    return CY_Vector(ld, v, key, c->model.hip, 3);
  }
  if (CY_LastIs(key, "yaw")) {
    c->have_yaw = 1;
    if (CY_Double(ld, v, key, &c->model.yaw) != 0)
      return -1;
    return fabs(c->model.yaw) <= HF_PI ? 0 : CY_Fail(ld, v, key, "must be in [-pi, pi] rad");
  }
  return CY_UnknownKey(ld, v, key);
}

static int legs_list(cy_loader *ld, yaml_node_t *v, const char *key, hf_robot *r)
{
  if (v->type != YAML_SEQUENCE_NODE)
    return CY_Fail(ld, v, key, "expected a list of per-leg entries");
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
        const char *ks = CY_Scalar(yaml_document_get_node(ld->doc, p->key));
        if (ks && strcmp(ks, "leg") == 0 &&
            one_leg_key(ld, yaml_document_get_node(ld->doc, p->value), "legs[].leg", &c) != 0)
          return -1;
      }
    if (c.leg == 0)
      return CY_Fail(ld, item, key, "each entry needs 'leg: N' (1..6)");
    if (seen & (1u << c.leg))
      return CY_Fail(ld, item, key, "leg %d listed twice", c.leg);
    seen |= 1u << c.leg;
    c.model = r->leg[c.leg - 1];
    char where[32];
    snprintf(where, sizeof where, "legs[%d]", c.leg);
    if (CY_ForEachKey(ld, item, where, one_leg_key, &c) != 0)
      return -1;
    if (c.have_hip && !c.have_yaw)
      c.model.yaw = atan2(c.model.hip[1], c.model.hip[0]);
    r->leg[c.leg - 1] = c.model;
  }
  return 0;
}

static int contact_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = &((cfg_build *)vctx)->cfg->robot;
  if (CY_LastIs(key, "mu")) {
    if (CY_Double(ld, v, key, &r->mu) != 0)
      return -1;
    return r->mu > 0.0 ? 0 : CY_Fail(ld, v, key, "must be > 0");
  }
  if (CY_LastIs(key, "pyramid_facets")) {
    if (CY_Int(ld, v, key, &r->pyramid_facets) != 0)
      return -1;
    if (r->pyramid_facets < HF_MIN_FACETS || r->pyramid_facets > HF_MAX_FACETS)
      return CY_Fail(ld, v, key, "must be %d..%d", HF_MIN_FACETS, HF_MAX_FACETS);
    return 0;
  }
  if (CY_LastIs(key, "friction")) {
    const char *s = CY_Scalar(v);
    if (s && strcmp(s, "cone") == 0) r->friction = HF_FRICTION_CONE;
    else if (s && strcmp(s, "pyramid") == 0) r->friction = HF_FRICTION_PYRAMID;
    else return CY_Fail(ld, v, key, "must be cone or pyramid (got '%s')", s ? s : "");
    return 0;
  }
  if (CY_LastIs(key, "fz_max")) {
    const char *s = CY_Scalar(v);
    /* YAML's null spellings (null, Null, NULL, ~, empty), and "none" */
    if (s && (strcmp(s, "null") == 0 || strcmp(s, "Null") == 0 || strcmp(s, "NULL") == 0 ||
              strcmp(s, "~") == 0 || strcmp(s, "none") == 0 || !*s)) {
      r->fz_max = 0.0;
      return 0;
    }
    if (CY_Double(ld, v, key, &r->fz_max) != 0)
      return -1;
    return r->fz_max > 0.0 ? 0 : CY_Fail(ld, v, key, "must be > 0 (or null for none)");
  }
  return CY_UnknownKey(ld, v, key);
}

static int objective_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = &((cfg_build *)vctx)->cfg->robot;
  if (CY_LastIs(key, "weights")) {
    const char *s = CY_Scalar(v);
    if (s && strcmp(s, "identity") == 0) r->weights = HF_WEIGHTS_IDENTITY;
    else if (s && strcmp(s, "torque") == 0) r->weights = HF_WEIGHTS_TORQUE;
    else return CY_Fail(ld, v, key, "expected 'identity' or 'torque'");
    return 0;
  }
  if (CY_LastIs(key, "q")) {
    if (CY_Vector(ld, v, key, r->q_weight, 3) != 0)
      return -1;
    for (int i = 0; i < 3; i++)
      if (r->q_weight[i] <= 0.0)
        return CY_Fail(ld, v, key, "weights must be > 0 (q_j is positive definite)");
    return 0;
  }
  return CY_UnknownKey(ld, v, key);
}

static int solver_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_robot *r = &((cfg_build *)vctx)->cfg->robot;
  if (CY_LastIs(key, "method")) {
    const char *s = CY_Scalar(v);
    if (s && strcmp(s, "auto") == 0) r->method = HF_METHOD_AUTO;
    else if (s && strcmp(s, "reduced") == 0) r->method = HF_METHOD_REDUCED;
    else if (s && strcmp(s, "qp") == 0) r->method = HF_METHOD_QP;
    else if (s && strcmp(s, "pinv") == 0) r->method = HF_METHOD_PINV;   /* a baseline */
    else return CY_Fail(ld, v, key, "expected 'auto', 'reduced', 'qp' or 'pinv' (a baseline)");
    return 0;
  }
  return CY_UnknownKey(ld, v, key);
}


int RSEC_Name(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  const char *s = CY_Scalar(v);
  if (!s)
    return CY_Fail(ld, v, key, "expected a string");
  if (strlen(s) >= sizeof b->cfg->name)
    return CY_Fail(ld, v, key, "longer than %zu characters", sizeof b->cfg->name - 1);
  snprintf(b->cfg->name, sizeof b->cfg->name, "%s", s);
  return 0;
}

int RSEC_Gravity(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  hf_robot *r = &b->cfg->robot;
  if (CY_Double(ld, v, key, &r->gravity) != 0)
    return -1;
  return r->gravity >= 0.0 ? 0 : CY_Fail(ld, v, key, "must be >= 0");
}

int RSEC_Body(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return CY_ForEachKey(ld, v, key, body_key, b);
}

int RSEC_Leg(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return CY_ForEachKey(ld, v, key, leg_key, b);
}

int RSEC_Legs(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return legs_list(ld, v, key, &b->cfg->robot);
}

int RSEC_Contact(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return CY_ForEachKey(ld, v, key, contact_key, b);
}

int RSEC_Objective(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return CY_ForEachKey(ld, v, key, objective_key, b);
}

int RSEC_Solver(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return CY_ForEachKey(ld, v, key, solver_key, b);
}

void RSEC_PlaceHips(cfg_build *b)
{
  if (b->have_a || b->have_b)
    ROB_PlaceHips(&b->cfg->robot, b->a, b->b);   /* moves hips and mount angles only */
}

static void vector3(FILE *out, const double v[3])
{
  fputc('[', out);
  for (int i = 0; i < 3; i++) {
    CY_PrintNumber(out, v[i]);
    fputs(i < 2 ? ", " : "]", out);
  }
}

static void number(FILE *out, const char *indent_key, double x)
{
  fputs(indent_key, out);
  CY_PrintNumber(out, x);
  fputc('\n', out);
}

/* Every robot key, the per-leg ones for each leg (the body's a and b are
 * in the hips). */
void RSEC_Print(const hf_config *cfg, FILE *out)
{
  const hf_robot *r = &cfg->robot;
  if (cfg->name[0])
    fprintf(out, "name: \"%s\"\n", cfg->name);
  fputs("leg:\n", out);
  number(out, "  l1: ", r->l1);
  number(out, "  l2: ", r->l2);
  number(out, "  l3: ", r->l3);
  number(out, "  femur_mass: ", r->femur_mass);
  number(out, "  tibia_mass: ", r->tibia_mass);
  number(out, "  joint_friction: ", r->joint_friction);
  fprintf(out, "  knee: %s\n", r->knee_up ? "up" : "down");
  fputs("legs:\n", out);
  for (int j = 0; j < HF_LEGS; j++) {
    const hf_leg_model *l = &r->leg[j];
    fprintf(out, "  - {leg: %d, hip: ", j + 1);
    vector3(out, l->hip);
    fputs(", yaw: ", out);
    CY_PrintNumber(out, l->yaw);
    fputs(", joint_min: ", out);
    vector3(out, l->q_min);
    fputs(", joint_max: ", out);
    vector3(out, l->q_max);
    fputs(", tau_max: ", out);
    vector3(out, l->tau_max);
    fputs("}\n", out);
  }
  fputs("contact:\n", out);
  number(out, "  mu: ", r->mu);
  fprintf(out, "  pyramid_facets: %d\n", r->pyramid_facets);
  fprintf(out, "  friction: %s\n", ROB_FrictionName(r->friction));
  if (r->fz_max > 0)
    number(out, "  fz_max: ", r->fz_max);
  else
    fputs("  fz_max: null\n", out);
  fprintf(out, "objective:\n  weights: %s\n  q: ", ROB_WeightsName(r->weights));
  vector3(out, r->q_weight);
  fprintf(out, "\nsolver:\n  method: %s\n", ROB_MethodName(r->method));
  number(out, "gravity: ", r->gravity);
}
