/*
 * joint_map.h: which motor drives each of the 18 joints: interface, node
 * id, protocol, motor model, direction, zero offset and gear ratio; and the
 * CAN interfaces with their bitrates. Filled from the YAML configuration by
 * config/robot_config.c (RCFG_LoadJointMap); checked here.
 *
 * Joint angle q (the leg model's convention) and motor position m relate by
 *   m = direction * gear_ratio * q + zero_offset
 * and joint torque tau and motor torque t by t = direction * tau / gear_ratio.
 * Motor index = 3 (leg - 1) + (joint - 1), as docs/design.md section 2.
 */
#ifndef HEXFORCE_DRIVERS_JOINT_MAP_H
#define HEXFORCE_DRIVERS_JOINT_MAP_H

#include <stddef.h>
#include <stdint.h>

#include "drivers/bus_budget.h"
#include "drivers/motor.h"

#define JM_MOTORS 18
#define JM_MAX_BUSES BB_MAX_BUSES
#define JM_BUILTIN_MODELS (1 + MOT_ROBSTRIDE_NMODELS + MOT_DAMIAO_NMODELS)   /* AK80-9, RS00..RS06, DM-J */
#define JM_MAX_MODELS (JM_BUILTIN_MODELS + 8)

typedef struct {
  char name[16];
  double bitrate;                /* bit/s */
} jm_bus;

typedef struct {
  int present;                   /* listed in the configuration */
  int bus;                       /* index into jm_map.buses */
  const motor_driver *driver;    /* protocol */
  motor_config motor;            /* node id, master id, MIT ranges and reply length, CiA 402
                                  * scaling */
  int direction;                 /* +1 or -1 */
  double zero_offset;            /* motor rad at joint zero */
  double gear_ratio;             /* motor turns per joint turn, > 0 */
  int line;                      /* where it was configured, for messages */
} jm_motor;

typedef struct {
  jm_bus buses[JM_MAX_BUSES];
  int nbus;
  jm_motor motors[JM_MOTORS];
  mit_ranges models[JM_MAX_MODELS];   /* the built-in ones, then configured ones */
  int nmodels;
  uint32_t master_id;            /* can.master_id: the MIT replies' id, a joint's default */
} jm_map;

/* An empty map that knows the built-in motor models. */
void JM_Init(jm_map *map);

/* The model called `name`, or NULL. */
const mit_ranges *JM_FindModel(const jm_map *map, const char *name);

/* Index of the bus called `name`, or -1. */
int JM_FindBus(const jm_map *map, const char *name);

/* Index of the bus called `name`, added with `bitrate` if absent; -1 if the
 * table is full or the name too long. */
int JM_AddBus(jm_map *map, const char *name, double bitrate);

/* Every joint present once; per bus one protocol of each id width, unique
 * ids (for MIT also unique in the low byte the replies carry), no motor's
 * id one that a motor answers from, and no two motors answering from one
 * id unless their protocol shares it (MIT's master id). Returns 0, or -1 with the reason in err naming the joint
 * ("leg 2 femur (motor 4): missing"). */
int JM_Check(const jm_map *map, char *err, size_t err_len);

/* Every joint's torque limit tau_max[motor] (N m, joint side) within what
 * its drive can apply: the drive's torque range x gear ratio. Returns 0, or
 * the first joint over it (its motor index + 1, for the line its joints[]
 * entry has) with the reason in err naming the joint. */
int JM_CheckTorqueLimits(const jm_map *map, const double tau_max[JM_MOTORS], char *err,
                         size_t err_len);

/* The bus budget of the map at `rate_hz` (heartbeats at heartbeat_hz for
 * CiA 402 nodes) into buses[map->nbus]. Returns as BB_Compute. */
int JM_Budget(const jm_map *map, double rate_hz, double heartbeat_hz, bb_bus *buses);

/* The CAN ids the motors on `bus` answer from (MIT: the master id; CiA 402:
 * TPDO1, TPDO2, SDO response, heartbeat; RobStride: the motor's id in bits
 * 15..8), for the transport's filters (CANT_OpenMasked), with the bits of
 * each that a filter compares in masks[] (the driver's reply_mask; 0 all;
 * masks may be NULL); selected[18] (NULL: all) limits it to some motors.
 * Returns the number of ids, or -1 if more than max. */
int JM_ReplyIds(const jm_map *map, int bus, const int *selected, uint32_t *ids, uint32_t *masks,
                int max);

/* The CAN ids the drives on `bus` listen to (an emulation's filters), each
 * once, with their masks as JM_ReplyIds. Returns the number of ids, or -1
 * if more than max. */
int JM_ListenIds(const jm_map *map, int bus, uint32_t *ids, uint32_t *masks, int max);

/* Motor-side setpoint from a joint-side one (direction, gear, offset). */
void JM_ToMotor(const jm_motor *m, const motor_setpoint *joint, motor_setpoint *motor);

/* Joint-side feedback from motor-side feedback. */
void JM_ToJoint(const jm_motor *m, const motor_feedback *motor, motor_feedback *joint);

/* Joint-side setpoint from a motor-side one (a decoded command): the
 * inverse of JM_ToMotor. */
void JM_SetpointToJoint(const jm_motor *m, const motor_setpoint *motor, motor_setpoint *joint);

#endif
