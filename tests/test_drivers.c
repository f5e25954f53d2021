/* test_drivers.c: the MIT-mode codec, candump log lines and the bus budget
 * (pure parts of drivers/). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "drivers/bus_budget.h"
#include "drivers/candump.h"
#include "drivers/motor.h"
#include "problem_gen.h"
#include "test_util.h"

static motor_config ak80(uint32_t id)
{
  motor_config c;
  memset(&c, 0, sizeof c);
  c.node_id = id;
  c.master_id = 0;
  c.mit = MOT_AK80_9;
  return c;
}

static void hex(const hf_can_frame *f, char *out)
{
  for (int i = 0; i < f->len; i++)
    sprintf(out + 2 * i, "%02X", f->data[i]);
}

START_TEST(mit_vectors)
{
  const motor_config c = ak80(1);
  motor_state st;
  MOT_InitState(&st);
  hf_can_frame f[2];
  char h[17];
  unsigned clamped;
  /* not enabled: a zero command (no gains, no torque), whatever is asked */
  const motor_setpoint strong = {1.0, 2.0, 300, 3, 17};
  ck_assert_int_eq(MOT_DRIVER_MIT.encode(&c, &st, &strong, f, 1, &clamped), 1);
  hex(&f[0], h);
  ck_assert_str_eq(h, "7FFF7FF0000007FF");
  ck_assert_uint_eq(clamped, MOT_NOT_ENABLED);
  MOT_DRIVER_MIT.enable(&c, &st, f, 1);
  /* the all-zero command of design.md section 5 */
  const motor_setpoint zero = {0, 0, 0, 0, 0};
  ck_assert_int_eq(MOT_DRIVER_MIT.encode(&c, &st, &zero, f, 1, &clamped), 1);
  hex(&f[0], h);
  ck_assert_str_eq(h, "7FFF7FF0000007FF");
  ck_assert_uint_eq(f[0].id, 1);
  ck_assert_uint_eq(clamped, 0);
  /* extremes: every field at its maximum, then its minimum */
  const motor_setpoint hi = {12.5, 50, 500, 5, 18};
  MOT_DRIVER_MIT.encode(&c, &st, &hi, f, 1, &clamped);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFF");
  const motor_setpoint lo = {-12.5, -50, 0, 0, -18};
  MOT_DRIVER_MIT.encode(&c, &st, &lo, f, 1, &clamped);
  hex(&f[0], h);
  ck_assert_str_eq(h, "0000000000000000");
  /* beyond the range: clamped, and said so */
  const motor_setpoint over = {100, -100, 900, -1, 40};
  MOT_DRIVER_MIT.encode(&c, &st, &over, f, 1, &clamped);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFF000FFF000FFF");
  ck_assert_uint_eq(clamped, MOT_CLAMP_Q | MOT_CLAMP_QD | MOT_CLAMP_KP | MOT_CLAMP_KD | MOT_CLAMP_TAU);
  /* the field layout: Kp in the low nibble of d3 and d4, Kd in d5 and the
   * high nibble of d6 (the sample code's bug ORs Kp into d6) */
  const motor_setpoint kp_only = {0, 0, 500, 0, 0};
  MOT_DRIVER_MIT.encode(&c, &st, &kp_only, f, 1, NULL);
  hex(&f[0], h);
  ck_assert_str_eq(h, "7FFF7FFFFF0007FF");
  /* special frames */
  ck_assert_int_eq(MOT_DRIVER_MIT.enable(&c, &st, f, 1), 1);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFC");
  ck_assert_int_eq(MOT_DRIVER_MIT.disable(&c, &st, f, 1), 1);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFD");
  ck_assert_int_eq(MOT_DRIVER_MIT.set_zero(&c, &st, f, 2), 2);   /* FD before FE */
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFD");
  hex(&f[1], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFE");
  ck_assert_int_eq(MOT_DRIVER_MIT.set_zero(&c, &st, f, 1), MOT_E_SPACE);
}
END_TEST

START_TEST(mit_rejects_non_finite)
{
  const motor_config c = ak80(3);
  motor_state st;
  MOT_InitState(&st);
  hf_can_frame f;
  memset(&f, 0xAA, sizeof f);
  const double bad[] = {NAN, INFINITY, -INFINITY};
  for (int field = 0; field < 5; field++)
    for (int k = 0; k < 3; k++) {
      motor_setpoint sp = {0, 0, 0, 0, 0};
      double *v = field == 0 ? &sp.q : field == 1 ? &sp.qd : field == 2 ? &sp.kp : field == 3 ? &sp.kd : &sp.tau;
      *v = bad[k];
      ck_assert_int_eq(MOT_DRIVER_MIT.encode(&c, &st, &sp, &f, 1, NULL), MOT_E_NOT_FINITE);
    }
  ck_assert_uint_eq(f.id, 0xAAAAAAAAu);   /* nothing written */
}
END_TEST

START_TEST(mit_round_trip_within_one_step)
{
  const motor_config c = ak80(7);
  const mit_ranges *r = &c.mit;
  motor_state st;
  MOT_InitState(&st);
  st.enable_requested = 1;
  pg_rng rng;
  PG_Seed(&rng, 31);
  for (int n = 0; n < 100000; n++) {
    const motor_setpoint sp = {PG_Uniform(&rng, r->p_min, r->p_max), PG_Uniform(&rng, r->v_min, r->v_max),
                               0, 0, PG_Uniform(&rng, r->t_min, r->t_max)};
    hf_can_frame cmd;
    ck_assert_int_eq(MOT_DRIVER_MIT.encode(&c, &st, &sp, &cmd, 1, NULL), 1);
    /* a reply carrying the same p, v and torque fields, as a drive echoes */
    hf_can_frame rep = {0, 6, {7, cmd.data[0], cmd.data[1], cmd.data[2],
                               (uint8_t)((cmd.data[3] & 0xF0) | (cmd.data[6] & 0x0F)), cmd.data[7], 0, 0}};
    motor_feedback fb;
    ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &st, &rep, 1.0, &fb), 1);
    ck_assert_double_le(fabs(fb.q - sp.q), (r->p_max - r->p_min) / 65535.0);
    ck_assert_double_le(fabs(fb.qd - sp.qd), (r->v_max - r->v_min) / 4095.0);
    ck_assert_double_le(fabs(fb.tau - sp.tau), (r->t_max - r->t_min) / 4095.0);
    ck_assert(!fb.has_temperature);
  }
}
END_TEST

START_TEST(mit_decode_filters)
{
  const motor_config c = ak80(5);
  motor_state st;
  MOT_InitState(&st);
  ck_assert(isinf(MOT_Age(&st, 0.0)));
  motor_feedback fb;
  hf_can_frame rep8 = {0, 8, {5, 0x80, 0x00, 0x80, 0x08, 0x00, 41, 3}};
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &st, &rep8, 2.5, &fb), 1);
  ck_assert(fb.has_temperature && fb.temperature == 41.0 && fb.has_error && fb.error == 3);
  ck_assert_double_eq_tol(MOT_Age(&st, 3.0), 0.5, 1e-12);   /* liveness */
  hf_can_frame other = rep8;
  other.data[0] = 6;   /* another motor's reply */
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &st, &other, 3.0, &fb), MOT_E_NOT_MINE);
  hf_can_frame wrong_id = rep8;
  wrong_id.id = 0x10;   /* not from the master id */
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &st, &wrong_id, 3.0, &fb), MOT_E_NOT_MINE);
  hf_can_frame short7 = rep8;
  short7.len = 7;
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &st, &short7, 3.0, &fb), MOT_E_MALFORMED);
  ck_assert_ptr_eq(MOT_FindDriver("mit"), &MOT_DRIVER_MIT);
  ck_assert_ptr_eq(MOT_FindDriver("cia402"), &MOT_DRIVER_CIA402);
  ck_assert_ptr_null(MOT_FindDriver("canopen-ish"));
}
END_TEST

START_TEST(candump_lines)
{
  cdl_record r;
  char err[128], out[128];
  ck_assert_msg(CDL_Parse("(1700000000.123456) vcan0 001#7FFF7FF0000007FF\n", &r, err, sizeof err) == 0, "%s", err);
  ck_assert_int_eq(r.sec, 1700000000);
  ck_assert_int_eq(r.nsec, 123456000);
  ck_assert_str_eq(r.ifname, "vcan0");
  ck_assert_uint_eq(r.frame.id, 1);
  ck_assert_int_eq(r.frame.len, 8);
  ck_assert_uint_eq(r.frame.data[7], 0xFF);
  ck_assert_int_gt(CDL_Format(&r, 6, out, sizeof out), 0);
  ck_assert_str_eq(out, "(1700000000.123456) vcan0 001#7FFF7FF0000007FF");
  ck_assert_int_eq(CDL_Parse("(1700000000.123456789) can1 12345678#0102 R", &r, err, sizeof err), 0);
  ck_assert_int_eq(r.nsec, 123456789);
  ck_assert_uint_eq(r.frame.id, 0x12345678u | CANF_EFF);
  ck_assert_int_eq(r.direction, 'R');
  CDL_Format(&r, 9, out, sizeof out);
  ck_assert_str_eq(out, "(1700000000.123456789) can1 12345678#0102");
  ck_assert_int_eq(CDL_Parse("(1.000000) vcan0 080#", &r, err, sizeof err), 0);   /* SYNC, no data */
  ck_assert_int_eq(r.frame.len, 0);
  ck_assert_int_eq(CDL_Parse("(1.000000) vcan0 701#R", &r, err, sizeof err), 0);
  ck_assert(r.frame.id & CANF_RTR);
  ck_assert_int_eq(CDL_Parse("(1.000000) vcan0 123#R4", &r, err, sizeof err), 0);
  CDL_Format(&r, 6, out, sizeof out);
  ck_assert_str_eq(out, "(1.000000) vcan0 123#R4");   /* the RTR length survives */
  ck_assert_int_eq(CDL_Parse("(1.000000) can0 20000040#0000000000000000", &r, err, sizeof err), 0);
  ck_assert(r.frame.id & CANF_ERR);                    /* a candump -e error frame */
  CDL_Format(&r, 6, out, sizeof out);
  ck_assert_str_eq(out, "(1.000000) can0 20000040#0000000000000000");
  const char *bad[][2] = {
    {"1.000000) vcan0 001#00", "timestamp"},
    {"(1.0000) vcan0 001#00", "6 or 9 decimals"},
    {"(1.000000) vcan0 0001#00", "3 (11-bit) or 8 (29-bit)"},
    {"(1.000000) vcan0 800#00", "out of range"},
    {"(1.000000) vcan0 001#000", "odd number"},
    {"(1.000000) vcan0 001#000102030405060708", "more than 8"},
    {"(1.000000) vcan0 001##1", "CAN FD"},
    {"(1.000000) vcan0 001#00 junk", "unexpected text"},
  };
  for (unsigned i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    ck_assert_int_eq(CDL_Parse(bad[i][0], &r, err, sizeof err), -1);
    ck_assert_msg(strstr(err, bad[i][1]) != NULL, "'%s': '%s' lacks '%s'", bad[i][0], err, bad[i][1]);
  }
}
END_TEST

START_TEST(bus_budget_figures)
{
  /* design.md section 5: MIT command + reply = 250 bits a motor a cycle */
  ck_assert_int_eq(BB_FrameBits(8) + BB_FrameBits(6), 250);
  bb_motor m[18];
  for (int i = 0; i < 18; i++)
    m[i] = (bb_motor){0, BB_MIT, 6};
  bb_bus bus = {"can0", 1e6, 0, 0, 0, 0};
  ck_assert_int_eq(BB_Compute(m, 3, 1000.0, 0.0, &bus, 1), 0);   /* 3 motors at 1 kHz */
  ck_assert_double_eq_tol(bus.load, 0.75, 1e-12);
  ck_assert_int_eq(BB_Compute(m, 6, 500.0, 0.0, &bus, 1), 0);    /* 6 at 500 Hz */
  ck_assert_double_eq_tol(bus.load, 0.75, 1e-12);
  ck_assert_int_eq(BB_Compute(m, 18, 220.0, 0.0, &bus, 1), 0);   /* 18 near 220 Hz: 99 % */
  ck_assert_double_eq_tol(bus.load, 0.99, 1e-12);
  ck_assert_int_eq(BB_Compute(m, 18, 500.0, 0.0, &bus, 1), 1);   /* refused */
  char table[512];
  BB_FormatTable(&bus, 1, 500.0, table, sizeof table);
  ck_assert_ptr_nonnull(strstr(table, "REFUSED"));
  /* one bus per leg at 1 kHz */
  bb_bus legs[6];
  for (int b = 0; b < 6; b++)
    legs[b] = (bb_bus){"can", 1e6, 0, 0, 0, 0};
  for (int i = 0; i < 18; i++)
    m[i].bus = i / 3;
  ck_assert_int_eq(BB_Compute(m, 18, 1000.0, 0.0, legs, 6), 0);
  for (int b = 0; b < 6; b++)
    ck_assert_double_eq_tol(legs[b].load, 0.75, 1e-12);
  /* CiA 402: RPDO1 4 B + TPDO1 6 B + TPDO2 6 B a node, a SYNC a bus, heartbeats */
  bb_motor co[3] = {{0, BB_CIA402, 0}, {0, BB_CIA402, 0}, {0, BB_CIA402, 0}};
  ck_assert_int_eq(BB_Compute(co, 3, 500.0, 10.0, &bus, 1), 0);
  ck_assert_double_eq_tol(bus.bits_per_cycle, 3 * (95 + 115 + 115) + 55, 1e-9);
  ck_assert_double_eq_tol(bus.bits_per_second, (3 * 325 + 55) * 500.0 + 3 * 10.0 * 65, 1e-6);
  ck_assert_int_eq(BB_Compute(co, 3, 1000.0, 10.0, &bus, 1), 1);   /* 103 %: refused */
  /* bad arguments */
  m[0].bus = 7;
  ck_assert_int_eq(BB_Compute(m, 18, 1000.0, 0.0, legs, 6), -1);
  ck_assert_int_eq(BB_Compute(co, 3, 0.0, 0.0, &bus, 1), -1);
}
END_TEST

/* A scripted CiA 402 drive: its statusword answers controlwords as the
 * standard's state machine does; `fault_at` makes it fall into fault. */
typedef struct {
  uint16_t sw;
  uint16_t last_cw;
} scripted_drive;

static void drive_step(scripted_drive *d, uint16_t cw)
{
  const cia402_state s = MOT_Cia402State(d->sw);
  if (s == CIA_FAULT) {
    if ((cw & 0x80) && !(d->last_cw & 0x80))
      d->sw = 0x0240;   /* reset -> switch on disabled */
  } else if ((cw & 0x87) == 0x06) {
    d->sw = 0x0221;     /* shutdown -> ready to switch on */
  } else if ((cw & 0x8F) == 0x07 && s == CIA_READY_TO_SWITCH_ON) {
    d->sw = 0x0223;     /* switch on -> switched on */
  } else if ((cw & 0x8F) == 0x0F && (s == CIA_SWITCHED_ON || s == CIA_OPERATION_ENABLED)) {
    d->sw = 0x0227;     /* enable operation */
  }
  d->last_cw = cw;
}

static hf_can_frame tpdo1(uint32_t node, uint16_t sw, int32_t pos)
{
  hf_can_frame f = {0x180 + node, 6, {(uint8_t)sw, (uint8_t)(sw >> 8), (uint8_t)pos,
                                      (uint8_t)(pos >> 8), (uint8_t)(pos >> 16), (uint8_t)(pos >> 24), 0, 0}};
  return f;
}

/* The bring-up through poll at 2 ms a cycle against a scripted drive that
 * answers every SDO write (abort code `abort` for the `refuse`th one, none
 * for the `lose`th once, or every time from it on if lose_always), enters
 * operational on NMT start and then sends a TPDO1 a cycle. Checks every
 * write against what the driver must configure. Returns 0 once enabling,
 * or MOT_E_BRINGUP; *writes (may be NULL) gets the SDO writes seen. */
static int bring_up_ex(const motor_config *c, motor_state *st, scripted_drive *d, int refuse,
                       uint32_t abort, int lose, int lose_always, int *writes)
{
  hf_can_frame f[8];
  motor_feedback fb;
  ck_assert_int_eq(MOT_DRIVER_CIA402.enable(c, st, f, 8), 2);
  ck_assert(f[0].id == 0 && f[0].data[0] == 0x80 && f[0].data[1] == c->node_id);   /* pre-op */
  ck_assert(f[1].id == 0x200 + c->node_id && f[1].data[0] == 0x06);   /* shutdown */
  int operational = 0, seen = 0, lost = 0;
  for (int cycle = 0; cycle < 400; cycle++) {
    const double now = 0.002 * cycle;
    const int n = MOT_DRIVER_CIA402.poll(c, st, now, f, 8);
    if (n == MOT_E_BRINGUP) {
      if (writes)
        *writes = seen;
      return n;
    }
    ck_assert_int_ge(n, 0);
    for (int k = 0; k < n; k++) {
      if (f[k].id == 0 && f[k].data[0] == 0x01) {   /* NMT start */
        ck_assert_uint_eq(f[k].data[1], c->node_id);
        operational = 1;
        continue;
      }
      ck_assert_uint_eq(f[k].id, 0x600 + c->node_id);
      const uint16_t index = (uint16_t)(f[k].data[1] | f[k].data[2] << 8);
      const uint32_t v = (uint32_t)f[k].data[4] | (uint32_t)f[k].data[5] << 8 |
                         (uint32_t)f[k].data[6] << 16 | (uint32_t)f[k].data[7] << 24;
      /* the mapping this driver reads: TPDO1 = statusword, position */
      if (index == 0x1A00 && f[k].data[3] == 1)
        ck_assert_uint_eq(v, 0x60410010u);
      if (index == 0x1A00 && f[k].data[3] == 2)
        ck_assert_uint_eq(v, 0x60640020u);
      if (index == 0x1800 && f[k].data[3] == 2)
        ck_assert_uint_eq(v, 1u);   /* every SYNC */
      if (index == 0x1800 && f[k].data[3] == 1 && !(v & 0x80000000u))
        ck_assert_uint_eq(v, 0x180u + c->node_id);
      if (index == 0x6060)
        ck_assert(f[k].data[0] == 0x2F && v == 10);
      seen++;
      if ((lose == seen && !lost) || (lose_always && seen >= lose)) {
        lost = 1;
        continue;
      }
      hf_can_frame ans = {0x580 + c->node_id, 8, {0x60, f[k].data[1], f[k].data[2], f[k].data[3],
                                                  0, 0, 0, 0}};
      if (refuse == seen) {
        ans.data[0] = 0x80;
        for (int b = 0; b < 4; b++)
          ans.data[4 + b] = (uint8_t)(abort >> (8 * b));
      }
      ck_assert_int_eq(MOT_DRIVER_CIA402.decode(c, st, &ans, now, &fb), 0);
    }
    if (operational) {
      hf_can_frame t = tpdo1(c->node_id, d->sw, 0);
      MOT_DRIVER_CIA402.decode(c, st, &t, now + 0.001, &fb);
    }
    if (st->bringup == MOT_BU_ENABLING) {
      if (writes)
        *writes = seen;
      return 0;
    }
  }
  return -99;
}

static int bring_up(const motor_config *c, motor_state *st, scripted_drive *d, int refuse,
                    uint32_t abort, int *writes)
{
  return bring_up_ex(c, st, d, refuse, abort, -1, 0, writes);
}

/* Every step of the bring-up has a timeout and a retry budget, and its
 * failure is named with the SDO abort code (issue 11). */
START_TEST(cia402_bringup_failures)
{
  motor_config c;
  memset(&c, 0, sizeof c);
  c.node_id = 7;
  c.rated_torque = 2.0;
  c.counts_per_rad = 1000.0;
  motor_state st;
  scripted_drive d = {0x0240, 0};
  char why[200];
  int writes = 0;
  /* all answered: 23 writes, then NMT start */
  MOT_InitState(&st);
  ck_assert_int_eq(bring_up(&c, &st, &d, 0, 0, &writes), 0);
  ck_assert_int_eq(writes, 23);
  /* one answer lost: the write goes again after the timeout, and it goes on */
  MOT_InitState(&st);
  ck_assert_int_eq(bring_up_ex(&c, &st, &d, 0, 0, 5, 0, &writes), 0);
  ck_assert_int_eq(writes, 24);
  /* the 11th write refused (0x06040041: object cannot be mapped): failed at
   * once, named with the index and the code; the enable sequence never starts */
  MOT_InitState(&st);
  ck_assert_int_eq(bring_up(&c, &st, &d, 11, 0x06040041u, &writes), MOT_E_BRINGUP);
  ck_assert_int_eq(writes, 11);
  ck_assert_int_eq(st.bringup, MOT_BU_FAILED);
  MOT_DRIVER_CIA402.describe_bringup(&c, &st, why, sizeof why);
  ck_assert_msg(strstr(why, "SDO write 0x1A00:01 (TPDO1 mapping: statusword) refused, abort code "
                            "0x06040041") != NULL, "%s", why);
  hf_can_frame f[4];
  const motor_setpoint sp = {0, 0, 0, 0, 1.0};
  hf_can_frame t = tpdo1(7, 0x0221, 0);
  motor_feedback fb;
  MOT_DRIVER_CIA402.decode(&c, &st, &t, 9.0, &fb);
  MOT_DRIVER_CIA402.encode(&c, &st, &sp, f, 4, NULL);
  ck_assert(f[0].data[0] == 0x06 && f[0].data[2] == 0 && f[0].data[3] == 0);   /* held, no torque */
  /* no answer at all from the 3rd write on: three tries, then named */
  MOT_InitState(&st);
  ck_assert_int_eq(bring_up_ex(&c, &st, &d, 0, 0, 3, 1, &writes), MOT_E_BRINGUP);
  ck_assert_int_eq(writes, 5);   /* the 3rd, tried three times */
  MOT_DRIVER_CIA402.describe_bringup(&c, &st, why, sizeof why);
  ck_assert_msg(strstr(why, "SDO write 0x1600:00 (RPDO1 mapping cleared) not answered in 100 ms, "
                            "3 tries") != NULL, "%s", why);
  /* the budget comes from the configuration */
  c.step_timeout = 0.02;
  c.step_tries = 5;
  MOT_InitState(&st);
  ck_assert_int_eq(bring_up_ex(&c, &st, &d, 0, 0, 1, 1, &writes), MOT_E_BRINGUP);
  ck_assert_int_eq(writes, 5);
  /* enabling that stalls (the drive never leaves switch on disabled) */
  c.step_timeout = 0.1;
  c.step_tries = 3;
  MOT_InitState(&st);
  scripted_drive stuck = {0x0240, 0};
  ck_assert_int_eq(bring_up(&c, &st, &stuck, 0, 0, NULL), 0);
  int r = 0;
  for (int cycle = 0; cycle < 400 && r == 0; cycle++) {
    hf_can_frame s2 = tpdo1(7, 0x0240, 0);
    MOT_DRIVER_CIA402.decode(&c, &st, &s2, 2.0 + 0.002 * cycle, &fb);
    r = MOT_DRIVER_CIA402.poll(&c, &st, 2.0 + 0.002 * cycle, f, 4);
    MOT_DRIVER_CIA402.encode(&c, &st, &sp, f, 4, NULL);
  }
  ck_assert_int_eq(r, MOT_E_BRINGUP);
  MOT_DRIVER_CIA402.describe_bringup(&c, &st, why, sizeof why);
  ck_assert_msg(strstr(why, "enabling: statusword 0x0240 (switch on disabled)") != NULL, "%s", why);
  /* enable again starts over */
  ck_assert_int_eq(MOT_DRIVER_CIA402.enable(&c, &st, f, 4), 2);
  ck_assert_int_eq(st.bringup, MOT_BU_SDO);
}
END_TEST

START_TEST(cia402_state_machine)
{
  motor_config c;
  memset(&c, 0, sizeof c);
  c.node_id = 5;
  c.rated_torque = 2.0;
  c.counts_per_rad = 1000.0;
  motor_state st;
  MOT_InitState(&st);
  hf_can_frame f[4];
  motor_feedback fb;
  scripted_drive d = {0x0240, 0};
  /* the bring-up: pre-operational, the SDO writes one by one, NMT start */
  ck_assert_int_eq(bring_up(&c, &st, &d, 0, -1, NULL), 0);
  ck_assert(st.mode_confirmed && st.sdo_abort == 0);
  ck_assert_int_eq(st.bringup, MOT_BU_ENABLING);
  const motor_setpoint sp = {0, 0, 0, 0, 1.0};   /* 1 N m = 500 per-mille */
  int16_t torque = 0;
  uint16_t cw = 0x06;
  int steps = 0;
  for (; steps < 10; steps++) {
    drive_step(&d, cw);
    hf_can_frame t = tpdo1(5, d.sw, 1234);
    ck_assert_int_eq(MOT_DRIVER_CIA402.decode(&c, &st, &t, 0.1 + 0.001 * steps, &fb), 1);
    ck_assert_int_ge(MOT_DRIVER_CIA402.poll(&c, &st, 0.1 + 0.001 * steps, f, 4), 0);
    ck_assert_int_eq(MOT_DRIVER_CIA402.encode(&c, &st, &sp, f, 4, NULL), 1);
    cw = (uint16_t)(f[0].data[0] | f[0].data[1] << 8);
    torque = (int16_t)(f[0].data[2] | f[0].data[3] << 8);
    if (MOT_Cia402State(d.sw) == CIA_OPERATION_ENABLED)
      break;
    ck_assert_int_eq(torque, 0);   /* no torque before operation enabled */
  }
  ck_assert_int_eq(MOT_Cia402State(d.sw), CIA_OPERATION_ENABLED);
  ck_assert_int_le(steps, 4);
  ck_assert_int_eq(torque, 500);
  MOT_DRIVER_CIA402.poll(&c, &st, 0.12, f, 4);
  ck_assert_int_eq(st.bringup, MOT_BU_READY);
  ck_assert_double_eq_tol(fb.q, 1.234, 1e-12);
  /* a reset asked while the drive is not in fault is forgotten at once: it
   * never fires on a later fault by itself */
  ck_assert_int_eq(MOT_DRIVER_CIA402.fault_reset(&c, &st, f, 4), 0);
  MOT_DRIVER_CIA402.encode(&c, &st, &sp, f, 4, NULL);
  ck_assert_int_eq(st.fault_reset_request, 0);
  /* the drive faults: the fault latches (bit 7 stays low, torque 0, for as
   * long as it lasts), until fault_reset asks for one rising edge on bit 7;
   * then it enables again */
  d.sw = 0x0208;
  for (steps = 0; steps < 20; steps++) {
    hf_can_frame t = tpdo1(5, d.sw, 0);
    MOT_DRIVER_CIA402.decode(&c, &st, &t, 1.0 + 0.001 * steps, &fb);
    ck_assert(fb.has_error);
    MOT_DRIVER_CIA402.encode(&c, &st, &sp, f, 4, NULL);
    cw = (uint16_t)(f[0].data[0] | f[0].data[1] << 8);
    torque = (int16_t)(f[0].data[2] | f[0].data[3] << 8);
    ck_assert_int_eq(cw & 0x80, 0);
    ck_assert_int_eq(torque, 0);
    drive_step(&d, cw);
    ck_assert_int_eq(MOT_Cia402State(d.sw), CIA_FAULT);
  }
  ck_assert_int_eq(MOT_DRIVER_CIA402.fault_reset(&c, &st, f, 4), 0);   /* carried by encode */
  int resets = 0;
  for (steps = 0; steps < 12; steps++) {
    hf_can_frame t = tpdo1(5, d.sw, 0);
    MOT_DRIVER_CIA402.decode(&c, &st, &t, 1.1 + 0.001 * steps, &fb);
    MOT_DRIVER_CIA402.encode(&c, &st, &sp, f, 4, NULL);
    cw = (uint16_t)(f[0].data[0] | f[0].data[1] << 8);
    torque = (int16_t)(f[0].data[2] | f[0].data[3] << 8);
    resets += (cw & 0x80) != 0;
    if (MOT_Cia402State(d.sw) != CIA_OPERATION_ENABLED)
      ck_assert_int_eq(torque, 0);
    drive_step(&d, cw);
    if (MOT_Cia402State(d.sw) == CIA_OPERATION_ENABLED && steps > 2)
      break;
  }
  ck_assert_int_eq(resets, 1);   /* one reset, not one every other cycle */
  ck_assert_int_eq(MOT_Cia402State(d.sw), CIA_OPERATION_ENABLED);
  /* quick stop active: left by disable voltage */
  hf_can_frame qs = tpdo1(5, 0x0217, 0);
  MOT_DRIVER_CIA402.decode(&c, &st, &qs, 2.0, &fb);
  MOT_DRIVER_CIA402.encode(&c, &st, &sp, f, 4, NULL);
  ck_assert_int_eq(f[0].data[0], 0x00);
  ck_assert(f[0].data[2] == 0 && f[0].data[3] == 0);
  /* a heartbeat is recorded, but liveness is the TPDOs alone: a node whose
   * PDOs stopped ages on while its heartbeat goes on */
  hf_can_frame hb = {0x705, 1, {0x05}};
  ck_assert_int_eq(MOT_DRIVER_CIA402.decode(&c, &st, &hb, 5.0, &fb), 0);
  ck_assert(st.have_nmt && st.nmt_state == 0x05);
  ck_assert_double_eq_tol(MOT_HeartbeatAge(&st, 5.2), 0.2, 1e-12);
  ck_assert_double_eq_tol(MOT_Age(&st, 5.2), 5.2 - 2.0, 1e-12);   /* the quick-stop TPDO at 2 s */
  hf_can_frame sdo_ok = {0x585, 8, {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}};
  MOT_DRIVER_CIA402.decode(&c, &st, &sdo_ok, 5.1, &fb);
  ck_assert_double_eq_tol(MOT_Age(&st, 5.2), 5.2 - 2.0, 1e-12);   /* nor does an SDO answer */
  hf_can_frame other = {0x706, 1, {0x05}};
  ck_assert_int_eq(MOT_DRIVER_CIA402.decode(&c, &st, &other, 6.0, &fb), MOT_E_NOT_MINE);
  /* disable: shutdown, torque 0; NaN refused */
  ck_assert_int_eq(MOT_DRIVER_CIA402.disable(&c, &st, f, 1), 1);
  ck_assert(f[0].data[0] == 0x06 && f[0].data[2] == 0 && f[0].data[3] == 0);
  const motor_setpoint nan_sp = {0, 0, 0, 0, NAN};
  ck_assert_int_eq(MOT_DRIVER_CIA402.encode(&c, &st, &nan_sp, f, 1, NULL), MOT_E_NOT_FINITE);
  hf_can_frame sync;
  MOT_Cia402Sync(&sync);
  ck_assert(sync.id == 0x080 && sync.len == 0);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("drivers");
  TCase *tc = tcase_create("core");
  tcase_set_timeout(tc, 60);
  tcase_add_test(tc, mit_vectors);
  tcase_add_test(tc, mit_rejects_non_finite);
  tcase_add_test(tc, mit_round_trip_within_one_step);
  tcase_add_test(tc, mit_decode_filters);
  tcase_add_test(tc, cia402_state_machine);
  tcase_add_test(tc, cia402_bringup_failures);
  tcase_add_test(tc, candump_lines);
  tcase_add_test(tc, bus_budget_figures);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
