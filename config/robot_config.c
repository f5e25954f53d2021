/*
 * robot_config.c: the configuration file, parsed once; each top-level key
 * handed to the module that owns its section (the table below).
 */
#include "config/robot_config.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/data_path.h"
#include "config/sections.h"

const char *RCFG_DefaultPath(void)
{
  static char path[PATH_MAX + 96];
  if (!path[0])
    snprintf(path, sizeof path, "%s/paper-hexapod.yaml", DP_ConfigDir());
  return path;
}

const char *RCFG_DaemonConfigPath(void)
{
  const char *installed = DP_DaemonConfig();
  return installed ? installed : HEXFORCE_DAEMON_CONFIG;
}

const char *RCFG_ToolDefault(void)
{
  const char *daemon = DP_DaemonConfig();
  return daemon && access(daemon, R_OK) == 0 ? daemon : RCFG_DefaultPath();
}

/* Every top-level key and its owner. Pass 0 runs first; pass 1 after it,
 * for sections that build on others: the per-leg overrides on the body's
 * hips, the joints on the interfaces and motor models. */
typedef struct {
  const char *key;
  int pass;
  cfg_section_fn load;
} cfg_section;

static const cfg_section SECTIONS[] = {
    {"name", 0, RSEC_Name},          /* a label for messages */
    {"gravity", 0, RSEC_Gravity},    /* m/s^2 */
    {"body", 0, RSEC_Body},          /* a, b: the paper's hip placement */
    {"leg", 0, RSEC_Leg},            /* every leg: lengths, masses, limits, knee */
    {"legs", 1, RSEC_Legs},          /* one leg's hip, yaw, limits */
    {"contact", 0, RSEC_Contact},    /* mu, pyramid, fz_max */
    {"objective", 0, RSEC_Objective},/* weights */
    {"solver", 0, RSEC_Solver},      /* method */
    {"can", 0, JMSEC_Can},           /* interfaces, bitrate, master id */
    {"motor_models", 0, JMSEC_Models}, /* MIT field ranges by name */
    {"joints", 1, JMSEC_Joints},     /* the 18 motors */
    {"daemon", 0, DSEC_Daemon},      /* hexforced's loop, safety, I/O */
};
#define NSECTIONS ((int)(sizeof SECTIONS / sizeof SECTIONS[0]))

static const cfg_section *section(const char *key)
{
  for (int i = 0; i < NSECTIONS; i++)
    if (strcmp(SECTIONS[i].key, key) == 0)
      return &SECTIONS[i];
  return NULL;
}

static int run_pass(cy_loader *ld, yaml_node_t *root, int pass, cfg_build *b)
{
  for (yaml_node_pair_t *p = root->data.mapping.pairs.start; p < root->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(ld->doc, p->key);
    const char *ks = CY_Scalar(k);
    const cfg_section *s = ks ? section(ks) : NULL;
    if (!s)
      return pass == 0 ? CY_Fail(ld, k, ks ? ks : "(key)", "unknown section") : 0;
    if (s->pass == pass && s->load(ld, yaml_document_get_node(ld->doc, p->value), ks, b) != 0)
      return -1;
  }
  return 0;
}

/* A key handler that only checks the keys (names, no repeats). */
static int any_key(cy_loader *ld, yaml_node_t *v, const char *key, void *ctx)
{
  (void)ld; (void)v; (void)key; (void)ctx;
  return 0;
}

static int load_document(cy_loader *ld, void *out)
{
  yaml_node_t *root = yaml_document_get_root_node(ld->doc);
  if (!root)
    return CY_Fail(ld, NULL, "(document)", "the file is empty");
  if (CY_ForEachKey(ld, root, "", any_key, NULL) != 0)
    return -1;
  static hf_config cfg;   /* large; the loader is not re-entrant anyway (libyaml state) */
  memset(&cfg, 0, sizeof cfg);
  ROB_SetPaperDefaults(&cfg.robot);
  JM_Init(&cfg.map);
  DSET_SetDefaults(&cfg.daemon);
  cfg_build b = {.cfg = &cfg, .a = 0.25, .b = 0.61, .bitrate = 1000000.0};
  if (run_pass(ld, root, 0, &b) != 0)
    return -1;
  RSEC_PlaceHips(&b);
  JMSEC_ApplyBitrate(&b);
  if (run_pass(ld, root, 1, &b) != 0)
    return -1;
  char why[200];
  if (ROB_Validate(&cfg.robot, why, sizeof why) != 0)
    return CY_Fail(ld, root, "(model)", "%s", why);
  *(hf_config *)out = cfg;
  return 0;
}

int RCFG_LoadConfigString(const char *text, size_t len, const char *name, hf_config *cfg,
                          char *err, size_t err_len)
{
  return CY_Parse(text, len, name, load_document, cfg, err, err_len);
}

const char *RCFG_FindConfig(const char *name, char *out, size_t len)
{
  if (strchr(name, '/') || access(name, F_OK) == 0)
    return name;
  static const char *const suffixes[2] = {"", ".yaml"};
  for (int i = 0; i < 2; i++) {
    const int n = snprintf(out, len, "%s/%s%s", DP_ConfigDir(), name, suffixes[i]);
    if (n > 0 && (size_t)n < len && access(out, F_OK) == 0)
      return out;
  }
  return name;
}

static int by_name(const void *a, const void *b)
{
  return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* ", the installed models by name: a, b (DIR)" into buf, for a file that
 * is not there ("" if the folder has none). */
static void list_models(char *buf, size_t len)
{
  buf[0] = '\0';
  DIR *d = opendir(DP_ConfigDir());
  if (!d)
    return;
  char names[16][NAME_MAX + 1];
  const char *sorted[16];
  int n = 0;
  for (struct dirent *e; n < 16 && (e = readdir(d)) != NULL;) {
    const size_t l = strlen(e->d_name);
    if (l > 5 && strcmp(e->d_name + l - 5, ".yaml") == 0) {
      snprintf(names[n], sizeof names[n], "%.*s", (int)(l - 5), e->d_name);
      sorted[n] = names[n];
      n++;
    }
  }
  closedir(d);
  qsort(sorted, (size_t)n, sizeof sorted[0], by_name);
  size_t used = (size_t)snprintf(buf, len, n ? "; the installed models, by name:" : "");
  for (int i = 0; i < n && used < len; i++)
    used += (size_t)snprintf(buf + used, len - used, "%s %s", i ? "," : "", sorted[i]);
  if (n && used < len)
    snprintf(buf + used, len - used, " (%s)", DP_ConfigDir());
}

int RCFG_LoadConfig(const char *path, hf_config *cfg, char *err, size_t err_len)
{
  char found[PATH_MAX];
  const char *file = RCFG_FindConfig(path, found, sizeof found);
  const int rc = CY_ParseFile(file, load_document, cfg, err, err_len);
  if (rc != 0 && file == path && access(path, F_OK) != 0 && errno == ENOENT) {
    char models[512];
    list_models(models, sizeof models);
    const size_t used = strlen(err);
    if (used < err_len)
      snprintf(err + used, err_len - used, "%s", models);
  }
  return rc;
}

void RCFG_PrintConfig(const hf_config *cfg, FILE *out)
{
  RSEC_Print(cfg, out);
  JMSEC_Print(cfg, out);
  DSEC_Print(&cfg->daemon, out);
}

/* --- one part of a whole file ---------------------------------------------- */

static hf_config part;   /* as load_document's: one load at a time */

int RCFG_LoadString(const char *text, size_t len, const char *name, hf_robot *robot, char *err,
                    size_t err_len)
{
  if (RCFG_LoadConfigString(text, len, name, &part, err, err_len) != 0)
    return -1;
  *robot = part.robot;
  return 0;
}

int RCFG_Load(const char *path, hf_robot *robot, char *err, size_t err_len)
{
  if (RCFG_LoadConfig(path, &part, err, err_len) != 0)
    return -1;
  *robot = part.robot;
  return 0;
}

static int joint_map_of(const char *name, jm_map *map, char *err, size_t err_len)
{
  if (!part.have_joint_map) {
    snprintf(err, err_len, "%s: joints: missing: the joint map lists the 18 motors", name);
    return -1;
  }
  *map = part.map;
  return 0;
}

int RCFG_LoadJointMapString(const char *text, size_t len, const char *name, jm_map *map,
                            char *err, size_t err_len)
{
  if (RCFG_LoadConfigString(text, len, name, &part, err, err_len) != 0)
    return -1;
  return joint_map_of(name, map, err, err_len);
}

int RCFG_LoadJointMap(const char *path, jm_map *map, char *err, size_t err_len)
{
  if (RCFG_LoadConfig(path, &part, err, err_len) != 0)
    return -1;
  return joint_map_of(path, map, err, err_len);
}

int RCFG_LoadDaemonString(const char *text, size_t len, const char *name, hf_daemon_settings *s,
                          char *err, size_t err_len)
{
  if (RCFG_LoadConfigString(text, len, name, &part, err, err_len) != 0)
    return -1;
  *s = part.daemon;
  return 0;
}

int RCFG_LoadDaemon(const char *path, hf_daemon_settings *s, char *err, size_t err_len)
{
  if (RCFG_LoadConfig(path, &part, err, err_len) != 0)
    return -1;
  *s = part.daemon;
  return 0;
}
