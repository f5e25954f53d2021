/* scenario_file.c: crawl scenarios from YAML (libyaml's document API). */
#include "sim_replay/scenario_file.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

static int fail(char *err, size_t len, const char *path, const yaml_node_t *n, const char *key,
                const char *why)
{
  snprintf(err, len, "%s:%lu: %s: %s", path, n ? (unsigned long)n->start_mark.line + 1 : 0ul, key,
           why);
  return -1;
}

static int number(yaml_node_t *n, double *out)
{
  if (!n || n->type != YAML_SCALAR_NODE)
    return -1;
  const char *s = (const char *)n->data.scalar.value;
  char *end;
  errno = 0;
  const double v = strtod(s, &end);
  if (end == s || *end || errno || !isfinite(v))
    return -1;
  *out = v;
  return 0;
}

int SCF_Load(const char *path, pc_scenario *out, char *err, size_t err_len)
{
  FILE *f = fopen(path, "rb");
  if (!f) {
    snprintf(err, err_len, "%s: cannot open: %s", path, strerror(errno));
    return -1;
  }
  yaml_parser_t parser;
  yaml_document_t doc;
  if (!yaml_parser_initialize(&parser)) {
    fclose(f);
    snprintf(err, err_len, "%s: cannot initialise the YAML parser", path);
    return -1;
  }
  yaml_parser_set_input_file(&parser, f);
  if (!yaml_parser_load(&parser, &doc)) {
    snprintf(err, err_len, "%s:%lu: YAML syntax: %s", path,
             (unsigned long)parser.problem_mark.line + 1, parser.problem ? parser.problem : "error");
    yaml_parser_delete(&parser);
    fclose(f);
    return -1;
  }
  pc_scenario sc;
  PC_SetPaperDefaults(&sc);
  int rc = 0;
  yaml_node_t *root = yaml_document_get_root_node(&doc);
  if (root && root->type != YAML_MAPPING_NODE)
    rc = fail(err, err_len, path, root, "(document)", "expected a mapping");
  struct { const char *key; double *field; double lo, hi; } nums[] = {
    {"radius", &sc.radius, 0.1, 1000}, {"speed", &sc.speed, 0, 5}, {"amplitude", &sc.amplitude, 0, 0.2},
    {"tp", &sc.tp, 0.01, 10}, {"reach", &sc.reach, 0, 1}, {"step_height", &sc.step_height, 0, 0.5},
    {"mass", &sc.mass, 0.1, 1000}, {"max_force_rate", &sc.max_force_rate, 1, 1e6},
  };
  for (yaml_node_pair_t *p = root ? root->data.mapping.pairs.start : NULL;
       rc == 0 && root && p < root->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(&doc, p->key);
    yaml_node_t *v = yaml_document_get_node(&doc, p->value);
    const char *key = k && k->type == YAML_SCALAR_NODE ? (const char *)k->data.scalar.value : "";
    int known = 0;
    for (yaml_node_pair_t *q = root->data.mapping.pairs.start; q < p; q++) {
      yaml_node_t *kq = yaml_document_get_node(&doc, q->key);
      if (kq && kq->type == YAML_SCALAR_NODE && !strcmp((const char *)kq->data.scalar.value, key))
        rc = fail(err, err_len, path, k, key, "duplicate key");
    }
    for (size_t i = 0; rc == 0 && i < sizeof nums / sizeof nums[0]; i++) {
      if (strcmp(key, nums[i].key))
        continue;
      known = 1;
      double x;
      char why[96];
      if (number(v, &x) != 0)
        rc = fail(err, err_len, path, v, key, "expected a finite number");
      else if (x < nums[i].lo || x > nums[i].hi) {
        snprintf(why, sizeof why, "%g is outside [%g, %g]", x, nums[i].lo, nums[i].hi);
        rc = fail(err, err_len, path, v, key, why);
      } else
        *nums[i].field = x;
    }
    if (rc == 0 && !strcmp(key, "load")) {
      known = 1;
      if (!v || v->type != YAML_SEQUENCE_NODE || v->data.sequence.items.top - v->data.sequence.items.start != 6)
        rc = fail(err, err_len, path, v, key, "expected [Fx, Fy, Fz, Mx, My, Mz]");
      for (int i = 0; rc == 0 && i < 6; i++)
        if (number(yaml_document_get_node(&doc, v->data.sequence.items.start[i]), &sc.load[i]) != 0)
          rc = fail(err, err_len, path, v, key, "expected 6 finite numbers");
    }
    if (rc == 0 && !strcmp(key, "delta")) {
      known = 1;
      const char *s = v && v->type == YAML_SCALAR_NODE ? (const char *)v->data.scalar.value : "";
      if (!strcmp(s, "linear"))
        sc.smooth_delta = 0;
      else if (!strcmp(s, "smooth"))
        sc.smooth_delta = 1;
      else
        rc = fail(err, err_len, path, v, key, "expected linear or smooth");
    }
    if (rc == 0 && !strcmp(key, "load_model")) {
      known = 1;
      const char *g = v && v->type == YAML_SCALAR_NODE ? (const char *)v->data.scalar.value : "";
      if (!strcmp(g, "constant"))
        sc.dynamic_load = 0;
      else if (!strcmp(g, "dynamic"))
        sc.dynamic_load = 1;
      else
        rc = fail(err, err_len, path, v, key, "expected constant or dynamic");
    }
    if (rc == 0 && !strcmp(key, "gait")) {
      known = 1;
      const char *g = v && v->type == YAML_SCALAR_NODE ? (const char *)v->data.scalar.value : "";
      if (!strcmp(g, "crawl"))
        sc.stand = 0;
      else if (!strcmp(g, "stand"))
        sc.stand = 1;
      else
        rc = fail(err, err_len, path, v, key, "expected crawl or stand");
    }
    if (rc == 0 && !strcmp(key, "name"))
      known = 1;
    if (rc == 0 && !known)
      rc = fail(err, err_len, path, k, key, "unknown key");
  }
  yaml_document_delete(&doc);
  yaml_parser_delete(&parser);
  fclose(f);
  if (rc == 0)
    *out = sc;
  return rc;
}
