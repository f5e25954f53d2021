/* test_lcm_marshal.c: the core's structs to and from LCM's
 * (daemon/io/lcm_marshal.h): every field across, both ways, and what does
 * not decode refused. */
#include <check.h>
#include <math.h>
#include <string.h>

#include "daemon/core/command_gate.h"
#include "daemon/io/lcm_marshal.h"
#include "test_util.h"

static void some_body(body_msg *m)
{
  memset(m, 0, sizeof *m);
  m->utime = 123456789;
  m->seq = 42;
  for (int r = 0; r < 3; r++)
    m->position[r] = 0.1 * (r + 1);
  m->orientation[0] = 0.5;
  m->orientation[1] = -0.5;
  m->orientation[2] = 0.5;
  m->orientation[3] = -0.5;
  for (int j = 0; j < 6; j++) {
    for (int r = 0; r < 3; r++) {
      m->feet[j][r] = j + 0.01 * r;
      m->normals[j][r] = r == 2 ? 1.0 : 0.001 * j;
    }
    m->mode[j] = (int8_t)(1 + j % 2);   /* nonzero, as every field here: */
    m->load[j] = -10.0 * (j + 1);        /* one left behind stays 0 */
  }
  m->delta = 0.375;
}

START_TEST(body_round_trip_every_field)
{
  body_msg in, out;
  some_body(&in);
  hexforce_body_state_t wire;
  LMS_BodyMessage(&in, &wire);
  uint8_t buf[1024];
  const int n = hexforce_body_state_t_encode(buf, 0, sizeof buf, &wire);
  ck_assert_int_gt(n, 0);
  memset(&out, 0, sizeof out);   /* padding as in's */
  ck_assert_int_eq(LMS_DecodeBody(buf, n, &out), 0);
  ck_assert_int_eq(memcmp(&in, &out, sizeof in), 0);   /* every byte: no field left behind */
}
END_TEST

START_TEST(body_that_does_not_decode_refused)
{
  body_msg out;
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  ck_assert_int_eq(LMS_DecodeBody(junk, sizeof junk, &out), -1);
  ck_assert_int_eq(LMS_DecodeBody(junk, -1, &out), -1);
  /* a command_t on the body state's channel: another fingerprint */
  hexforce_command_t c = {.command = 1, .reason = (char *)"x"};
  uint8_t buf[128];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  ck_assert_int_eq(LMS_DecodeBody(buf, n, &out), -1);
  /* a body state cut short */
  body_msg in;
  some_body(&in);
  hexforce_body_state_t wire;
  LMS_BodyMessage(&in, &wire);
  uint8_t whole[1024];
  const int m = hexforce_body_state_t_encode(whole, 0, sizeof whole, &wire);
  ck_assert_int_eq(LMS_DecodeBody(whole, m - 1, &out), -1);
}
END_TEST

START_TEST(forces_method_status_and_reason)
{
  static const struct { hf_method method; int8_t wire; } METHODS[] = {
      {HF_METHOD_REDUCED, HEXFORCE_FORCE_DISTRIBUTION_T_REDUCED},
      {HF_METHOD_QP, HEXFORCE_FORCE_DISTRIBUTION_T_QP},
      {HF_METHOD_PINV, HEXFORCE_FORCE_DISTRIBUTION_T_PINV},
  };
  for (size_t k = 0; k < sizeof METHODS / sizeof METHODS[0]; k++) {
    ctl_forces_msg in = {.utime = 7, .body_seq = 9, .method = METHODS[k].method, .status = FD_INFEASIBLE,
                         .reason = "why", .objective = 1.5, .residual = 1e-9, .solve_ns = 800};
    for (int j = 0; j < HF_LEGS; j++)
      for (int r = 0; r < 3; r++)
        in.forces[j][r] = 10.0 * j + r;
    hexforce_force_distribution_t out;
    memset(&out, 0, sizeof out);
    LMS_Forces(&in, &out);
    ck_assert_int_eq(out.method, METHODS[k].wire);
    ck_assert_int_eq(out.status, HEXFORCE_FORCE_DISTRIBUTION_T_INFEASIBLE);
    ck_assert_str_eq(out.reason, "why");
    ck_assert(out.utime == 7 && out.body_seq == 9 && out.objective == 1.5 && out.residual == 1e-9 &&
              out.solve_ns == 800);
    ck_assert_int_eq(memcmp(out.forces, in.forces, sizeof out.forces), 0);
  }
  ctl_forces_msg none = {.reason = NULL};
  hexforce_force_distribution_t out;
  LMS_Forces(&none, &out);
  ck_assert_str_eq(out.reason, "");   /* never a NULL string for LCM's encoder */
}
END_TEST

START_TEST(joint_messages_every_motor)
{
  ctl_joint_command_msg jc;
  ctl_joint_state_msg js;
  memset(&jc, 0, sizeof jc);
  memset(&js, 0, sizeof js);
  jc.utime = js.utime = 11;
  for (int m = 0; m < JM_MOTORS; m++) {
    jc.q[m] = m;
    jc.qd[m] = -m;
    jc.kp[m] = 30 + m;
    jc.kd[m] = 1 + m;
    jc.tau[m] = 0.5 * m;
    jc.clamped[m] = (uint8_t)(m % 32);
    js.q[m] = 0.1 * m;
    js.qd[m] = m == 5 ? NAN : 0.2 * m;
    js.tau[m] = 0.3 * m;
    js.temperature[m] = 20 + m;
    js.error[m] = m;
    js.age_us[m] = m == 17 ? -1 : 100 * m;
  }
  hexforce_joint_command_t wc;
  hexforce_joint_state_t ws;
  LMS_JointCommand(&jc, &wc);
  LMS_JointState(&js, &ws);
  for (int m = 0; m < JM_MOTORS; m++) {
    ck_assert(wc.q[m] == jc.q[m] && wc.qd[m] == jc.qd[m] && wc.kp[m] == jc.kp[m] && wc.kd[m] == jc.kd[m] &&
              wc.tau[m] == jc.tau[m] && wc.clamped[m] == (int8_t)jc.clamped[m]);
    ck_assert(ws.q[m] == js.q[m] && ws.tau[m] == js.tau[m] && ws.temperature[m] == js.temperature[m] &&
              ws.error[m] == js.error[m] && ws.age_us[m] == js.age_us[m]);
  }
  ck_assert(isnan(ws.qd[5]));
  ck_assert(wc.utime == 11 && ws.utime == 11);
}
END_TEST

START_TEST(status_from_core_and_gate)
{
  ctl_status_msg core;
  memset(&core, 0, sizeof core);
  core.utime = 99;
  core.state = SAF_ESTOP;
  core.reason = "estop command";
  core.nfaults = 2;
  core.faults[0] = "a";
  core.faults[1] = "b";
  core.input_age_us = 5;
  core.torque_scale = 0.25;
  core.ticks = 1000;
  core.dry_run = 1;
  core.inputs_received = 10;
  core.inputs_used = 7;
  core.inputs_superseded = 2;
  core.nrejects = BODY_R_COUNT - 1;
  for (int r = 0; r < core.nrejects; r++) {
    core.reject_reason[r] = BODY_ReasonName((body_reason)(r + 1));
    core.reject_count[r] = r;
  }
  core.infeasible_ticks = 3;
  core.setpoints_clamped = 4;
  core.setpoints_replaced = 5;
  cgt_status gate;
  memset(&gate, 0, sizeof gate);
  gate.outcomes.n = 2;
  gate.outcomes.counter[1] = 77;
  gate.outcomes.command[1] = SAF_CMD_CLEAR_FAULT;
  gate.outcomes.name[0] = "accepted";
  gate.outcomes.name[1] = "bad_mac";
  gate.estop_recorded = -1;
  gate.commands_received = 8;
  gate.commands_rejected = 6;
  gate.commands_unsigned = 1;
  gate.commands_bad_mac = 2;
  gate.commands_replayed = 3;
  hexforce_status_t st;
  memset(&st, 0, sizeof st);
  LMS_Status(&core, &gate, &st);
  ck_assert(st.utime == 99 && st.state == HEXFORCE_STATUS_T_ESTOP && !strcmp(st.reason, "estop command"));
  ck_assert(st.nfaults == 2 && !strcmp(st.faults[1], "b"));
  ck_assert(st.input_age_us == 5 && st.torque_scale == 0.25 && st.ticks == 1000 && st.dry_run == 1);
  ck_assert(st.inputs_received == 10 && st.inputs_used == 7 && st.inputs_superseded == 2);
  ck_assert_int_eq(st.nrejects, BODY_R_COUNT - 1);
  ck_assert_str_eq(st.reject_reason[0], "malformed");
  ck_assert(st.reject_count[2] == 2);
  ck_assert(st.infeasible_ticks == 3 && st.setpoints_clamped == 4 && st.setpoints_replaced == 5);
  ck_assert(st.noutcomes == 2 && st.outcome_counter[1] == 77 && st.outcome_command[1] == SAF_CMD_CLEAR_FAULT);
  ck_assert_str_eq(st.outcome[1], "bad_mac");
  ck_assert(st.estop_recorded == -1 && st.commands_received == 8 && st.commands_rejected == 6 &&
            st.commands_unsigned == 1 && st.commands_bad_mac == 2 && st.commands_replayed == 3);
  /* and it encodes: the strings and arrays it points to are whole */
  uint8_t buf[4096];
  ck_assert_int_gt(hexforce_status_t_encode(buf, 0, sizeof buf, &st), 0);
}
END_TEST

START_TEST(command_packets_through_the_gate)
{
  cgt_gate *g = CGT_Initialise(1);
  ck_assert_ptr_nonnull(g);
  cgt_command cmd;
  hexforce_command_t c = {.utime = 1, .command = HEXFORCE_COMMAND_T_ESTOP, .reason = (char *)"test", .counter = 5};
  uint8_t buf[256];
  int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  ck_assert_int_eq(LMS_Command(g, buf, n, 1.0, &cmd), 1);
  ck_assert_int_eq(cmd.command, SAF_CMD_ESTOP);
  ck_assert_str_eq(cmd.reason, "test");
  /* a forged reason length (2 GiB) is refused before the decoder sees it */
  uint8_t forged[256];
  memcpy(forged, buf, (size_t)n);
  forged[17] = 0x7f;
  ck_assert_int_eq(LMS_Command(g, forged, n, 1.0, &cmd), 0);
  /* a truncated one, and junk */
  ck_assert_int_eq(LMS_Command(g, buf, n - 3, 1.0, &cmd), 0);
  ck_assert_int_eq(LMS_Command(g, buf, 4, 1.0, &cmd), 0);
  /* an unknown command decodes, and the gate refuses it */
  c.command = 42;
  n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  ck_assert_int_eq(LMS_Command(g, buf, n, 1.0, &cmd), 0);
  const cgt_counters *k = CGT_Counters(g);
  ck_assert_int_eq(k->received, 5);
  ck_assert_int_eq(k->rejected, 4);
  CGT_Finalise(g);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("lcm_marshal");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, body_round_trip_every_field);
  tcase_add_test(tc, body_that_does_not_decode_refused);
  tcase_add_test(tc, forces_method_status_and_reason);
  tcase_add_test(tc, joint_messages_every_motor);
  tcase_add_test(tc, status_from_core_and_gate);
  tcase_add_test(tc, command_packets_through_the_gate);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
