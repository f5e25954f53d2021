/* test_drive_emu.c: the replay's emulated drives (sim_replay/world/drive_emu.c)
 * answer the real drivers as real drives would: an MIT reply the driver
 * decodes to the commanded angle, a CiA 402 drive the driver brings up to
 * operation enabled through every SDO write, a fault injected and reset,
 * a muted drive silent. */
#include <math.h>
#include <string.h>

#include "config/robot_config.h"
#include "drivers/cia402_frame.h"
#include "drivers/damiao_frame.h"
#include "drivers/robstride_frame.h"
#include "sim_replay/world/drive_emu.h"
#include "test_util.h"

static jm_map map;
static demu emu;
static motor_state st[JM_MOTORS];
static motor_feedback fb[JM_MOTORS];

static void load(const char *file)
{
  char err[512];
  ck_assert_msg(RCFG_LoadJointMap(file, &map, err, sizeof err) == 0, "%s", err);
  ck_assert_int_eq(DEMU_Init(&emu, &map), 0);
  for (int m = 0; m < JM_MOTORS; m++)
    MOT_InitState(&st[m]);
}

/* Hands frames the host sent on `bus` to the drives and their answers to
 * the drivers (every motor of the bus, as the daemon demultiplexes).
 * Returns the number of answers. */
static int exchange(int bus, const hf_can_frame *frames, int n, double now)
{
  int answers = 0;
  for (int k = 0; k < n; k++) {
    hf_can_frame ans[32];
    const int got = DEMU_Receive(&emu, bus, &frames[k], ans, 32);
    answers += got;
    for (int a = 0; a < got; a++)
      for (int m = 0; m < JM_MOTORS; m++)
        if (map.motors[m].bus == bus)
          map.motors[m].driver->decode(&map.motors[m].motor, &st[m], &ans[a], now, &fb[m]);
  }
  return answers;
}

/* One host cycle for motor m alone: poll, encode (torque `tau`), sync. */
static void cycle(int m, double now, double tau)
{
  const jm_motor *jm = &map.motors[m];
  hf_can_frame out[8];
  int n = 0;
  if (jm->driver->poll) {
    const int p = jm->driver->poll(&jm->motor, &st[m], now, out, 8);
    ck_assert_int_ge(p, 0);
    n += p;
  }
  const motor_setpoint sp = {0, 0, 0, 0, tau};
  n += jm->driver->encode(&jm->motor, &st[m], &sp, &out[n], 8 - n, NULL);
  if (jm->driver->sync)
    n += jm->driver->sync(&out[n], 8 - n);
  exchange(jm->bus, out, n, now);
}

/* The emulated CiA 402 drive's SDO server refuses what a real one does
 * (CiA 301 abort codes): a read-only or missing sub-index, an object it
 * does not have, a size that does not match the object; and takes every
 * write of the driver's bring-up (cia402_bringup_fault_and_reset). */
static uint32_t sdo_write(int m, uint8_t command, uint16_t index, uint8_t sub)
{
  const jm_motor *jm = &map.motors[m];
  hf_can_frame req = {.id = 0x600u + jm->motor.node_id, .len = 8,
                      .data = {command, (uint8_t)index, (uint8_t)(index >> 8), sub, 1, 0, 0, 0}};
  hf_can_frame ans[4];
  ck_assert_int_eq(DEMU_Receive(&emu, jm->bus, &req, ans, 4), 1);
  ck_assert_uint_eq(ans[0].id, 0x580u + jm->motor.node_id);
  ck_assert_uint_eq(ans[0].data[1] | ans[0].data[2] << 8, index);   /* the answer names the object */
  if (ans[0].data[0] == 0x60)
    return 0;
  ck_assert_uint_eq(ans[0].data[0], 0x80);
  return (uint32_t)ans[0].data[4] | (uint32_t)ans[0].data[5] << 8 | (uint32_t)ans[0].data[6] << 16 |
         (uint32_t)ans[0].data[7] << 24;
}

START_TEST(cia402_sdo_server_refuses_as_a_drive_does)
{
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-cia402.yaml");
  const int m = 4;
  ck_assert_uint_eq(sdo_write(m, 0x23, 0x1801, 1), 0);            /* TPDO2 COB-ID */
  ck_assert_uint_eq(sdo_write(m, 0x23, 0x1801, 0), 0x06010002u);  /* its highest sub-index: read only */
  ck_assert_uint_eq(sdo_write(m, 0x2F, 0x1400, 0), 0x06010002u);
  ck_assert_uint_eq(sdo_write(m, 0x23, 0x1801, 3), 0x06090011u);  /* no such sub-index */
  ck_assert_uint_eq(sdo_write(m, 0x23, 0x1A01, 9), 0x06090011u);  /* past the 8 mapping entries */
  ck_assert_uint_eq(sdo_write(m, 0x2F, 0x1A01, 0), 0);            /* the mapping's entry count */
  ck_assert_uint_eq(sdo_write(m, 0x23, 0x2000, 0), 0x06020000u);  /* an object it does not have */
  ck_assert_uint_eq(sdo_write(m, 0x23, 0x1017, 0), 0x06070010u);  /* 4 bytes to a 2-byte object */
  ck_assert_uint_eq(sdo_write(m, 0x2B, 0x1017, 0), 0);
  ck_assert_uint_eq(sdo_write(m, 0x40, 0x1017, 0), 0x05040001u);  /* an upload: not served */
}
END_TEST

START_TEST(mit_reply_follows_the_command)
{
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  const int m = 4;
  const jm_motor *jm = &map.motors[m];
  hf_can_frame f[2];
  const int n = jm->driver->enable(&jm->motor, &st[m], f, 2);
  ck_assert_int_eq(exchange(jm->bus, f, n, 1.0), 1);   /* FC is answered */
  const motor_setpoint sp = {0.7, 0, 10, 0.5, 3.0};
  ck_assert_int_eq(jm->driver->encode(&jm->motor, &st[m], &sp, f, 1, NULL), 1);
  ck_assert_int_eq(exchange(jm->bus, f, 1, 1.1), 1);
  ck_assert_double_le(fabs(fb[m].q - 0.7), 25.0 / 65535);
  ck_assert_double_le(fabs(fb[m].tau - 3.0), 36.0 / 4095);
  ck_assert_double_le(fabs(fb[m].qd), 100.0 / 4095);
  ck_assert_double_eq_tol(MOT_Age(&st[m], 1.1), 0.0, 1e-12);
  /* exit motor mode: no reply; muted: none either */
  ck_assert_int_eq(jm->driver->disable(&jm->motor, &st[m], f, 1), 1);
  ck_assert_int_eq(exchange(jm->bus, f, 1, 1.2), 0);
  DEMU_Mute(&emu, m, 1);
  jm->driver->enable(&jm->motor, &st[m], f, 1);
  ck_assert_int_eq(exchange(jm->bus, f, 1, 1.3), 0);
  ck_assert_int_eq(DEMU_InjectFault(&emu, m), -1);   /* no state machine to fault */
}
END_TEST

START_TEST(cia402_bringup_fault_and_reset)
{
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-cia402.yaml");
  const int m = 7;
  const jm_motor *jm = &map.motors[m];
  DEMU_SetJointPosition(&emu, m, 0.25);
  hf_can_frame f[4];
  double now = 0.0;
  const int n = jm->driver->enable(&jm->motor, &st[m], f, 4);
  exchange(jm->bus, f, n, now);
  int cycles = 0;
  while (st[m].bringup != MOT_BU_READY && cycles < 200) {
    now += 0.002;
    cycle(m, now, 0.0);
    cycles++;
  }
  ck_assert_int_eq(st[m].bringup, MOT_BU_READY);   /* 23 SDO writes, start, enable sequence */
  ck_assert_int_lt(cycles, 40);
  ck_assert_int_eq(emu.cia[m].mode, CIA_MODE_CYCLIC_SYNC_TORQUE);
  ck_assert(jm->driver->operating(&st[m]));
  motor_feedback joint;
  JM_ToJoint(jm, &fb[m], &joint);
  ck_assert_double_le(fabs(joint.q - 0.25), 1.0 / jm->motor.counts_per_rad);
  /* torque reaches the drive and comes back in TPDO2 */
  cycle(m, now += 0.002, 1.5);
  cycle(m, now += 0.002, 1.5);
  ck_assert_double_le(fabs(fb[m].tau - 1.5), jm->motor.rated_torque / 1000.0);
  /* a fault: reported, latched, and left only by the driver's fault reset */
  ck_assert_int_eq(DEMU_InjectFault(&emu, m), 0);
  uint32_t code = 0;
  for (int k = 0; k < 5; k++)
    cycle(m, now += 0.002, 1.5);
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_STATE);
  ck_assert_double_eq(fb[m].tau, 0.0);   /* the driver sends no torque in fault */
  jm->driver->fault_reset(&jm->motor, &st[m], f, 4);
  for (int k = 0; k < 10; k++)
    cycle(m, now += 0.002, 1.5);
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_NONE);
  ck_assert(jm->driver->operating(&st[m]));
  /* heartbeats from operational drives; none from a muted one */
  hf_can_frame hb[JM_MOTORS];
  const int before = DEMU_Heartbeats(&emu, jm->bus, hb, JM_MOTORS);
  ck_assert_int_ge(before, 1);
  DEMU_Mute(&emu, m, 1);
  ck_assert_int_eq(DEMU_Heartbeats(&emu, jm->bus, hb, JM_MOTORS), before - 1);
  const double last = st[m].last_rx;
  cycle(m, now += 0.002, 1.5);
  ck_assert_double_eq(st[m].last_rx, last);   /* no TPDO from a muted drive */
}
END_TEST

/* DEMU_AllApplying: the robot is ready only once every drive is in
 * operation enabled, and no longer when one drops to fault. */
START_TEST(cia402_all_applying_once_every_drive_is_up)
{
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-cia402.yaml");
  double now = 0.0;
  ck_assert_int_eq(DEMU_AllApplying(&emu), 0);
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &map.motors[m];
    ck_assert_int_eq(DEMU_AllApplying(&emu), 0);
    hf_can_frame f[4];
    exchange(jm->bus, f, jm->driver->enable(&jm->motor, &st[m], f, 4), now);
    for (int cycles = 0; st[m].bringup != MOT_BU_READY && cycles < 200; cycles++)
      cycle(m, now += 0.002, 0.0);
    cycle(m, now += 0.002, 0.0);   /* the operation-enabled report */
    ck_assert_int_eq(DEMU_Applying(&emu, m), 1);
  }
  ck_assert_int_eq(DEMU_AllApplying(&emu), 1);
  ck_assert_int_eq(DEMU_InjectFault(&emu, 5), 0);
  cycle(5, now += 0.002, 0.0);
  ck_assert_int_eq(DEMU_AllApplying(&emu), 0);
}
END_TEST

/* DEMU_MaxAnswers is the room a SYNC needs: every operational CiA 402
 * drive of the bus answers it with two PDOs, and with one slot less a
 * drive goes without (the player leaves that room before each frame). */
START_TEST(cia402_sync_answers_fit_max_answers)
{
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-cia402.yaml");
  const int bus = map.motors[0].bus;
  int on_bus = 0;
  for (int m = 0; m < JM_MOTORS; m++) {
    if (map.motors[m].bus != bus)
      continue;
    on_bus++;
    const jm_motor *jm = &map.motors[m];
    hf_can_frame f[4];
    exchange(bus, f, jm->driver->enable(&jm->motor, &st[m], f, 4), 0.0);
    double now = 0.0;
    for (int k = 0; k < 200 && st[m].bringup != MOT_BU_READY; k++)
      cycle(m, now += 0.002, 0.0);
    ck_assert_int_eq(st[m].bringup, MOT_BU_READY);
  }
  const int most = DEMU_MaxAnswers(&emu, bus);
  ck_assert_int_eq(most, 2 * on_bus);
  hf_can_frame sync, ans[2 * JM_MOTORS];
  ck_assert_int_eq(map.motors[0].driver->sync(&sync, 1), 1);
  ck_assert_int_eq(DEMU_Receive(&emu, bus, &sync, ans, most), most);
  ck_assert_int_lt(DEMU_Receive(&emu, bus, &sync, ans, most - 1), most);
  /* an MIT bus: one reply per command */
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  int mit_on_bus = 0;
  for (int m = 0; m < JM_MOTORS; m++)
    mit_on_bus += map.motors[m].bus == map.motors[0].bus;
  ck_assert_int_eq(DEMU_MaxAnswers(&emu, map.motors[0].bus), mit_on_bus);
}
END_TEST

/* A RobStride drive answers every frame to it with one feedback frame
 * (its 29-bit id naming it): the commanded angle and torque, running once
 * enabled, reset after a stop; an injected fault reported and the drive
 * stopped until the stop that clears faults; on a mixed bus the MIT hip
 * and the RobStride joints each answer their own frames only; the torque
 * it applies is the MIT law over its command. */
START_TEST(robstride_feedback_fault_and_reset)
{
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-mixed.yaml");
  const int m = 4, hip = 3;
  const jm_motor *jm = &map.motors[m];
  hf_can_frame f[4];
  uint32_t code;
  int n = jm->driver->enable(&jm->motor, &st[m], f, 4);
  ck_assert_int_eq(exchange(jm->bus, f, n, 1.0), 3);   /* the two writes and enable, each answered */
  ck_assert(DEMU_Applying(&emu, m) && !DEMU_Applying(&emu, hip));
  const motor_setpoint sp = {0.7, 0, 10, 0.5, 3.0};
  ck_assert_int_eq(jm->driver->encode(&jm->motor, &st[m], &sp, f, 1, NULL), 1);
  ck_assert_int_eq(exchange(jm->bus, f, 1, 1.1), 1);
  ck_assert_double_le(fabs(fb[m].q - 0.7), 25.14 / 65535);
  ck_assert_double_le(fabs(fb[m].tau - 3.0), 120.0 / 65535);
  ck_assert_double_le(fabs(fb[m].qd), 40.0 / 65535);
  ck_assert_double_eq_tol(MOT_Age(&st[m], 1.1), 0.0, 1e-12);
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_NONE);
  /* the drive's torque: Kp (q_cmd - q) + Kd (qd_cmd - qd) + tau at the joint */
  ck_assert_double_le(fabs(DEMU_JointTorque(&emu, m, 0.5, 0.2) - (10 * 0.2 - 0.5 * 0.2 + 3.0)), 0.01);
  /* the hip's MIT command: answered by the hip alone, from the master id */
  const jm_motor *hj = &map.motors[hip];
  ck_assert_int_eq(hj->driver->enable(&hj->motor, &st[hip], f, 1), 1);
  hf_can_frame ans[8];
  ck_assert_int_eq(DEMU_Receive(&emu, hj->bus, &f[0], ans, 8), 1);
  ck_assert_uint_eq(ans[0].id, hj->motor.master_id);
  ck_assert_int_eq(jm->driver->decode(&jm->motor, &st[m], &ans[0], 1.15, &fb[m]), MOT_E_NOT_MINE);
  /* a fault: reported, the drive stopped; CLEAR_FAULT's frames clear it */
  ck_assert_int_eq(DEMU_InjectFault(&emu, m), 0);
  jm->driver->encode(&jm->motor, &st[m], &sp, f, 1, NULL);
  ck_assert_int_eq(exchange(jm->bus, f, 1, 1.2), 1);
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_ERROR_CODE);
  ck_assert_uint_eq(code, RSF_FAULT_OVERTEMPERATURE);
  ck_assert(!DEMU_Applying(&emu, m));
  ck_assert_double_eq(DEMU_JointTorque(&emu, m, 0.5, 0.2), 0.0);
  n = jm->driver->enable(&jm->motor, &st[m], f, 4);   /* enable alone does not clear it */
  exchange(jm->bus, f, n, 1.25);
  ck_assert(!DEMU_Applying(&emu, m));
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_ERROR_CODE);
  n = jm->driver->fault_reset(&jm->motor, &st[m], f, 4);
  ck_assert_int_eq(exchange(jm->bus, f, n, 1.3), 4);
  ck_assert(DEMU_Applying(&emu, m));
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_NONE);
  /* stopped: reset mode; muted: no answer, the command still kept */
  ck_assert_int_eq(jm->driver->disable(&jm->motor, &st[m], f, 1), 1);
  ck_assert_int_eq(exchange(jm->bus, f, 1, 1.4), 1);
  ck_assert_int_eq(st[m].drive_mode, RSF_MODE_RESET);
  ck_assert(!DEMU_Applying(&emu, m));
  DEMU_Mute(&emu, m, 1);
  n = jm->driver->enable(&jm->motor, &st[m], f, 4);
  ck_assert_int_eq(exchange(jm->bus, f, n, 1.5), 0);
  ck_assert(DEMU_Applying(&emu, m));
  ck_assert_int_eq(DEMU_MaxAnswers(&emu, jm->bus), 3);   /* a reply each, hip and two RobStride */
  /* a frame to another RobStride id, or an 11-bit frame with its bits: nobody's */
  DEMU_Mute(&emu, m, 0);
  jm->driver->encode(&jm->motor, &st[m], &sp, f, 1, NULL);
  hf_can_frame other = f[0];
  other.id = (other.id & ~0xFFu) | 0x7Eu;
  ck_assert_int_eq(DEMU_Receive(&emu, jm->bus, &other, ans, 8), 0);
  other = f[0];
  other.id &= CANF_SFF_MASK;
  ck_assert_int_eq(DEMU_Receive(&emu, jm->bus, &other, ans, 8), 0);
  other = f[0];
  other.len = 7;
  ck_assert_int_eq(DEMU_Receive(&emu, jm->bus, &other, ans, 8), 0);
}
END_TEST

/* A Damiao drive answers the driver's bring-up (its registers written,
 * its ranges read back as its model's) and enables on FC; every command
 * gets a feedback on its master id; an injected fault is reported and the
 * drive disabled until the reset's clear-error and a new bring-up; a drive
 * whose TMAX register differs fails the bring-up. */
START_TEST(damiao_bringup_fault_and_reset)
{
  load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-damiao.yaml");
  const int m = 9;   /* leg 4's hip: CAN id 1, master id 17 */
  const jm_motor *jm = &map.motors[m];
  ck_assert_ptr_eq(jm->driver, &MOT_DRIVER_DAMIAO);
  hf_can_frame f[4];
  ck_assert_int_eq(jm->driver->enable(&jm->motor, &st[m], f, 4), 0);
  double now = 1.0;
  for (int k = 0; k < 10 && st[m].bringup != MOT_BU_READY; k++, now += 0.002)
    cycle(m, now, 0.0);
  ck_assert_int_eq(st[m].bringup, MOT_BU_READY);
  ck_assert(DEMU_Applying(&emu, m));
  ck_assert_uint_eq(emu.dm_timeout[m], 2000);   /* 0.1 s in 50 us counts */
  ck_assert_uint_eq(emu.dm_ctrl_mode[m], DMF_CTRL_MODE_MIT);
  cycle(m, now, 3.0);
  ck_assert_double_le(fabs(fb[m].tau - 3.0), 108.0 / 4095);
  ck_assert_double_eq_tol(MOT_Age(&st[m], now), 0.0, 1e-12);
  uint32_t code;
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_NONE);
  ck_assert_int_eq(DEMU_MaxAnswers(&emu, jm->bus), 3);
  /* a fault: reported, the drive disabled; the reset clears it and brings it up again */
  ck_assert_int_eq(DEMU_InjectFault(&emu, m), 0);
  cycle(m, now += 0.002, 3.0);
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_ERROR_CODE);
  ck_assert_uint_eq(code, DMF_STATE_MOS_OVERTEMP);
  ck_assert(!DEMU_Applying(&emu, m));
  ck_assert_double_eq(DEMU_JointTorque(&emu, m, 0.1, 0.0), 0.0);
  const int n = jm->driver->fault_reset(&jm->motor, &st[m], f, 4);
  ck_assert_int_eq(exchange(jm->bus, f, n, now), 1);   /* FB answered with a feedback */
  for (int k = 0; k < 10 && st[m].bringup != MOT_BU_READY; k++)
    cycle(m, now += 0.002, 0.0);
  ck_assert_int_eq(st[m].bringup, MOT_BU_READY);
  ck_assert(DEMU_Applying(&emu, m));
  ck_assert_int_eq(jm->driver->fault(&st[m], &fb[m], &code), MOT_FAULT_NONE);
  /* its TMAX register another model's: the bring-up fails, named */
  emu.dm_range[m][2] = 28.0f;
  jm->driver->enable(&jm->motor, &st[m], f, 4);
  const jm_motor *hj = jm;
  for (int k = 0; k < 10 && st[m].bringup != MOT_BU_FAILED; k++) {
    hf_can_frame out[8];
    const int p = hj->driver->poll(&hj->motor, &st[m], now += 0.002, out, 8);
    if (p > 0)
      exchange(hj->bus, out, p, now);
  }
  ck_assert_int_eq(st[m].bringup, MOT_BU_FAILED);
  char why[200];
  jm->driver->describe_bringup(&jm->motor, &st[m], why, sizeof why);
  ck_assert_str_eq(why, "bring-up: register 23 (TMAX) is 28 on the drive, 54 in model 'DM-J8009': its frames "
                        "would be scaled wrongly");
  /* muted: nothing answers */
  DEMU_Mute(&emu, m, 1);
  jm->driver->disable(&jm->motor, &st[m], f, 4);
  ck_assert_int_eq(exchange(jm->bus, f, 1, now), 0);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("drive_emu");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, mit_reply_follows_the_command);
  tcase_add_test(tc, robstride_feedback_fault_and_reset);
  tcase_add_test(tc, damiao_bringup_fault_and_reset);
  tcase_add_test(tc, cia402_bringup_fault_and_reset);
  tcase_add_test(tc, cia402_sdo_server_refuses_as_a_drive_does);
  tcase_add_test(tc, cia402_sync_answers_fit_max_answers);
  tcase_add_test(tc, cia402_all_applying_once_every_drive_is_up);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
