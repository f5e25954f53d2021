/*
 * sections.h: the sections of the configuration file and the modules that
 * own them (internal to config/). robot_config.c parses the file once and
 * hands each top-level key to its owner, from the table there; each owner
 * checks its own keys and prints them back (--print-config).
 *
 *   robot_section.c      name, gravity, body, leg, legs, contact, objective,
 *                        solver  -> hf_robot
 *   joint_map_section.c  can, motor_models, joints  -> jm_map
 *   daemon_settings.c    daemon  -> hf_daemon_settings (one key table)
 */
#ifndef HEXFORCE_CONFIG_SECTIONS_H
#define HEXFORCE_CONFIG_SECTIONS_H

#include <stdio.h>

#include "config/config_yaml.h"
#include "config/robot_config.h"

/* What the sections share while one file is read. */
typedef struct {
  hf_config *cfg;
  /* robot: the body geometry, applied before the per-leg overrides */
  double a, b;
  int have_a, have_b;
  /* joint map: the can: section, applied to the joints */
  double bitrate;
  unsigned master_id;
  int declared;          /* can.interfaces given: joints may name only those */
} cfg_build;

/* A top-level key's loader: 0, or -1 with the error in ld. */
typedef int (*cfg_section_fn)(cy_loader *ld, yaml_node_t *value, const char *key, cfg_build *b);

int RSEC_Name(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int RSEC_Gravity(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int RSEC_Body(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int RSEC_Leg(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int RSEC_Legs(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int RSEC_Contact(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int RSEC_Objective(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int RSEC_Solver(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
/* after the first pass: the body's hips (legs: overrides them next) */
void RSEC_PlaceHips(cfg_build *b);
void RSEC_Print(const hf_config *cfg, FILE *out);

int JMSEC_Can(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int JMSEC_Models(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
int JMSEC_Joints(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
/* after the first pass: one bitrate for every declared interface */
void JMSEC_ApplyBitrate(cfg_build *b);
void JMSEC_Print(const hf_config *cfg, FILE *out);

int DSEC_Daemon(cy_loader *ld, yaml_node_t *v, const char *key, cfg_build *b);
void DSEC_Print(const hf_daemon_settings *s, FILE *out);

#endif
