/* test_damiao.c: the Damiao DM-J protocol in MIT mode (drivers/damiao_frame.c,
 * drivers/driver_damiao.c): frames written out by hand from the manual's
 * layout (docs/drives/damiao.md), the bring-up (CAN timeout, MIT mode, the
 * drive's ranges checked against the model, enable) with each step's
 * failure named, the fault rules, the configuration's checks, the joint
 * map's master ids, and the bus budget. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "drivers/bus_budget.h"
#include "drivers/damiao_frame.h"
#include "drivers/joint_map.h"
#include "drivers/mit_frame.h"
#include "test_util.h"

static const motor_driver *const DM = &MOT_DRIVER_DAMIAO;

static motor_config dm4310(uint32_t id)
{
  motor_config c;
  memset(&c, 0, sizeof c);
  c.node_id = id;
  c.master_id = id + 0x10;
  c.drive_timeout = 0.1;
  c.mit = MOT_DAMIAO_MODELS[0];
  return c;
}

static void frame_of(uint32_t id, const char *hex, hf_can_frame *f)
{
  memset(f, 0, sizeof *f);
  f->id = id;
  f->len = (uint8_t)(strlen(hex) / 2);
  for (int i = 0; i < f->len; i++) {
    unsigned b;
    sscanf(hex + 2 * i, "%2X", &b);
    f->data[i] = (uint8_t)b;
  }
}

static void expect_frame(const hf_can_frame *f, uint32_t id, const char *hex)
{
  char got[17] = "";
  for (int i = 0; i < f->len; i++)
    sprintf(got + 2 * i, "%02X", f->data[i]);
  ck_assert_msg(f->id == id && strcmp(got, hex) == 0, "frame %03X %s, expected %03X %s", (unsigned)f->id, got,
                (unsigned)id, hex);
}

/* The vendor's newest host library's defaults (docs/drives/damiao.md
 * section 5, the [DM-FD] column), written here from that table. */
START_TEST(models_are_the_vendors)
{
  static const struct { const char *name; double p, v, t; } VENDOR[MOT_DAMIAO_NMODELS] = {
      {"DM-J4310", 12.5, 30, 10}, {"DM-J4340", 12.5, 10, 28}, {"DM-J6006", 12.5, 45, 12},
      {"DM-J8006", 12.5, 45, 20}, {"DM-J8009", 12.5, 45, 54}, {"DM-J10010L", 12.5, 25, 200}};
  for (int i = 0; i < MOT_DAMIAO_NMODELS; i++) {
    const mit_ranges *r = &MOT_DAMIAO_MODELS[i];
    ck_assert_str_eq(r->name, VENDOR[i].name);
    ck_assert(r->p_min == -VENDOR[i].p && r->p_max == VENDOR[i].p);
    ck_assert(r->v_min == -VENDOR[i].v && r->v_max == VENDOR[i].v);
    ck_assert(r->t_min == -VENDOR[i].t && r->t_max == VENDOR[i].t);
    ck_assert(r->kp_min == 0.0 && r->kp_max == 500.0 && r->kd_min == 0.0 && r->kd_max == 5.0);
  }
  jm_map map;
  JM_Init(&map);
  ck_assert_ptr_nonnull(JM_FindModel(&map, "DM-J8009"));
  ck_assert_ptr_eq(MOT_FindDriver("damiao"), DM);
  ck_assert_str_eq(MOT_DriverNames(), "mit, cia402, robstride or damiao");
}
END_TEST

/* Answers the bring-up's pending register request as a drive would (the
 * request's bytes, with `value` for a read). */
static void answer(const motor_config *c, motor_state *st, const hf_can_frame *req, uint32_t value, double now)
{
  hf_can_frame a = *req;
  a.id = c->master_id;
  if (a.data[2] == DMF_OP_READ)
    for (int i = 0; i < 4; i++)
      a.data[4 + i] = (uint8_t)(value >> (8 * i));
  motor_feedback fb;
  ck_assert_int_eq(DM->decode(c, st, &a, now, &fb), 0);   /* an answer: no process data */
}

/* The bring-up, byte by byte: CAN timeout (0.1 s = 2000 counts of 50 us),
 * MIT mode, PMAX, VMAX, TMAX read, FC; ready at an enabled feedback. */
START_TEST(bringup_frames)
{
  const motor_config c = dm4310(1);
  motor_state st;
  MOT_InitState(&st);
  hf_can_frame f[4];
  ck_assert_int_eq(DM->enable(&c, &st, f, 4), 0);
  ck_assert(st.enable_requested && st.bringup == MOT_BU_SDO);
  ck_assert_int_eq(DM->poll(&c, &st, 0.0, f, 0), MOT_E_SPACE);
  ck_assert_int_eq(DM->poll(&c, &st, 0.0, f, 4), 1);
  expect_frame(&f[0], 0x7FF, "01005509D0070000");
  ck_assert_int_eq(DM->poll(&c, &st, 0.05, f, 4), 0);   /* waiting */
  answer(&c, &st, &f[0], 0, 0.06);
  ck_assert_int_eq(DM->poll(&c, &st, 0.07, f, 4), 1);
  expect_frame(&f[0], 0x7FF, "0100550A01000000");
  answer(&c, &st, &f[0], 0, 0.08);
  ck_assert_int_eq(DM->poll(&c, &st, 0.09, f, 4), 1);
  expect_frame(&f[0], 0x7FF, "0100331500000000");
  answer(&c, &st, &f[0], 0x41480000u, 0.1);   /* 12.5f */
  ck_assert_int_eq(DM->poll(&c, &st, 0.11, f, 4), 1);
  expect_frame(&f[0], 0x7FF, "0100331600000000");
  answer(&c, &st, &f[0], 0x41F00000u, 0.12);   /* 30.0f */
  ck_assert_int_eq(DM->poll(&c, &st, 0.13, f, 4), 1);
  expect_frame(&f[0], 0x7FF, "0100331700000000");
  /* before ready: a command carries no gains and no torque */
  const motor_setpoint sp = {1.0, 0.0, 20.0, 1.0, 3.0};
  unsigned clamped = 0;
  ck_assert_int_eq(DM->encode(&c, &st, &sp, &f[1], 1, &clamped), 1);
  expect_frame(&f[1], 0x001, "7FFF7FF0000007FF");
  ck_assert_uint_eq(clamped, MOT_NOT_ENABLED);
  motor_setpoint none;
  unsigned flags = 99;   /* on a recorded bus: a command that tells the drive to apply nothing */
  ck_assert_int_eq(DM->decode_command(&c, &f[1], &none, &flags), 1);
  ck_assert_uint_eq(flags, 0);
  answer(&c, &st, &f[0], 0x41200000u, 0.14);   /* 10.0f */
  ck_assert_int_eq(DM->poll(&c, &st, 0.15, f, 4), 1);
  expect_frame(&f[0], 0x001, "FFFFFFFFFFFFFFFC");
  hf_can_frame fbf;
  motor_feedback fb;
  frame_of(0x11, "017FFF7FF7FF1E1E", &fbf);   /* state 0: not enabled yet */
  ck_assert_int_eq(DM->decode(&c, &st, &fbf, 0.16, &fb), 1);
  ck_assert_int_eq(DM->poll(&c, &st, 0.17, f, 4), 0);
  ck_assert_int_eq(st.bringup, MOT_BU_START);
  frame_of(0x11, "117FFF7FF7FF1E1E", &fbf);   /* state 1: enabled */
  ck_assert_int_eq(DM->decode(&c, &st, &fbf, 0.18, &fb), 1);
  ck_assert_int_eq(DM->poll(&c, &st, 0.19, f, 4), 0);
  ck_assert_int_eq(st.bringup, MOT_BU_READY);
  ck_assert_int_eq(DM->encode(&c, &st, &sp, f, 1, &clamped), 1);
  ck_assert_uint_eq(clamped, 0);
  /* p (1 + 12.5) 65535 / 25 = 35388.9, v 2047, Kp 20 x 4095 / 500 = 163,
   * Kd 819, t (3 + 10) 4095 / 20 = 2661 */
  expect_frame(&f[0], 0x001, "8A3C7FF0A3333A65");
  /* off, and the largest timeout */
  motor_config off = c;
  off.drive_timeout = 0.0;
  DM->enable(&off, &st, f, 4);
  DM->poll(&off, &st, 1.0, f, 4);
  expect_frame(&f[0], 0x7FF, "0100550900000000");
  off.drive_timeout = 60.0;
  DM->enable(&off, &st, f, 4);
  DM->poll(&off, &st, 2.0, f, 4);
  expect_frame(&f[0], 0x7FF, "01005509804F1200");   /* 1200000 = 0x124F80 */
}
END_TEST

/* Runs the bring-up of `c` to its range reads, answering with the model's
 * PMAX and VMAX and then `tmax`. */
static int bringup_with_tmax(const motor_config *c, motor_state *st, float tmax, hf_can_frame *f)
{
  DM->enable(c, st, f, 4);
  const uint32_t values[5] = {0, 0, DMF_FloatBits((float)c->mit.p_max), DMF_FloatBits((float)c->mit.v_max),
                              DMF_FloatBits(tmax)};
  double now = 0.0;
  for (int k = 0; k < 5; k++) {
    ck_assert_int_eq(DM->poll(c, st, now, f, 4), 1);
    answer(c, st, &f[0], values[k], now + 0.01);
    now += 0.02;
  }
  return DM->poll(c, st, now, f, 4);
}

/* Motor 1's drive (dm4310(1)) brought up: its registers answered as its
 * model's, FC sent, a feedback saying enabled (kept in *fbf and *fb). */
static void ready_drive(const motor_config *c, motor_state *st, hf_can_frame *fbf, motor_feedback *fb)
{
  hf_can_frame f[4];
  MOT_InitState(st);
  ck_assert_int_eq(bringup_with_tmax(c, st, 10.0f, f), 1);
  frame_of(0x11, "117FFF7FF7FF1E1E", fbf);
  DM->decode(c, st, fbf, 1.0, fb);
  DM->poll(c, st, 1.01, f, 4);
  ck_assert_int_eq(st->bringup, MOT_BU_READY);
}

/* A drive whose registers hold other ranges than the model's fails its
 * bring-up, named; one that does not answer fails after its tries; a write
 * answered with another value is refused. */
START_TEST(bringup_failures)
{
  const motor_config c = dm4310(3);
  motor_state st;
  MOT_InitState(&st);
  hf_can_frame f[4];
  ck_assert_int_eq(bringup_with_tmax(&c, &st, 28.0f, f), MOT_E_BRINGUP);   /* a DM-J4340's */
  ck_assert_int_eq(st.bringup, MOT_BU_FAILED);
  char why[200];
  DM->describe_bringup(&c, &st, why, sizeof why);
  ck_assert_str_eq(why, "bring-up: register 23 (TMAX) is 28 on the drive, 10 in model 'DM-J4310': its frames "
                        "would be scaled wrongly");
  ck_assert_int_eq(DM->poll(&c, &st, 5.0, f, 4), MOT_E_BRINGUP);   /* stays failed until enable */
  ck_assert_int_eq(bringup_with_tmax(&c, &st, 10.00001f, f), 1);    /* within a float's rounding: FC */
  expect_frame(&f[0], 0x003, "FFFFFFFFFFFFFFFC");
  /* silence: 3 tries 0.1 s apart, then failed */
  DM->enable(&c, &st, f, 4);
  ck_assert_int_eq(DM->poll(&c, &st, 0.0, f, 4), 1);
  ck_assert_int_eq(DM->poll(&c, &st, 0.1, f, 4), 1);
  expect_frame(&f[0], 0x7FF, "03005509D0070000");
  ck_assert_int_eq(DM->poll(&c, &st, 0.2, f, 4), 1);
  ck_assert_int_eq(DM->poll(&c, &st, 0.25, f, 4), 0);
  ck_assert_int_eq(DM->poll(&c, &st, 0.31, f, 4), MOT_E_BRINGUP);
  DM->describe_bringup(&c, &st, why, sizeof why);
  ck_assert_str_eq(why, "bring-up: register 9 (CAN timeout) write not answered in 100 ms, 3 tries");
  /* a write's answer with another value */
  DM->enable(&c, &st, f, 4);
  DM->poll(&c, &st, 0.0, f, 4);
  hf_can_frame a = f[0];
  a.id = c.master_id;
  a.data[4] = 0x00;
  motor_feedback fb;
  ck_assert_int_eq(DM->decode(&c, &st, &a, 0.01, &fb), 0);
  ck_assert_int_eq(DM->poll(&c, &st, 0.02, f, 4), MOT_E_BRINGUP);
  DM->describe_bringup(&c, &st, why, sizeof why);
  ck_assert_str_eq(why, "bring-up: register 9 (CAN timeout) write answered with 0x00000700, not the value written");
  /* an answer for another drive or register is not this step's */
  DM->enable(&c, &st, f, 4);
  DM->poll(&c, &st, 0.0, f, 4);
  a = f[0];
  a.id = c.master_id;
  a.data[0] = 4;   /* CAN id 4's: not a register answer, a feedback naming another motor */
  ck_assert_int_eq(DM->decode(&c, &st, &a, 0.01, &fb), MOT_E_MALFORMED);
  ck_assert_int_eq(st.sdo_answer, 0);
  /* a retried request's late second answer, after the step it answered:
   * not process data (read as a feedback, CAN id 0x83's d[0] would say
   * over-voltage) */
  motor_config hi = dm4310(0x83);
  MOT_InitState(&st);
  DM->enable(&hi, &st, f, 4);
  DM->poll(&hi, &st, 0.0, f, 4);
  DM->poll(&hi, &st, 0.1, f, 4);   /* late: sent again */
  a = f[0];
  a.id = hi.master_id;
  ck_assert_int_eq(DM->decode(&hi, &st, &a, 0.11, &fb), 0);
  ck_assert_int_eq(DM->poll(&hi, &st, 0.12, f, 4), 1);   /* the next step's request */
  ck_assert_int_eq(DM->decode(&hi, &st, &a, 0.13, &fb), 0);   /* the second answer */
  ck_assert_double_lt(st.last_rx, 0.0);
  uint32_t code;
  ck_assert_int_eq(DM->fault(&st, NULL, &code), MOT_FAULT_NONE);
  /* the enable not confirmed */
  ck_assert_int_eq(bringup_with_tmax(&c, &st, 10.0f, f), 1);
  DM->poll(&c, &st, 1.0, f, 4);
  DM->poll(&c, &st, 2.0, f, 4);
  ck_assert_int_eq(DM->poll(&c, &st, 3.0, f, 4), MOT_E_BRINGUP);
  DM->describe_bringup(&c, &st, why, sizeof why);
  ck_assert_str_eq(why, "bring-up: enable (FC): no feedback saying enabled in 100 ms, 3 tries (last state 0x0)");
}
END_TEST

/* Feedback by hand: state and id in d[0], p 16, v 12, t 12, two temperatures. */
START_TEST(feedback_decode)
{
  const motor_config c = dm4310(2);
  motor_state st;
  MOT_InitState(&st);
  hf_can_frame f;
  motor_feedback fb;
  frame_of(0x12, "12FFFF000FFF2D28", &f);   /* enabled, p max, v min, t max, 45 / 40 deg C */
  ck_assert_int_eq(DM->decode(&c, &st, &f, 1.0, &fb), 1);
  ck_assert_double_eq_tol(fb.q, 12.5, 1e-12);
  ck_assert_double_eq_tol(fb.qd, -30.0, 1e-12);
  ck_assert_double_eq_tol(fb.tau, 10.0, 1e-12);
  ck_assert(fb.has_temperature && fb.temperature == 45.0);
  ck_assert(fb.has_error && fb.error == 0);
  ck_assert_double_eq(st.last_rx, 1.0);
  frame_of(0x12, "B2800080080000", &f);   /* 7 bytes */
  ck_assert_int_eq(DM->decode(&c, &st, &f, 2.0, &fb), MOT_E_MALFORMED);
  frame_of(0x12, "1380008008001E1E", &f);   /* names CAN id 3 */
  ck_assert_int_eq(DM->decode(&c, &st, &f, 2.0, &fb), MOT_E_MALFORMED);
  ck_assert_double_eq(st.last_rx, 1.0);   /* neither is process data */
  frame_of(0x13, "1280008008001E1E", &f);   /* another master id */
  ck_assert_int_eq(DM->decode(&c, &st, &f, 2.0, &fb), MOT_E_NOT_MINE);
  f.id = 0x12 | CANF_EFF;
  ck_assert_int_eq(DM->decode(&c, &st, &f, 2.0, &fb), MOT_E_NOT_MINE);
  /* with no request due, bytes that look like a register answer are feedback */
  frame_of(0x12, "02005509D0070000", &f);
  ck_assert_int_eq(DM->decode(&c, &st, &f, 3.0, &fb), 1);
  /* the raw fields round trip */
  dmf_feedback raw = {0xD, 0x7, 0xABCD, 0x123, 0xFED, 90, 95}, back;
  DMF_PackFeedback(0x17, &raw, &f);
  expect_frame(&f, 0x17, "D7ABCD123FED5A5F");
  ck_assert_int_eq(DMF_UnpackFeedback(&f, &back), 0);
  ck_assert_mem_eq(&raw, &back, sizeof raw);
}
END_TEST

/* A fault state latches as the drive's error; a drive that was enabled
 * and says disabled is a state fault; the reset clears the error and
 * brings the drive up again. */
START_TEST(fault_rules)
{
  const motor_config c = dm4310(1);
  motor_state st;
  hf_can_frame f[4], fbf;
  motor_feedback fb;
  ready_drive(&c, &st, &fbf, &fb);
  uint32_t code = 0;
  ck_assert_int_eq(DM->fault(&st, &fb, &code), MOT_FAULT_NONE);
  static const unsigned faults[] = {0x8, 0x9, 0xA, 0xB, 0xC, 0xD, 0xE};
  for (size_t i = 0; i < sizeof faults / sizeof faults[0]; i++) {
    fbf.data[0] = (uint8_t)(faults[i] << 4 | 1);
    DM->decode(&c, &st, &fbf, 2.0, &fb);
    ck_assert_int_eq(DM->fault(&st, &fb, &code), MOT_FAULT_ERROR_CODE);
    ck_assert_uint_eq(code, faults[i]);
  }
  fbf.data[0] = 0x01;   /* disabled by itself */
  DM->decode(&c, &st, &fbf, 3.0, &fb);
  ck_assert_int_eq(DM->fault(&st, &fb, &code), MOT_FAULT_STATE);
  ck_assert_uint_eq(code, 0);
  ck_assert_int_eq(DM->fault_reset(&c, &st, f, 0), MOT_E_SPACE);
  ck_assert_int_eq(DM->fault_reset(&c, &st, f, 4), 1);
  expect_frame(&f[0], 0x001, "FFFFFFFFFFFFFFFB");
  ck_assert_uint_eq(st.fault_resets_sent, 1);
  ck_assert_int_eq(st.bringup, MOT_BU_SDO);   /* brought up again: a restart lost its timeout */
  ck_assert_int_eq(DM->fault(&st, &fb, &code), MOT_FAULT_NONE);
  ck_assert_int_eq(DM->poll(&c, &st, 4.0, f, 4), 1);
  expect_frame(&f[0], 0x7FF, "01005509D0070000");
  /* held off (a latched fault): no gains, no torque, whatever is asked */
  ready_drive(&c, &st, &fbf, &fb);
  st.held_off = 1;
  const motor_setpoint sp = {1.0, 0.0, 20.0, 1.0, 3.0};
  unsigned clamped = 0;
  DM->encode(&c, &st, &sp, f, 1, &clamped);
  expect_frame(&f[0], 0x001, "7FFF7FF0000007FF");
  ck_assert_uint_eq(clamped, MOT_NOT_ENABLED);
  /* disable, zero */
  ck_assert_int_eq(DM->disable(&c, &st, f, 4), 1);
  expect_frame(&f[0], 0x001, "FFFFFFFFFFFFFFFD");
  ck_assert(!st.enable_requested);
  ck_assert_int_eq(DM->set_zero(&c, &st, f, 1), MOT_E_SPACE);
  ck_assert_int_eq(DM->set_zero(&c, &st, f, 4), 2);
  expect_frame(&f[0], 0x001, "FFFFFFFFFFFFFFFD");
  expect_frame(&f[1], 0x001, "FFFFFFFFFFFFFFFE");
  ck_assert_int_eq(DM->fault_reset(&c, &st, f, 4), 1);   /* disabled: the clear alone */
  ck_assert_int_eq(st.bringup, MOT_BU_NONE);
}
END_TEST

/* Every field over its whole range and beyond: clamped, named; a command
 * whose bytes would be a special is moved off it. */
START_TEST(whole_range_with_clamps)
{
  const motor_config c = dm4310(1);
  motor_state st;
  hf_can_frame f[4], fbf;
  motor_feedback fb;
  ready_drive(&c, &st, &fbf, &fb);
  for (int i = 0; i <= 100; i++) {
    const double s = -1.2 + 2.4 * i / 100.0;
    const motor_setpoint sp = {12.5 * s, 30.0 * s, 250.0 + 300.0 * s, 2.5 + 3.0 * s, 10.0 * s};
    unsigned clamped = 0;
    ck_assert_int_eq(DM->encode(&c, &st, &sp, f, 1, &clamped), 1);
    motor_setpoint back;
    unsigned flags = 0;
    ck_assert_int_eq(DM->decode_command(&c, &f[0], &back, &flags), 1);
    ck_assert_uint_eq(flags, MOT_CMD_OPERATE);
    const unsigned want = MOT_RangeClamps(&c.mit, &sp);
    ck_assert_uint_eq(clamped & ~MOT_CLAMP_TAU, want & ~MOT_CLAMP_TAU);
    ck_assert(fabs(back.q - fmin(fmax(sp.q, -12.5), 12.5)) <= 25.0 / 65535.0);
    ck_assert(fabs(back.tau - fmin(fmax(sp.tau, -10.0), 10.0)) <= 20.0 / 4095.0 * 6.0);
    ck_assert(fabs(back.kp - fmin(fmax(sp.kp, 0.0), 500.0)) <= 500.0 / 4095.0);
  }
  /* every field at its top: FF FF FF FF FF FF FF F? would be a special */
  const motor_setpoint top = {12.5, 30.0, 500.0, 5.0, 10.0 * (4093.0 / 4095.0 * 2.0 - 1.0) + 1e-9};
  unsigned clamped = 0;
  DM->encode(&c, &st, &top, f, 1, &clamped);
  ck_assert_msg(!(f[0].data[0] == 0xFF && f[0].data[6] == 0xFF && f[0].data[7] >= 0xFB && f[0].data[7] <= 0xFE),
                "a command's bytes are a special");
  expect_frame(&f[0], 0x001, "FFFFFFFFFFFFFFFA");
  ck_assert(clamped & MOT_CLAMP_TAU);
  const motor_setpoint nan = {NAN, 0, 0, 0, 0};
  ck_assert_int_eq(DM->encode(&c, &st, &nan, f, 1, &clamped), MOT_E_NOT_FINITE);
  /* the recorded bus: specials and register frames carry no setpoint */
  motor_setpoint sp;
  unsigned flags;
  frame_of(0x001, "FFFFFFFFFFFFFFFB", &f[0]);
  ck_assert_int_eq(DM->decode_command(&c, &f[0], &sp, &flags), 0);
  frame_of(0x7FF, "01005509D0070000", &f[0]);
  ck_assert_int_eq(DM->decode_command(&c, &f[0], &sp, &flags), 0);
  frame_of(0x7FF, "02005509D0070000", &f[0]);
  ck_assert_int_eq(DM->decode_command(&c, &f[0], &sp, &flags), MOT_E_NOT_MINE);
  frame_of(0x002, "7FFF7FF0000007FF", &f[0]);
  ck_assert_int_eq(DM->decode_command(&c, &f[0], &sp, &flags), MOT_E_NOT_MINE);
}
END_TEST

START_TEST(configuration_checks)
{
  char why[200];
  motor_config c = dm4310(1);
  ck_assert_ptr_null(DM->check_config(&c, why, sizeof why));
  c.node_id = 0;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "id");
  c.node_id = 0x7FF;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "id");
  c = dm4310(1);
  c.master_id = 0;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "master_id");
  ck_assert_str_eq(why, "a Damiao drive answers on a master id of its own, 1..2046 and not its CAN id (set in "
                        "the drive; the vendor's advice: CAN id + 0x10)");
  c.master_id = 1;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "master_id");
  c = dm4310(1);
  c.reply_bytes = 6;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "reply_bytes");
  c = dm4310(1);
  c.drive_timeout = -0.1;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "drive_timeout");
  c.drive_timeout = 61.0;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "drive_timeout");
  c.drive_timeout = 1e-5;
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "drive_timeout");
  c = dm4310(1);
  c.mit = MOT_AK80_9;   /* +-50 rad/s, symmetric, Kp 0..500, Kd 0..5: usable */
  ck_assert_ptr_null(DM->check_config(&c, why, sizeof why));
  c.mit.t_min = -17.0;   /* asymmetric: no PMAX/VMAX/TMAX holds it */
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "model");
  c.mit = MOT_ROBSTRIDE_MODELS[3];   /* Kp 0..5000 */
  ck_assert_str_eq(DM->check_config(&c, why, sizeof why), "model");
  ck_assert_ptr_null(DM->check_bitrate(1e6, why, sizeof why));
  ck_assert_ptr_null(DM->check_bitrate(2e5, why, sizeof why));
  ck_assert_str_eq(DM->check_bitrate(8e5, why, sizeof why), "bitrate");
  ck_assert_double_eq(DM->max_torque(&c), 60.0);
  /* an unusable configuration encodes nothing */
  c = dm4310(1);
  c.master_id = 1;
  motor_state st;
  MOT_InitState(&st);
  hf_can_frame f[2];
  const motor_setpoint sp = {0};
  ck_assert_int_eq(DM->enable(&c, &st, f, 2), MOT_E_CONFIG);
  ck_assert_int_eq(DM->encode(&c, &st, &sp, f, 2, NULL), MOT_E_CONFIG);
  ck_assert_int_eq(DM->disable(&c, &st, f, 2), MOT_E_CONFIG);
}
END_TEST

static void damiao_leg_map(jm_map *map)
{
  JM_Init(map);
  JM_AddBus(map, "can0", 1e6);
  for (int m = 0; m < JM_MOTORS; m++) {
    jm_motor *jm = &map->motors[m];
    jm->present = 1;
    jm->bus = 0;
    jm->direction = 1;
    jm->gear_ratio = 1.0;
    jm->driver = DM;
    jm->motor = dm4310((uint32_t)m + 1);
    jm->motor.master_id = (uint32_t)m + 0x21;
  }
}

/* Master ids unique on a bus and no motor's id; Damiao and MIT (both 11
 * bits) not on one bus; RobStride (29 bits) beside Damiao; the filters. */
START_TEST(joint_map_master_ids)
{
  jm_map map;
  char err[300];
  damiao_leg_map(&map);
  ck_assert_msg(JM_Check(&map, err, sizeof err) == 0, "%s", err);
  map.motors[5].motor.master_id = 0x21;
  ck_assert_int_eq(JM_Check(&map, err, sizeof err), -1);
  ck_assert_str_eq(err, "leg 1 hip yaw (joint 1.1) and leg 2 knee (joint 2.3): both answer on id 33 on can0");
  damiao_leg_map(&map);
  map.motors[2].motor.master_id = 7;
  ck_assert_int_eq(JM_Check(&map, err, sizeof err), -1);
  ck_assert_str_eq(err, "leg 1 knee (joint 1.3): the replies' id 7 on can0 is also a motor's id");
  damiao_leg_map(&map);
  map.motors[3].driver = &MOT_DRIVER_MIT;
  map.motors[3].motor.mit = MOT_AK80_9;
  ck_assert_int_eq(JM_Check(&map, err, sizeof err), -1);
  ck_assert_ptr_nonnull(strstr(err, "damiao and mit on one bus (can0)"));
  damiao_leg_map(&map);
  for (int m = 1; m < JM_MOTORS; m += 3) {   /* femurs RobStride */
    map.motors[m].driver = &MOT_DRIVER_ROBSTRIDE;
    map.motors[m].motor.host_id = 0xFD;
    map.motors[m].motor.mit = MOT_ROBSTRIDE_MODELS[3];
  }
  ck_assert_msg(JM_Check(&map, err, sizeof err) == 0, "%s", err);
  uint32_t ids[40], masks[40];
  damiao_leg_map(&map);
  ck_assert_int_eq(JM_ReplyIds(&map, 0, NULL, ids, masks, 40), 18);
  ck_assert(ids[0] == 0x21 && masks[0] == 0);
  ck_assert_int_eq(JM_ListenIds(&map, 0, ids, masks, 40), 19);   /* 18 CAN ids and 0x7FF once */
  ck_assert(ids[0] == 1 && ids[1] == 0x7FF);
}
END_TEST

/* An MIT command and an 8-byte feedback a motor a cycle, 11-bit frames. */
START_TEST(budget)
{
  jm_map map;
  damiao_leg_map(&map);
  bb_bus buses[1];
  ck_assert_int_eq(JM_Budget(&map, 500.0, 0.0, buses), 1);   /* 18 x 270 bits at 500 Hz: 2.43 Mbit/s */
  ck_assert_double_eq(buses[0].bits_per_cycle, 18 * 2 * BB_FrameBits(8));
  ck_assert_double_eq(BB_FrameBits(8), 135);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("damiao");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, models_are_the_vendors);
  tcase_add_test(tc, bringup_frames);
  tcase_add_test(tc, bringup_failures);
  tcase_add_test(tc, feedback_decode);
  tcase_add_test(tc, fault_rules);
  tcase_add_test(tc, whole_range_with_clamps);
  tcase_add_test(tc, configuration_checks);
  tcase_add_test(tc, joint_map_master_ids);
  tcase_add_test(tc, budget);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
