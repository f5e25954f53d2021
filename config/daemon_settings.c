/*
 * daemon_settings.c: the daemon: section, one table of its keys that
 * drives the defaults (DSET_SetDefaults), loading with range checks
 * (DSEC_Daemon) and printing back (DSEC_Print, --print-config). A key is
 * added here and nowhere else (docs/daemon.md describes what each does).
 */
#include "config/daemon_settings.h"

#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/sections.h"

typedef enum {
  DK_NUMBER,   /* double, in [lo, hi] of the file's unit, times scale */
  DK_INT,      /* int in [lo, hi] */
  DK_BOOL,     /* true / false */
  DK_STRING,   /* char[size]; "" is the default "none" */
  DK_LCM_URL,  /* a string whose udpm ttl must be 0..255 */
} dk_type;

typedef struct {
  const char *key;        /* under daemon: */
  dk_type type;
  size_t offset;          /* into hf_daemon_settings */
  size_t size;            /* DK_STRING, DK_LCM_URL: the buffer */
  double lo, hi;          /* the range, in the file's unit */
  double scale;           /* file unit -> field (ms -> s: 1e-3) */
  double def;             /* default, in the field's unit */
  const char *def_text;   /* DK_STRING, DK_LCM_URL */
} dkey;

#define F(field) offsetof(hf_daemon_settings, field)
#define NUM(key, field, lo, hi, scale, def) {key, DK_NUMBER, F(field), 0, lo, hi, scale, def, NULL}
#define INT(key, field, lo, hi, def) {key, DK_INT, F(field), 0, lo, hi, 1, def, NULL}
#define BOOL(key, field, def) {key, DK_BOOL, F(field), 0, 0, 1, 1, def, NULL}
#define STR(key, field, type, text) \
  {key, type, F(field), sizeof(((hf_daemon_settings *)0)->field), 0, 0, 1, 0, text}

static const dkey KEYS[] = {
    NUM("rate_hz", rate_hz, 10, 2000, 1, 500.0),
    INT("publish_divisor", publish_divisor, 1, 1000, 1),
    NUM("status_hz", status_hz, 0.1, 100, 1, 10.0),
    NUM("input_timeout_ms", input_timeout_s, 1, 10000, 1e-3, 0.050),
    INT("infeasible_cycles", infeasible_cycles, 0, 100000, 10),
    NUM("motor_timeout_ms", motor_timeout_s, 0, 10000, 1e-3, 0.020),
    NUM("heartbeat_timeout_ms", heartbeat_timeout_s, 0, 60000, 1e-3, 0.300),
    NUM("bringup_timeout_ms", bringup_timeout_s, 1, 60000, 1e-3, 0.100),
    INT("bringup_tries", bringup_tries, 1, 100, 3),
    BOOL("auto_enable", auto_enable, 0),
    BOOL("auto_recover", auto_recover, 0),
    NUM("damping_kd", damping_kd, 0, 1000, 1, 1.0),
    NUM("stance_kd", stance_kd, 0, 1000, 1, 0.5),
    NUM("swing_kp", swing_kp, 0, 10000, 1, 30.0),
    NUM("swing_kd", swing_kd, 0, 1000, 1, 1.0),
    NUM("quaternion_tolerance", quaternion_tolerance, 1e-9, 0.1, 1, 1e-3),
    INT("sched_priority", sched_priority, 0, 99, 50),
    INT("cpu", cpu, -1, 1023, -1),
    INT("helper_cpu", helper_cpu, -1, 1023, -1),
    INT("publisher_priority", publisher_priority, -1, 98, -1),
    BOOL("lock_memory", lock_memory, 1),
    BOOL("one_sendmmsg", one_sendmmsg, 0),
    STR("lcm_url", lcm_url, DK_LCM_URL, HF_DEFAULT_LCM_URL),
    STR("command_key", command_key, DK_STRING, ""),
    STR("state_file", state_file, DK_STRING, ""),
    BOOL("allow_unauthenticated_commands", allow_unauthenticated, 0),
    NUM("torque_scale", torque_scale, DSET_TORQUE_SCALE_MIN, 1, 1, 1.0),
};
#define NKEYS ((int)(sizeof KEYS / sizeof KEYS[0]))

static void *field(hf_daemon_settings *s, const dkey *k) { return (char *)s + k->offset; }
static const void *cfield(const hf_daemon_settings *s, const dkey *k)
{
  return (const char *)s + k->offset;
}

void DSET_SetDefaults(hf_daemon_settings *s)
{
  memset(s, 0, sizeof *s);
  for (int i = 0; i < NKEYS; i++) {
    const dkey *k = &KEYS[i];
    switch (k->type) {
    case DK_NUMBER: *(double *)field(s, k) = k->def; break;
    case DK_INT:
    case DK_BOOL: *(int *)field(s, k) = (int)k->def; break;
    case DK_STRING:
    case DK_LCM_URL: snprintf(field(s, k), k->size, "%s", k->def_text); break;
    }
  }
}

static int daemon_key(cy_loader *ld, yaml_node_t *v, const char *key, void *vctx)
{
  hf_daemon_settings *s = vctx;
  for (int i = 0; i < NKEYS; i++) {
    const dkey *k = &KEYS[i];
    if (!CY_LastIs(key, k->key))
      continue;
    switch (k->type) {
    case DK_NUMBER: return CY_Ranged(ld, v, key, k->lo, k->hi, k->scale, field(s, k));
    case DK_INT: return CY_RangedInt(ld, v, key, (int)k->lo, (int)k->hi, field(s, k));
    case DK_BOOL: return CY_Bool(ld, v, key, field(s, k));
    case DK_STRING: return CY_String(ld, v, key, field(s, k), k->size);
    case DK_LCM_URL:
      if (CY_String(ld, v, key, field(s, k), k->size) != 0)
        return -1;
      if (DSET_LcmTtl(field(s, k)) == -2)
        return CY_Fail(ld, v, key, "'%s': ttl must be a whole number in 0..255", (char *)field(s, k));
      return 0;
    }
  }
  return CY_UnknownKey(ld, v, key);
}

int DSEC_Daemon(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b)
{
  return CY_ForEachKey(ld, v, key, daemon_key, &b->cfg->daemon);
}

void DSEC_Print(const hf_daemon_settings *s, FILE *out)
{
  fputs("daemon:\n", out);
  for (int i = 0; i < NKEYS; i++) {
    const dkey *k = &KEYS[i];
    switch (k->type) {
    case DK_NUMBER:
      fprintf(out, "  %s: ", k->key);
      CY_PrintNumber(out, *(const double *)cfield(s, k) / k->scale);
      fputc('\n', out);
      break;
    case DK_INT: fprintf(out, "  %s: %d\n", k->key, *(const int *)cfield(s, k)); break;
    case DK_BOOL:
      fprintf(out, "  %s: %s\n", k->key, *(const int *)cfield(s, k) ? "true" : "false");
      break;
    case DK_STRING:
    case DK_LCM_URL:
      /* "" is "none": left out (an empty name does not load) */
      if (*(const char *)cfield(s, k))
        fprintf(out, "  %s: \"%s\"\n", k->key, (const char *)cfield(s, k));
      break;
    }
  }
}

int DSET_LcmTtl(const char *url)
{
  if (strncmp(url, "udpm://", 7) != 0)
    return -1;
  const char *q = strchr(url, '?');
  int ttl = 0;
  /* options: ?a=1&b=2; the last ttl given is the one LCM applies */
  for (const char *o = q; o && *o; o = strchr(o + 1, '&')) {
    if (strncmp(o + 1, "ttl=", 4) != 0)
      continue;
    const char *v = o + 5;
    char *end;
    const long t = strtol(v, &end, 10);
    if (end == v || (*end != '\0' && *end != '&') || t < 0 || t > 255)
      return -2;
    ttl = (int)t;
  }
  return ttl;
}
