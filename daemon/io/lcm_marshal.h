/*
 * lcm_marshal.h: the core's messages (daemon/core/ctl_messages.h,
 * body_input.h, the gate's status) to and from the LCM wire structs
 * (LMS_ prefix). The one place the daemon's core meets lcmtypes/: the
 * core fills its own structs, and the I/O side marshals them here before
 * LCM encodes them. Copies only: no allocation, no system call (the loop
 * thread marshals every tick).
 */
#ifndef HEXFORCE_DAEMON_IO_LCM_MARSHAL_H
#define HEXFORCE_DAEMON_IO_LCM_MARSHAL_H

#include "daemon/core/command_gate.h"
#include "daemon/core/controller.h"
#include "daemon/core/ctl_messages.h"
#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"
#include "hexforce_force_distribution_t.h"
#include "hexforce_joint_command_t.h"
#include "hexforce_joint_state_t.h"
#include "hexforce_status_t.h"

/* A HEXFORCE_BODY_STATE packet into *out. Returns 0, or -1 if it does not
 * decode as body_state_t (a packet of another type fails on the
 * fingerprint; body_state_t has no strings or variable arrays, so
 * decoding allocates nothing). */
int LMS_DecodeBody(const void *data, int len, body_msg *out);

/* The packet, decoded, to the controller (CTL_BodyState), or counted as
 * malformed (CTL_BodyMalformed). */
void LMS_BodyState(controller *c, const void *data, int len, double now);

/* The inverse of LMS_DecodeBody's field copy (for the tools and tests that
 * publish what the core takes). */
void LMS_BodyMessage(const body_msg *in, hexforce_body_state_t *out);

/* A HEXFORCE_COMMAND packet, decoded, through the gate (CGT_Command), or
 * counted as malformed (CGT_Malformed). Returns CGT_Command's answer (1:
 * the command in *out for the loop), 0 for a packet that did not decode. */
int LMS_Command(cgt_gate *g, const void *data, int len, double now, cgt_command *out);

/* The core's message into the wire struct. out's reason points into in's
 * (kept until in changes). */
void LMS_Forces(const ctl_forces_msg *in, hexforce_force_distribution_t *out);
void LMS_JointCommand(const ctl_joint_command_msg *in, hexforce_joint_command_t *out);
void LMS_JointState(const ctl_joint_state_msg *in, hexforce_joint_state_t *out);

/* The controller's and the gate's parts of the status into *out (its
 * strings and arrays point into core and gate: kept until they change);
 * the loop's and the buses' fields are the caller's. */
void LMS_Status(const ctl_status_msg *core, const cgt_status *gate, hexforce_status_t *out);

#endif
