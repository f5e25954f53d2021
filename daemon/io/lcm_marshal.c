/* lcm_marshal.c: the core's messages to and from LCM's (see lcm_marshal.h). */
#include "daemon/io/lcm_marshal.h"

#include <string.h>

/* The core's numbers are the wire's: these hold them together. */
_Static_assert(BODY_SWING == HEXFORCE_BODY_STATE_T_SWING && BODY_STANCE == HEXFORCE_BODY_STATE_T_STANCE &&
                   BODY_UNLOADING == HEXFORCE_BODY_STATE_T_UNLOADING &&
                   BODY_LOADING == HEXFORCE_BODY_STATE_T_LOADING,
               "body_msg modes are body_state_t's");
_Static_assert(sizeof(((hexforce_force_distribution_t *)0)->kkt) == sizeof(((ctl_forces_msg *)0)->kkt),
               "force_distribution_t.kkt holds the certificate's conditions");
_Static_assert(FD_OK == HEXFORCE_FORCE_DISTRIBUTION_T_OK &&
                   FD_INFEASIBLE == HEXFORCE_FORCE_DISTRIBUTION_T_INFEASIBLE &&
                   FD_UNREACHABLE == HEXFORCE_FORCE_DISTRIBUTION_T_UNREACHABLE &&
                   FD_DEGENERATE == HEXFORCE_FORCE_DISTRIBUTION_T_DEGENERATE &&
                   FD_INVALID == HEXFORCE_FORCE_DISTRIBUTION_T_INVALID,
               "fd_status is force_distribution_t's status");
_Static_assert(SAF_IDLE == HEXFORCE_STATUS_T_IDLE && SAF_RUNNING == HEXFORCE_STATUS_T_RUNNING &&
                   SAF_SAFE == HEXFORCE_STATUS_T_SAFE && SAF_ESTOP == HEXFORCE_STATUS_T_ESTOP,
               "saf_state is status_t's state");
_Static_assert(JM_MOTORS == 18 && HF_LEGS == 6, "the messages' arrays are 18 motors, 6 legs");

int LMS_DecodeBody(const void *data, int len, body_msg *out)
{
  hexforce_body_state_t m;
  if (len < 0 || hexforce_body_state_t_decode(data, 0, len, &m) < 0)
    return -1;
  out->utime = m.utime;
  out->seq = m.seq;
  memcpy(out->position, m.position, sizeof out->position);
  memcpy(out->orientation, m.orientation, sizeof out->orientation);
  memcpy(out->feet, m.feet, sizeof out->feet);
  memcpy(out->mode, m.mode, sizeof out->mode);
  out->delta = m.delta;
  out->loading = m.loading;
  memcpy(out->foot_velocity, m.foot_velocity, sizeof out->foot_velocity);
  memcpy(out->load, m.load, sizeof out->load);
  memcpy(out->normals, m.normals, sizeof out->normals);
  return 0;
}

void LMS_BodyMessage(const body_msg *in, hexforce_body_state_t *out)
{
  out->utime = in->utime;
  out->seq = in->seq;
  memcpy(out->position, in->position, sizeof out->position);
  memcpy(out->orientation, in->orientation, sizeof out->orientation);
  memcpy(out->feet, in->feet, sizeof out->feet);
  memcpy(out->mode, in->mode, sizeof out->mode);
  out->delta = in->delta;
  out->loading = in->loading;
  memcpy(out->foot_velocity, in->foot_velocity, sizeof out->foot_velocity);
  memcpy(out->load, in->load, sizeof out->load);
  memcpy(out->normals, in->normals, sizeof out->normals);
}

void LMS_BodyState(controller *c, const void *data, int len, double now)
{
  body_msg m;
  if (LMS_DecodeBody(data, len, &m) != 0)
    CTL_BodyMalformed(c, len, now);
  else
    CTL_BodyState(c, &m, now);
}

/* Decodes a command packet into *msg (free it with decode_cleanup).
 * Returns 0, or -1 if it is malformed. lcm-gen's decoder (LCM 1.3.1)
 * mallocs a string's length as the packet states it before checking it
 * against the packet (found by fuzzing): a forged length would allocate up
 * to 2 GiB, locked by mlockall. So the reason's length is checked first:
 * fingerprint 8, utime 8, command 1, then the string's int32 length (with
 * its NUL), then counter 8, value 8, mac 32. */
static int decode_command(const void *data, int len, hexforce_command_t *msg)
{
  const uint8_t *b = data;
  const long need_after = 8 + 8 + 32;   /* counter, value, mac */
  long slen = 0;
  if (len >= 21) {
    slen = (long)((uint32_t)b[17] << 24 | (uint32_t)b[18] << 16 | (uint32_t)b[19] << 8 | b[20]);
    if (slen < 1 || slen > (long)len - 21 - need_after)
      len = -1;
  } else {
    len = -1;
  }
  memset(msg, 0, sizeof *msg);
  if (len < 0 || hexforce_command_t_decode(data, 0, len, msg) < 0) {
    /* lcm-gen's decoder returns early on a truncated packet without freeing
     * the reason it has already allocated (found by fuzzing): free it here,
     * or every malformed command would leak */
    hexforce_command_t_decode_cleanup(msg);
    return -1;
  }
  msg->reason[slen - 1] = '\0';   /* the decoder copies the bytes, NUL or not (fuzzing) */
  return 0;
}

int LMS_Command(cgt_gate *g, const void *data, int len, double now, cgt_command *out)
{
  hexforce_command_t msg;
  if (decode_command(data, len, &msg) != 0) {
    CGT_Malformed(g);
    return 0;
  }
  cgt_packet p = {.utime = msg.utime, .command = msg.command, .reason = msg.reason,
                  .counter = msg.counter, .value = msg.value};
  memcpy(p.mac, msg.mac, sizeof p.mac);
  const int through = CGT_Command(g, &p, now, out);
  hexforce_command_t_decode_cleanup(&msg);
  return through;
}

void LMS_Forces(const ctl_forces_msg *in, hexforce_force_distribution_t *out)
{
  out->utime = in->utime;
  out->body_seq = in->body_seq;
  memcpy(out->forces, in->forces, sizeof out->forces);
  out->method = in->method == HF_METHOD_QP     ? HEXFORCE_FORCE_DISTRIBUTION_T_QP
                : in->method == HF_METHOD_PINV ? HEXFORCE_FORCE_DISTRIBUTION_T_PINV
                                               : HEXFORCE_FORCE_DISTRIBUTION_T_REDUCED;
  out->status = (int8_t)in->status;
  out->reason = (char *)(in->reason ? in->reason : "");   /* LCM's encode only reads it */
  out->objective = in->objective;
  out->residual = in->residual;
  out->solve_ns = in->solve_ns;
  out->certified = in->certified != 0;
  memcpy(out->kkt, in->kkt, sizeof out->kkt);
}

void LMS_JointCommand(const ctl_joint_command_msg *in, hexforce_joint_command_t *out)
{
  out->utime = in->utime;
  memcpy(out->q, in->q, sizeof out->q);
  memcpy(out->qd, in->qd, sizeof out->qd);
  memcpy(out->kp, in->kp, sizeof out->kp);
  memcpy(out->kd, in->kd, sizeof out->kd);
  memcpy(out->tau, in->tau, sizeof out->tau);
  for (int m = 0; m < JM_MOTORS; m++)
    out->clamped[m] = (int8_t)in->clamped[m];
}

void LMS_JointState(const ctl_joint_state_msg *in, hexforce_joint_state_t *out)
{
  out->utime = in->utime;
  memcpy(out->q, in->q, sizeof out->q);
  memcpy(out->qd, in->qd, sizeof out->qd);
  memcpy(out->tau, in->tau, sizeof out->tau);
  memcpy(out->temperature, in->temperature, sizeof out->temperature);
  memcpy(out->error, in->error, sizeof out->error);
  memcpy(out->age_us, in->age_us, sizeof out->age_us);
}

void LMS_Status(const ctl_status_msg *core, const cgt_status *gate, hexforce_status_t *out)
{
  /* LCM's encode only reads what these point to: the casts lose no const in use */
  out->utime = core->utime;
  out->state = (int8_t)core->state;
  out->reason = (char *)core->reason;
  out->nfaults = core->nfaults;
  out->faults = (char **)core->faults;
  out->input_age_us = core->input_age_us;
  out->torque_scale = core->torque_scale;
  out->ticks = core->ticks;
  out->dry_run = (int8_t)core->dry_run;
  out->inputs_received = core->inputs_received;
  out->inputs_used = core->inputs_used;
  out->inputs_superseded = core->inputs_superseded;
  out->nrejects = core->nrejects;
  out->reject_reason = (char **)core->reject_reason;
  out->reject_count = (int64_t *)core->reject_count;
  out->infeasible_ticks = core->infeasible_ticks;
  out->setpoints_clamped = core->setpoints_clamped;
  out->setpoints_replaced = core->setpoints_replaced;
  out->noutcomes = gate->outcomes.n;
  out->outcome_counter = (int64_t *)gate->outcomes.counter;
  out->outcome_command = (int32_t *)gate->outcomes.command;
  out->outcome = (char **)gate->outcomes.name;
  out->estop_recorded = (int8_t)gate->estop_recorded;
  out->commands_received = gate->commands_received;
  out->commands_rejected = gate->commands_rejected;
  out->commands_unsigned = gate->commands_unsigned;
  out->commands_bad_mac = gate->commands_bad_mac;
  out->commands_replayed = gate->commands_replayed;
}
