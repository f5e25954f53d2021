/* test_fault_eval.c: the fault evaluation (daemon/core/faults.c) on its own:
 * hand-made inputs, no controller, no bus. Each rule of docs/design.md
 * section 5 as a case that the old or a wrong rule would fail. */
#include <math.h>
#include <string.h>

#include "config/robot_config.h"
#include "daemon/core/faults.h"
#include "drivers/cia402_frame.h"
#include "test_util.h"

static hf_config cfg;
static flt_state st;
static flt_inputs in;
static motor_state motors[JM_MOTORS];
static motor_feedback feedback[JM_MOTORS];
static int heard[JM_MOTORS];
static flt_detail d[SAF_F_COUNT];
static fd_result result;

/* Motors enabled at t = 1 s, every one answering at `now`, a fresh body
 * state solved ok. */
static void setup_with(const char *file)
{
  char err[512];
  ck_assert_msg(RCFG_LoadConfig(file, &cfg, err, sizeof err) == 0, "%s", err);
  FLT_Init(&st);
  memset(&in, 0, sizeof in);
  memset(feedback, 0, sizeof feedback);
  memset(&result, 0, sizeof result);
  for (int m = 0; m < JM_MOTORS; m++) {
    MOT_InitState(&motors[m]);
    heard[m] = 1;
  }
  in.map = &cfg.map;
  in.set = &cfg.daemon;
  in.motors = motors;
  in.feedback = feedback;
  in.heard = heard;
  in.motors_enabled = 1;
  in.enable_time = 1.0;
  in.have_body = 1;
  in.input.reason = BODY_OK;
  in.result = &result;
  FLT_Enabled(&st, 1.0);
}

static void all_answer(double now)
{
  for (int m = 0; m < JM_MOTORS; m++)
    motors[m].last_rx = now;
}

static uint32_t eval(double now)
{
  in.body_rx_time = now - 0.001;
  memset(d, 0, sizeof d);
  return FLT_Evaluate(&st, &in, now, d);
}

START_TEST(input_and_solver_faults)
{
  setup_with(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  all_answer(2.0);
  ck_assert_uint_eq(eval(2.0), 0);
  /* stale: the body state older than input_timeout_ms (50) */
  in.body_rx_time = 2.0 - 0.051;
  memset(d, 0, sizeof d);
  ck_assert_uint_eq(FLT_Evaluate(&st, &in, 2.0, d), 1u << SAF_F_STALE);
  ck_assert_double_eq_tol(d[SAF_F_STALE].value, 0.051, 1e-12);
  /* a stale input hides the solver's verdicts on it */
  result.status = FD_UNREACHABLE;
  memset(d, 0, sizeof d);
  ck_assert_uint_eq(FLT_Evaluate(&st, &in, 2.0, d), 1u << SAF_F_STALE);
  ck_assert_uint_eq(eval(2.0), 1u << SAF_F_UNREACHABLE);
  ck_assert(d[SAF_F_UNREACHABLE].from_solver && d[SAF_F_UNREACHABLE].solver.status == FD_UNREACHABLE);
  /* infeasible: only after more than infeasible_cycles (10) ticks */
  result.status = FD_INFEASIBLE;
  in.infeasible_run = 10;
  ck_assert_uint_eq(eval(2.0), 0);
  in.infeasible_run = 11;
  ck_assert_uint_eq(eval(2.0), 1u << SAF_F_INFEASIBLE);
  ck_assert_int_eq(d[SAF_F_INFEASIBLE].cycles, 11);
  /* an invalid body state is named by its verdict, not the solver's */
  result.status = FD_OK;
  in.input.reason = BODY_R_QUATERNION;
  ck_assert_uint_eq(eval(2.0), 1u << SAF_F_INVALID);
  ck_assert(!d[SAF_F_INVALID].from_solver && d[SAF_F_INVALID].input.reason == BODY_R_QUATERNION);
}
END_TEST

START_TEST(silence_after_the_grace_only)
{
  setup_with(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  /* nobody has answered yet: within one motor_timeout (20 ms) of the
   * enable that is no fault, after it motor 0 is the first silent one */
  ck_assert_uint_eq(eval(1.019), 0);
  ck_assert_uint_eq(eval(1.021), 1u << SAF_F_MOTOR);
  ck_assert_int_eq(d[SAF_F_MOTOR].code, FLT_MF_SILENT);
  ck_assert_int_eq(d[SAF_F_MOTOR].motor, 1);
  ck_assert_double_eq(d[SAF_F_MOTOR].value, -1.0);   /* never answered */
  all_answer(2.0);
  motors[7].last_rx = 2.0 - 0.021;
  ck_assert_uint_eq(eval(2.0), 1u << SAF_F_MOTOR);
  ck_assert_int_eq(d[SAF_F_MOTOR].motor, 8);
  ck_assert_double_eq_tol(d[SAF_F_MOTOR].value, 0.021, 1e-12);
  /* not enabled, or a dry run: nothing is judged */
  in.motors_enabled = 0;
  ck_assert_uint_eq(eval(2.0), 0);
  in.motors_enabled = 1;
  in.dry_run = 1;
  ck_assert_uint_eq(eval(2.0), 0);
}
END_TEST

START_TEST(drive_fault_latches_until_reset_and_report)
{
  setup_with(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  all_answer(2.0);
  feedback[4] = (motor_feedback){.has_error = 1, .error = 5};
  ck_assert_uint_eq(eval(2.0), 1u << SAF_F_MOTOR);
  ck_assert(d[SAF_F_MOTOR].latched && d[SAF_F_MOTOR].code == FLT_MF_DRIVE_ERROR);
  ck_assert_double_eq(d[SAF_F_MOTOR].value, 5.0);
  /* the drive reports no error any more: still latched */
  feedback[4].error = 0;
  all_answer(2.1);
  ck_assert_uint_eq(eval(2.1), 1u << SAF_F_MOTOR);
  ck_assert_uint_eq(st.drive_latched, 1u << 4);
  /* a signed CLEAR_FAULT: reset sent, latch forgotten */
  FLT_ResetSent(&st, 4, 2.2);
  FLT_ForgetLatches(&st);
  feedback[4].error = 5;            /* a report from before the reset took */
  motors[4].last_rx = 2.19;
  all_answer(2.21);
  motors[4].last_rx = 2.19;
  ck_assert_uint_eq(eval(2.21), 1u << SAF_F_MOTOR);   /* active, not latched again */
  ck_assert(!d[SAF_F_MOTOR].latched);
  ck_assert_uint_eq(st.drive_latched, 0);
  /* the drive then says no fault; a fault after that is a new one: latched */
  feedback[4].error = 0;
  motors[4].last_rx = 2.22;
  ck_assert_uint_eq(eval(2.22), 0);
  feedback[4].error = 9;
  motors[4].last_rx = 2.23;
  ck_assert_uint_eq(eval(2.23), 1u << SAF_F_MOTOR);
  ck_assert(d[SAF_F_MOTOR].latched);
  ck_assert_double_eq(d[SAF_F_MOTOR].value, 9.0);
}
END_TEST

START_TEST(reset_that_does_not_take_latches_after_the_budget)
{
  setup_with(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  all_answer(2.0);
  feedback[2] = (motor_feedback){.has_error = 1, .error = 3};
  eval(2.0);
  FLT_ResetSent(&st, 2, 2.0);
  FLT_ForgetLatches(&st);
  /* never a report without the fault: latched again once the bring-up
   * step's budget (100 ms x 3 tries) is over, not before */
  const double budget = cfg.daemon.bringup_timeout_s * cfg.daemon.bringup_tries;
  all_answer(2.0 + budget);
  eval(2.0 + budget);
  ck_assert_uint_eq(st.drive_latched, 0);
  all_answer(2.0 + budget + 0.01);
  eval(2.0 + budget + 0.01);
  ck_assert_uint_eq(st.drive_latched, 1u << 2);
}
END_TEST

/* A CiA 402 reset waits for its edge (the drive must be operational for
 * the controlword to carry it): while the request is pending the budget
 * does not run; it runs from the edge on. */
START_TEST(reset_budget_runs_from_the_edge_not_the_command)
{
  setup_with(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  all_answer(2.0);
  feedback[2] = (motor_feedback){.has_error = 1, .error = 3};
  eval(2.0);
  FLT_ResetSent(&st, 2, 2.0);
  FLT_ForgetLatches(&st);
  const double budget = cfg.daemon.bringup_timeout_s * cfg.daemon.bringup_tries;
  motors[2].fault_reset_request = 1;   /* the edge has not gone out */
  for (double t = 2.0; t <= 2.0 + 2.0 * budget; t += 0.05) {
    all_answer(t);
    eval(t);
    ck_assert_msg(st.drive_latched == 0, "latched again at %.2f s, before the reset went out", t);
  }
  const double edge = 2.0 + 2.0 * budget + 0.05;
  all_answer(edge);
  eval(edge);                          /* the last tick the request is pending */
  motors[2].fault_reset_request = 0;   /* the edge went out */
  all_answer(edge + budget - 0.01);
  eval(edge + budget - 0.01);
  ck_assert_uint_eq(st.drive_latched, 0);
  all_answer(edge + budget + 0.01);
  eval(edge + budget + 0.01);
  ck_assert_uint_eq(st.drive_latched, 1u << 2);   /* it did not take: latched */
}
END_TEST

START_TEST(cia402_bringup_heartbeat_and_reboot)
{
  setup_with(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-cia402.yaml");
  const int m = 10;
  /* during a bring-up silence is not judged; a failed one is a latched fault */
  for (int k = 0; k < JM_MOTORS; k++)
    motors[k].bringup = MOT_BU_SDO;
  ck_assert_uint_eq(eval(1.5), 0);
  motors[m].bringup = MOT_BU_FAILED;
  motors[m].sdo_abort = 0x06020000;
  ck_assert_uint_eq(eval(1.5), 1u << SAF_F_MOTOR);
  ck_assert(d[SAF_F_MOTOR].code == FLT_MF_BRINGUP && d[SAF_F_MOTOR].latched);
  ck_assert_double_eq(d[SAF_F_MOTOR].value, (double)0x06020000);
  /* ready, answering, heartbeats flowing */
  for (int k = 0; k < JM_MOTORS; k++) {
    motors[k].bringup = MOT_BU_READY;
    motors[k].have_nmt = 1;
    motors[k].nmt_state = CIA_STATE_OPERATIONAL;
    motors[k].last_heartbeat = 1.6;
  }
  all_answer(1.6);
  ck_assert_uint_eq(eval(1.6), 0);
  /* heartbeats stop: after heartbeat_timeout_ms (300) from the bring-up's end */
  all_answer(1.85);
  ck_assert_uint_eq(eval(1.85), 0);
  all_answer(1.95);
  for (int k = 0; k < JM_MOTORS; k++)
    motors[k].last_heartbeat = 1.9;
  motors[m].last_heartbeat = 1.6;
  ck_assert_uint_eq(eval(1.95), 1u << SAF_F_MOTOR);
  ck_assert_int_eq(d[SAF_F_MOTOR].code, FLT_MF_HEARTBEAT);
  ck_assert_int_eq(d[SAF_F_MOTOR].motor, m + 1);
  /* a pre-operational heartbeat after the bring-up: it rebooted */
  motors[m].last_heartbeat = 1.96;
  motors[m].nmt_state = CIA_STATE_PRE_OPERATIONAL;
  all_answer(1.96);
  ck_assert_uint_eq(eval(1.96), 1u << SAF_F_MOTOR);
  ck_assert_int_eq(d[SAF_F_MOTOR].code, FLT_MF_REBOOTED);
  ck_assert(st.reinit_pending[m]);
  /* brought up again: the pre-operational heartbeat that told of the
   * reboot, still its newest, is not a second one */
  motors[m].bringup = MOT_BU_SDO;
  all_answer(1.965);
  ck_assert_uint_eq(eval(1.965), 1u << SAF_F_MOTOR);   /* rebooted until that bring-up is done */
  ck_assert_int_eq(d[SAF_F_MOTOR].code, FLT_MF_REBOOTED);
  motors[m].bringup = MOT_BU_READY;
  all_answer(1.97);
  ck_assert_uint_eq(eval(1.97), 0);
  ck_assert(!st.rebooted[m]);
  all_answer(1.975);
  ck_assert_uint_eq(eval(1.975), 0);
  /* a CiA 402 fault state is a latched drive fault, named by its statusword */
  motors[3].have_statusword = 1;
  motors[3].statusword = CIA_SW_FAULT;
  ck_assert_uint_eq(eval(1.98), 1u << SAF_F_MOTOR);
  ck_assert(d[SAF_F_MOTOR].code == FLT_MF_STATE_FAULT && d[SAF_F_MOTOR].latched);
  ck_assert_int_eq(d[SAF_F_MOTOR].motor, 4);
}
END_TEST

START_TEST(bus_down_and_bus_off_hold)
{
  setup_with(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  flt_bus_health health[JM_MAX_BUSES];
  memset(health, 0, sizeof health);
  in.health = health;
  all_answer(2.0);
  ck_assert_uint_eq(eval(2.0), 0);
  health[3].down = 1;
  ck_assert_uint_eq(eval(2.0), 1u << SAF_F_BUS);
  ck_assert(d[SAF_F_BUS].bus == 4 && d[SAF_F_BUS].code == FLT_BF_DOWN);
  health[3].down = 0;
  health[1].bus_off = 1;   /* a new bus-off frame: a fault for FLT_BUS_OFF_HOLD */
  ck_assert_uint_eq(eval(2.0), 1u << SAF_F_BUS);
  ck_assert(d[SAF_F_BUS].bus == 2 && d[SAF_F_BUS].code == FLT_BF_BUS_OFF);
  all_answer(2.0 + FLT_BUS_OFF_HOLD * 0.9);
  ck_assert_uint_eq(eval(2.0 + FLT_BUS_OFF_HOLD * 0.9), 1u << SAF_F_BUS);
  all_answer(2.0 + FLT_BUS_OFF_HOLD * 1.1);
  ck_assert_uint_eq(eval(2.0 + FLT_BUS_OFF_HOLD * 1.1), 0);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("fault_eval");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, input_and_solver_faults);
  tcase_add_test(tc, silence_after_the_grace_only);
  tcase_add_test(tc, drive_fault_latches_until_reset_and_report);
  tcase_add_test(tc, reset_that_does_not_take_latches_after_the_budget);
  tcase_add_test(tc, reset_budget_runs_from_the_edge_not_the_command);
  tcase_add_test(tc, cia402_bringup_heartbeat_and_reboot);
  tcase_add_test(tc, bus_down_and_bus_off_hold);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
