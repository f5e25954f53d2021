/*
 * config_yaml.h: reading one YAML configuration document (libyaml's
 * document API): the typed getters, the key walk and the error format every
 * section of config/ uses. Errors read "FILE:LINE: KEY: reason".
 *
 * Internal to config/: the sections (robot_section.c, joint_map_section.c,
 * daemon_settings.c) and the loader (robot_config.c) include it.
 */
#ifndef HEXFORCE_CONFIG_CONFIG_YAML_H
#define HEXFORCE_CONFIG_CONFIG_YAML_H

#include <stddef.h>
#include <stdio.h>
#include <yaml.h>

typedef struct {
  yaml_document_t *doc;
  const char *name;      /* the file name in messages */
  char *err;
  size_t err_len;
} cy_loader;

/* Writes "NAME:LINE: KEY: reason" into the loader's err. Returns -1. */
int CY_Fail(cy_loader *ld, const yaml_node_t *node, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* CY_Fail with "unknown key". */
int CY_UnknownKey(cy_loader *ld, const yaml_node_t *node, const char *key);

/* A scalar's text, or NULL for any other node. */
const char *CY_Scalar(const yaml_node_t *n);

/* Typed values; each returns 0, or -1 (CY_Fail) naming the key. */
int CY_Double(cy_loader *ld, yaml_node_t *n, const char *key, double *out);
int CY_Int(cy_loader *ld, yaml_node_t *n, const char *key, int *out);
int CY_Bool(cy_loader *ld, yaml_node_t *n, const char *key, int *out);
/* a non-empty name shorter than len */
int CY_String(cy_loader *ld, yaml_node_t *n, const char *key, char *out, size_t len);
/* a sequence of exactly `count` numbers */
int CY_Vector(cy_loader *ld, yaml_node_t *n, const char *key, double *out, int count);
/* a number in [lo, hi], times `scale` into *out (ms -> s) */
int CY_Ranged(cy_loader *ld, yaml_node_t *n, const char *key, double lo, double hi, double scale,
              double *out);
int CY_RangedInt(cy_loader *ld, yaml_node_t *n, const char *key, int lo, int hi, int *out);

/* The last component of a dotted key ("daemon.rate_hz" -> is it "rate_hz"?). */
int CY_LastIs(const char *key, const char *name);

typedef int (*cy_key_handler)(cy_loader *ld, yaml_node_t *value, const char *key, void *ctx);

/* Calls handler(value, "where.key") for every key of a mapping; a key that
 * is not a plain name, or repeats, is an error. Returns 0, or the first -1. */
int CY_ForEachKey(cy_loader *ld, yaml_node_t *map, const char *where, cy_key_handler handler,
                  void *ctx);

typedef int (*cy_document_fn)(cy_loader *ld, void *out);

/* Parses text as one YAML document and hands it to fn. Returns fn's answer,
 * or -1 (syntax) with "NAME:LINE: YAML syntax: ..." in err. */
int CY_Parse(const char *text, size_t len, const char *name, cy_document_fn fn, void *out,
             char *err, size_t err_len);

/* The same from a file (at most 16 MiB). */
int CY_ParseFile(const char *path, cy_document_fn fn, void *out, char *err, size_t err_len);

/* Prints x as YAML the way it reads back exactly (the shortest of %.15g,
 * %.17g that does). */
void CY_PrintNumber(FILE *out, double x);

#endif
