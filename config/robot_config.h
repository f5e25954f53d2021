/*
 * robot_config.h: the configuration file (YAML, libyaml's document API; no
 * hand-written parser), parsed once: the robot model, the joint map and the
 * daemon's settings. Keys, types and units are documented in
 * config/paper-hexapod.yaml, which is also the default model; each section
 * is owned by one module of config/ (config/sections.h).
 *
 * Errors read "FILE:LINE: KEY: reason", as a person fixing the file needs.
 */
#ifndef HEXFORCE_CONFIG_ROBOT_CONFIG_H
#define HEXFORCE_CONFIG_ROBOT_CONFIG_H

#include <stddef.h>
#include <stdio.h>

#include "control/robot.h"

/* The default model, paper-hexapod.yaml: the install's (relative to the
 * binary: <prefix>/share/hexforce/config), or the source tree's config/
 * for a binary of the build tree (config/data_path.h). */
const char *RCFG_DefaultPath(void);

/* Every tool's default --config: the daemon's configuration, where the
 * command is installed and that file can be read (config/data_path.h:
 * DP_DaemonConfig), so that a tool sees the robot the daemon drives; else
 * the default model (RCFG_DefaultPath). */
const char *RCFG_ToolDefault(void);

/* The daemon's configuration as --help names it: the installed command's
 * (DP_DaemonConfig), or for one of the build tree where the install puts
 * it (CMake's sysconfdir). */
const char *RCFG_DaemonConfigPath(void);

#include "config/daemon_settings.h"
#include "drivers/joint_map.h"

/* Everything one configuration file holds. */
typedef struct {
  char name[64];              /* name: ("" if absent) */
  hf_robot robot;             /* over the paper defaults */
  jm_map map;                 /* can, motor_models, joints */
  int have_joint_map;         /* joints: was given (tools that drive motors need it) */
  hf_daemon_settings daemon;  /* daemon: over its defaults */
} hf_config;

/* The file a --config NAME means: NAME itself if it exists or names a
 * folder (has a '/'); else the installed model of that name, NAME or
 * NAME.yaml in the robot configurations' folder (config/data_path.h), into
 * out (len bytes), if there is one; else NAME (whose open then fails). */
const char *RCFG_FindConfig(const char *name, char *out, size_t len);

/* Parses `path` (found as RCFG_FindConfig finds it) once and loads every
 * section into *cfg, each checked by its owner; an unknown section or key
 * is an error. Returns 0 on success; -1 with "FILE:LINE: KEY: reason" in
 * err (always NUL-terminated; a file that is not there is named with the
 * installed models one may mean) and *cfg untouched. */
int RCFG_LoadConfig(const char *path, hf_config *cfg, char *err, size_t err_len);

/* The same from a buffer; `name` stands for the file name in messages. */
int RCFG_LoadConfigString(const char *text, size_t len, const char *name, hf_config *cfg,
                          char *err, size_t err_len);

/* Prints every key of *cfg as YAML that loads back to the same
 * configuration (--print-config). */
void RCFG_PrintConfig(const hf_config *cfg, FILE *out);

/* One part of a whole file (RCFG_LoadConfig, every section checked), for
 * callers that need only that part. RCFG_LoadJointMap fails if the file
 * has no joints:. Each returns 0, or -1 with the message in err. */
int RCFG_Load(const char *path, hf_robot *robot, char *err, size_t err_len);
int RCFG_LoadString(const char *text, size_t len, const char *name, hf_robot *robot, char *err,
                    size_t err_len);
int RCFG_LoadJointMap(const char *path, jm_map *map, char *err, size_t err_len);
int RCFG_LoadJointMapString(const char *text, size_t len, const char *name, jm_map *map,
                            char *err, size_t err_len);
int RCFG_LoadDaemon(const char *path, hf_daemon_settings *s, char *err, size_t err_len);
int RCFG_LoadDaemonString(const char *text, size_t len, const char *name, hf_daemon_settings *s,
                          char *err, size_t err_len);

#endif
