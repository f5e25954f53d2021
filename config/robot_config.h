/*
 * robot_config.h: the robot model from a YAML file (libyaml's document
 * API; no hand-written parser). Keys, types and units are documented in
 * config/paper-hexapod.yaml, which is also the default model.
 *
 * Errors read "FILE:LINE: KEY: reason", as a person fixing the file needs.
 */
#ifndef HEXFORCE_CONFIG_ROBOT_CONFIG_H
#define HEXFORCE_CONFIG_ROBOT_CONFIG_H

#include <stddef.h>

#include "control/robot.h"

/* The installed default model (config/paper-hexapod.yaml of the source tree
 * in a build tree). */
const char *RCFG_DefaultPath(void);

/* Loads `path` over the paper defaults into *robot. Returns 0 on success;
 * -1 on any error, with the message in err (always NUL-terminated) and
 * *robot untouched. */
int RCFG_Load(const char *path, hf_robot *robot, char *err, size_t err_len);

/* The same from a buffer; `name` stands for the file name in messages. */
int RCFG_LoadString(const char *text, size_t len, const char *name, hf_robot *robot, char *err,
                    size_t err_len);

/* The joint map (keys can, motor_models, joints) of the same file: which
 * motor drives each joint, on which interface, with which protocol. Checks
 * that all 18 joints are there once and no id repeats on a bus. Returns 0,
 * or -1 with "FILE:LINE: KEY: reason" in err. */
#include "drivers/joint_map.h"
int RCFG_LoadJointMap(const char *path, jm_map *map, char *err, size_t err_len);
int RCFG_LoadJointMapString(const char *text, size_t len, const char *name, jm_map *map,
                            char *err, size_t err_len);

/* The daemon: section (config/daemon_settings.h) over its defaults; an
 * absent section gives the defaults. Returns 0, or -1 with
 * "FILE:LINE: daemon.KEY: reason" in err and *s untouched. */
#include "config/daemon_settings.h"
int RCFG_LoadDaemon(const char *path, hf_daemon_settings *s, char *err, size_t err_len);
int RCFG_LoadDaemonString(const char *text, size_t len, const char *name, hf_daemon_settings *s,
                          char *err, size_t err_len);

#endif
