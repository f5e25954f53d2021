/* crawl_scenario.c: crawl scenarios from YAML, read with the configuration's
 * own reader (config/config_yaml.h: the key walk, duplicates, the error
 * format), each key from one table. */
#include "sim_replay/replay/crawl_scenario.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/config_yaml.h"

/* A finite number, or -1. */
static int number(yaml_node_t *n, double *out)
{
  const char *s = CY_Scalar(n);
  if (!s)
    return -1;
  char *end;
  errno = 0;
  const double v = strtod(s, &end);
  if (end == s || *end || errno || !isfinite(v))
    return -1;
  *out = v;
  return 0;
}

/* The numeric keys, their fields and ranges. */
typedef struct {
  const char *key;
  size_t offset;   /* a double in pc_scenario */
  double lo, hi;
} scf_number;

#define SCF_NUM(name, lo, hi) {#name, offsetof(pc_scenario, name), lo, hi}
static const scf_number NUMBERS[] = {
    SCF_NUM(radius, 0.1, 1000), SCF_NUM(speed, 0, 5), SCF_NUM(amplitude, 0, 0.2),
    SCF_NUM(tp, 0.01, 10),      SCF_NUM(reach, 0, 1), SCF_NUM(step_height, 0, 0.5),
    SCF_NUM(mass, 0.1, 1000),   SCF_NUM(max_force_rate, 1, 1e6),
};

/* The keys that name one of two words, and the flag they set. */
typedef struct {
  const char *key;
  size_t offset;   /* an int in pc_scenario: 0 for the first word, 1 for the second */
  const char *word[2];
} scf_choice;

#define SCF_CHOICE(name, field, w0, w1) {name, offsetof(pc_scenario, field), {w0, w1}}
static const scf_choice CHOICES[] = {
    SCF_CHOICE("delta", smooth_delta, "linear", "smooth"),
    SCF_CHOICE("load_model", dynamic_load, "constant", "dynamic"),
    SCF_CHOICE("gait", stand, "crawl", "stand"),
};

static int number_key(cy_loader *ld, yaml_node_t *v, const char *key, const scf_number *k, pc_scenario *sc)
{
  double x;
  if (number(v, &x) != 0)
    return CY_Fail(ld, v, key, "expected a finite number");
  if (x < k->lo || x > k->hi)
    return CY_Fail(ld, v, key, "%g is outside [%g, %g]", x, k->lo, k->hi);
  *(double *)((char *)sc + k->offset) = x;
  return 0;
}

static int choice_key(cy_loader *ld, yaml_node_t *v, const char *key, const scf_choice *k, pc_scenario *sc)
{
  const char *s = CY_Scalar(v);
  for (int w = 0; w < 2; w++)
    if (s && !strcmp(s, k->word[w])) {
      *(int *)((char *)sc + k->offset) = w;
      return 0;
    }
  return CY_Fail(ld, v, key, "expected %s or %s", k->word[0], k->word[1]);
}

static int load_key(cy_loader *ld, yaml_node_t *v, const char *key, pc_scenario *sc)
{
  if (!v || v->type != YAML_SEQUENCE_NODE || v->data.sequence.items.top - v->data.sequence.items.start != 6)
    return CY_Fail(ld, v, key, "expected [Fx, Fy, Fz, Mx, My, Mz]");
  for (int i = 0; i < 6; i++)
    if (number(yaml_document_get_node(ld->doc, v->data.sequence.items.start[i]), &sc->load[i]) != 0)
      return CY_Fail(ld, v, key, "expected 6 finite numbers");
  return 0;
}

/* One key of the document, by the tables. */
static int scenario_key(cy_loader *ld, yaml_node_t *v, const char *key, void *ctx)
{
  pc_scenario *sc = ctx;
  for (size_t i = 0; i < sizeof NUMBERS / sizeof NUMBERS[0]; i++)
    if (!strcmp(key, NUMBERS[i].key))
      return number_key(ld, v, key, &NUMBERS[i], sc);
  for (size_t i = 0; i < sizeof CHOICES / sizeof CHOICES[0]; i++)
    if (!strcmp(key, CHOICES[i].key))
      return choice_key(ld, v, key, &CHOICES[i], sc);
  if (!strcmp(key, "load"))
    return load_key(ld, v, key, sc);
  if (!strcmp(key, "name"))
    return 0;   /* for the reader of the file */
  return CY_UnknownKey(ld, v, key);
}

static int scenario_document(cy_loader *ld, void *out)
{
  yaml_node_t *root = yaml_document_get_root_node(ld->doc);
  if (!root)
    return 0;   /* an empty file: the defaults */
  if (root->type != YAML_MAPPING_NODE)
    return CY_Fail(ld, root, "(document)", "expected a mapping");
  return CY_ForEachKey(ld, root, "", scenario_key, out);
}

int SCF_Load(const char *path, pc_scenario *out, char *err, size_t err_len)
{
  pc_scenario sc;
  PC_SetPaperDefaults(&sc);
  if (CY_ParseFile(path, scenario_document, &sc, err, err_len) != 0)
    return -1;
  *out = sc;
  return 0;
}
