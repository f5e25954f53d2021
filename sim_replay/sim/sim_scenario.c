/*
 * sim_scenario.c: closed-loop scenarios from YAML (see sim_scenario.h),
 * read with config/'s YAML walk (config_yaml.h).
 */
#include "sim_replay/sim/sim_scenario.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/config_yaml.h"

#define DEG (3.14159265358979323846 / 180.0)

void SSC_Defaults(ssc_scenario *sc)
{
  memset(sc, 0, sizeof *sc);
  snprintf(sc->name, sizeof sc->name, "stand");
  sc->gait = SSC_STAND;
  sc->duration = 0.0;   /* the plan's length, or 10 s */
  sc->settle = 1.0;
  sc->warmup = 1.0;
  sc->walks = 2;
  sc->walk_cycles = 1.5;
  sc->ease = 1.5;
  sc->pause = 2.0;
  sc->load_ramp = 0.4;   /* 2 tp of the paper's crawl */
}

const char *SSC_GaitName(ssc_gait gait)
{
  switch (gait) {
  case SSC_STAND: return "stand";
  case SSC_CRAWL: return "crawl";
  case SSC_TRANSITIONS: return "transitions";
  }
  return "?";
}

static int gait_value(cy_loader *ld, yaml_node_t *v, const char *key, ssc_gait *out)
{
  const char *s = CY_Scalar(v);
  for (int g = SSC_STAND; s && g <= SSC_TRANSITIONS; g++)
    if (!strcmp(s, SSC_GaitName((ssc_gait)g))) {
      *out = (ssc_gait)g;
      return 0;
    }
  return CY_Fail(ld, v, key, "expected stand, crawl or transitions");
}

static int push_key(cy_loader *ld, yaml_node_t *v, const char *key, void *ctx)
{
  ssc_push *p = ctx;
  double deg;
  if (CY_LastIs(key, "at"))
    return CY_Ranged(ld, v, key, 0, 3600, 1, &p->at);
  if (CY_LastIs(key, "force"))
    return CY_Ranged(ld, v, key, 0, 10000, 1, &p->force);
  if (CY_LastIs(key, "for"))
    return CY_Ranged(ld, v, key, 0.001, 60, 1, &p->length);
  if (CY_LastIs(key, "direction")) {
    if (CY_Ranged(ld, v, key, -360, 360, 1, &deg) != 0)
      return -1;
    p->direction = deg * DEG;
    return 0;
  }
  return CY_UnknownKey(ld, v, key);
}

static int pushes(cy_loader *ld, yaml_node_t *v, const char *key, ssc_scenario *sc)
{
  if (!v || v->type != YAML_SEQUENCE_NODE)
    return CY_Fail(ld, v, key, "expected a list of {at, force, direction, for}");
  for (yaml_node_item_t *it = v->data.sequence.items.start; it < v->data.sequence.items.top; it++) {
    if (sc->pushes == SSC_MAX_PUSHES)
      return CY_Fail(ld, v, key, "at most %d pushes", SSC_MAX_PUSHES);
    ssc_push *p = &sc->push[sc->pushes++];
    *p = (ssc_push){.at = -1, .force = 0, .direction = 90 * DEG, .length = 0.2};
    yaml_node_t *item = yaml_document_get_node(ld->doc, *it);
    if (CY_ForEachKey(ld, item, key, push_key, p) != 0)
      return -1;
    if (p->at < 0)
      return CY_Fail(ld, item, key, "a push needs `at` (s)");
  }
  return 0;
}

/* "<= X" or ">= X" */
static int target_key(cy_loader *ld, yaml_node_t *v, const char *key, void *ctx)
{
  ssc_scenario *sc = ctx;
  const char *name = strrchr(key, '.') ? strrchr(key, '.') + 1 : key;
  const char *s = CY_Scalar(v);
  if (sc->targets == SSC_MAX_TARGETS)
    return CY_Fail(ld, v, key, "at most %d targets", SSC_MAX_TARGETS);
  if (strlen(name) >= sizeof sc->target[0].metric)
    return CY_Fail(ld, v, key, "not a metric's name");
  ssc_target *t = &sc->target[sc->targets];
  char *end = NULL;
  if (s && (!strncmp(s, "<=", 2) || !strncmp(s, ">=", 2))) {
    t->at_least = s[0] == '>';
    t->limit = strtod(s + 2, &end);
  }
  if (!end || end == s + 2 || *end || !isfinite(t->limit))
    return CY_Fail(ld, v, key, "expected \"<= NUMBER\" or \">= NUMBER\" (the metric's unit)");
  snprintf(t->metric, sizeof t->metric, "%s", name);
  sc->targets++;
  return 0;
}

static int scenario_key(cy_loader *ld, yaml_node_t *v, const char *key, void *ctx)
{
  ssc_scenario *sc = ctx;
  double deg;
  if (!strcmp(key, "name"))
    return CY_String(ld, v, key, sc->name, sizeof sc->name);
  if (!strcmp(key, "gait"))
    return gait_value(ld, v, key, &sc->gait);
  if (!strcmp(key, "duration"))
    return CY_Ranged(ld, v, key, 0.01, 3600, 1, &sc->duration);
  if (!strcmp(key, "settle"))
    return CY_Ranged(ld, v, key, 0, 3600, 1, &sc->settle);
  if (!strcmp(key, "warmup"))
    return CY_Ranged(ld, v, key, 0, 3600, 1, &sc->warmup);
  if (!strcmp(key, "walks"))
    return CY_RangedInt(ld, v, key, 1, 4, &sc->walks);
  if (!strcmp(key, "walk_cycles"))
    return CY_Ranged(ld, v, key, 0.5, 100, 1, &sc->walk_cycles);
  if (!strcmp(key, "ease"))
    return CY_Ranged(ld, v, key, 0, 60, 1, &sc->ease);
  if (!strcmp(key, "pause"))
    return CY_Ranged(ld, v, key, 0, 3600, 1, &sc->pause);
  if (!strcmp(key, "load_ramp"))
    return CY_Ranged(ld, v, key, 0.002, 60, 1, &sc->load_ramp);
  if (!strcmp(key, "reach"))
    return CY_Ranged(ld, v, key, 0.02, 1, 1, &sc->reach);
  if (!strcmp(key, "stand_up"))
    return CY_Ranged(ld, v, key, 0.5, 60, 1, &sc->stand_up);
  if (!strcmp(key, "sit_down"))
    return CY_Ranged(ld, v, key, 0.5, 60, 1, &sc->sit_down);
  if (!strcmp(key, "mu"))
    return CY_Ranged(ld, v, key, 0.01, 10, 1, &sc->mu);
  if (!strcmp(key, "slope")) {
    if (CY_Ranged(ld, v, key, 0, 45, 1, &deg) != 0)
      return -1;
    sc->slope = deg * DEG;
    return 0;
  }
  if (!strcmp(key, "slope_heading")) {
    if (CY_Ranged(ld, v, key, -360, 360, 1, &deg) != 0)
      return -1;
    sc->slope_heading = deg * DEG;
    return 0;
  }
  if (!strcmp(key, "pushes"))
    return pushes(ld, v, key, sc);
  if (!strcmp(key, "targets"))
    return CY_ForEachKey(ld, v, key, target_key, sc);
  return CY_UnknownKey(ld, v, key);
}

static int scenario_document(cy_loader *ld, void *out)
{
  yaml_node_t *root = yaml_document_get_root_node(ld->doc);
  return CY_ForEachKey(ld, root, "", scenario_key, out);
}

int SSC_Load(const char *path, ssc_scenario *sc, char *err, size_t err_len)
{
  if (CY_ParseFile(path, scenario_document, sc, err, err_len) != 0)
    return -1;
  if (sc->gait == SSC_TRANSITIONS && fabs(sc->walk_cycles * 2 - round(sc->walk_cycles * 2)) > 1e-9) {
    snprintf(err, err_len, "%s: walk_cycles: %g is not a multiple of 0.5 (a walk starts and ends as a "
             "tripod lands)", path, sc->walk_cycles);
    return -1;
  }
  return 0;
}

int SSC_Judge(const ssc_scenario *sc, const smt_value *v, int n, FILE *out)
{
  int missed = 0;
  for (int i = 0; i < sc->targets; i++) {
    const ssc_target *t = &sc->target[i];
    const smt_value *m = SMT_Find(v, n, t->metric);
    const int ok = m && (t->at_least ? m->value >= t->limit : m->value <= t->limit);
    missed += !ok;
    if (!m) {
      fprintf(out, "target %s: FAIL: no such metric\n", t->metric);
      continue;
    }
    fprintf(out, "target %s %.3f%s%s %s %g: %s", t->metric, m->value, *m->unit ? " " : "", m->unit,
            t->at_least ? ">=" : "<=", t->limit, ok ? "ok" : "FAIL");
    if (!ok && m->leg > 0)
      fprintf(out, " (leg %d at t = %.3f s)", m->leg, m->t);
    else if (!ok && m->t >= 0)
      fprintf(out, " (at t = %.3f s)", m->t);
    fputc('\n', out);
  }
  return missed;
}
