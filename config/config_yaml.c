/*
 * config_yaml.c: the YAML document helpers of config/ (see config_yaml.h).
 */
#include "config/config_yaml.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

int CY_Fail(cy_loader *ld, const yaml_node_t *node, const char *key, const char *fmt, ...)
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

const char *CY_Scalar(const yaml_node_t *n)
{
  return n && n->type == YAML_SCALAR_NODE ? (const char *)n->data.scalar.value : NULL;
}

int CY_Double(cy_loader *ld, yaml_node_t *n, const char *key, double *out)
{
  const char *s = CY_Scalar(n);
  if (!s)
    return CY_Fail(ld, n, key, "expected a number");
  char *end;
  errno = 0;
  const double v = strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v))
    return CY_Fail(ld, n, key, "'%s' is not a finite number", s);
  *out = v;
  return 0;
}

int CY_Int(cy_loader *ld, yaml_node_t *n, const char *key, int *out)
{
  const char *s = CY_Scalar(n);
  if (!s)
    return CY_Fail(ld, n, key, "expected an integer");
  char *end;
  errno = 0;
  const long v = strtol(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE || v < -1000000 || v > 1000000)
    return CY_Fail(ld, n, key, "'%s' is not an integer", s);
  *out = (int)v;
  return 0;
}

/* A sequence of exactly `count` numbers. */
int CY_Vector(cy_loader *ld, yaml_node_t *n, const char *key, double *out, int count)
{
  if (!n || n->type != YAML_SEQUENCE_NODE)
    return CY_Fail(ld, n, key, "expected a list of %d numbers", count);
  const int have = (int)(n->data.sequence.items.top - n->data.sequence.items.start);
  if (have != count)
    return CY_Fail(ld, n, key, "expected %d numbers, got %d", count, have);
  for (int i = 0; i < count; i++) {
    yaml_node_t *item = yaml_document_get_node(ld->doc, n->data.sequence.items.start[i]);
    if (CY_Double(ld, item, key, &out[i]) != 0)
      return -1;
  }
  return 0;
}

/* Calls handler for every key of a mapping; duplicate keys are errors. */
int CY_ForEachKey(cy_loader *ld, yaml_node_t *map, const char *where, cy_key_handler handler,
                        void *ctx)
{
  if (!map || map->type != YAML_MAPPING_NODE)
    return CY_Fail(ld, map, where, "expected a mapping");
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(ld->doc, p->key);
    yaml_node_t *v = yaml_document_get_node(ld->doc, p->value);
    const char *ks = CY_Scalar(k);
    if (!ks || !*ks || strchr(ks, '.'))
      return CY_Fail(ld, k, where, "keys must be plain names (no dots)");
    for (yaml_node_pair_t *q = map->data.mapping.pairs.start; q < p; q++) {
      const char *prev = CY_Scalar(yaml_document_get_node(ld->doc, q->key));
      if (prev && strcmp(prev, ks) == 0)
        return CY_Fail(ld, k, ks, "duplicate key in %s", *where ? where : "the document");
    }
    char full[128];
    snprintf(full, sizeof full, "%s%s%s", where, *where ? "." : "", ks);
    if (handler(ld, v, full, ctx) != 0)
      return -1;
  }
  return 0;
}

int CY_LastIs(const char *key, const char *name)
{
  const char *dot = strrchr(key, '.');
  return strcmp(dot ? dot + 1 : key, name) == 0;
}

/* Parses text as one YAML document and hands it to fn. */
int CY_Parse(const char *text, size_t len, const char *name, cy_document_fn fn,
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
  cy_loader ld = {&doc, name, err, err_len};
  const int rc = fn(&ld, out);
  yaml_document_delete(&doc);
  yaml_parser_delete(&parser);
  return rc;
}

int CY_ParseFile(const char *path, cy_document_fn fn, void *out, char *err, size_t err_len)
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
        snprintf(err, err_len, "%s: larger than 16 MiB, not a configuration file", path);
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
  const int rc = CY_Parse(buf, len, path, fn, out, err, err_len);
  free(buf);
  return rc;
}

int CY_String(cy_loader *ld, yaml_node_t *n, const char *key, char *out, size_t len)
{
  const char *s = CY_Scalar(n);
  if (!s || !*s)
    return CY_Fail(ld, n, key, "expected a name");
  if (strlen(s) >= len)
    return CY_Fail(ld, n, key, "'%s' is longer than %zu characters", s, len - 1);
  snprintf(out, len, "%s", s);
  return 0;
}

int CY_Bool(cy_loader *ld, yaml_node_t *n, const char *key, int *out)
{
  const char *s = CY_Scalar(n);
  if (s && (strcmp(s, "true") == 0 || strcmp(s, "yes") == 0 || strcmp(s, "on") == 0)) {
    *out = 1;
    return 0;
  }
  if (s && (strcmp(s, "false") == 0 || strcmp(s, "no") == 0 || strcmp(s, "off") == 0)) {
    *out = 0;
    return 0;
  }
  return CY_Fail(ld, n, key, "expected true or false");
}

/* A number in [lo, hi] (scaled by `scale` into *out: ms -> s). */
int CY_Ranged(cy_loader *ld, yaml_node_t *n, const char *key, double lo, double hi,
                      double scale, double *out)
{
  double v;
  if (CY_Double(ld, n, key, &v) != 0)
    return -1;
  if (v < lo || v > hi)
    return CY_Fail(ld, n, key, "%g is outside [%g, %g]", v, lo, hi);
  *out = v * scale;
  return 0;
}

int CY_RangedInt(cy_loader *ld, yaml_node_t *n, const char *key, int lo, int hi, int *out)
{
  int v;
  if (CY_Int(ld, n, key, &v) != 0)
    return -1;
  if (v < lo || v > hi)
    return CY_Fail(ld, n, key, "%d is outside [%d, %d]", v, lo, hi);
  *out = v;
  return 0;
}


int CY_UnknownKey(cy_loader *ld, const yaml_node_t *node, const char *key)
{
  return CY_Fail(ld, node, key, "unknown key");
}


void CY_PrintNumber(FILE *out, double x)
{
  char buf[40];
  snprintf(buf, sizeof buf, "%.15g", x);
  if (strtod(buf, NULL) != x)
    snprintf(buf, sizeof buf, "%.17g", x);
  fputs(buf, out);
}
