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
  hf_can_frame f[2];
  char h[17];
  unsigned clamped;
  /* the all-zero command of design.md section 5 */
  const motor_setpoint zero = {0, 0, 0, 0, 0};
  ck_assert_int_eq(MOT_DRIVER_MIT.encode(&c, &zero, f, 1, &clamped), 1);
  hex(&f[0], h);
  ck_assert_str_eq(h, "7FFF7FF0000007FF");
  ck_assert_uint_eq(f[0].id, 1);
  ck_assert_uint_eq(clamped, 0);
  /* extremes: every field at its maximum, then its minimum */
  const motor_setpoint hi = {12.5, 50, 500, 5, 18};
  MOT_DRIVER_MIT.encode(&c, &hi, f, 1, &clamped);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFF");
  const motor_setpoint lo = {-12.5, -50, 0, 0, -18};
  MOT_DRIVER_MIT.encode(&c, &lo, f, 1, &clamped);
  hex(&f[0], h);
  ck_assert_str_eq(h, "0000000000000000");
  /* beyond the range: clamped, and said so */
  const motor_setpoint over = {100, -100, 900, -1, 40};
  MOT_DRIVER_MIT.encode(&c, &over, f, 1, &clamped);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFF000FFF000FFF");
  ck_assert_uint_eq(clamped, MOT_CLAMP_Q | MOT_CLAMP_QD | MOT_CLAMP_KP | MOT_CLAMP_KD | MOT_CLAMP_TAU);
  /* the field layout: Kp in the low nibble of d3 and d4, Kd in d5 and the
   * high nibble of d6 (the sample code's bug ORs Kp into d6) */
  const motor_setpoint kp_only = {0, 0, 500, 0, 0};
  MOT_DRIVER_MIT.encode(&c, &kp_only, f, 1, NULL);
  hex(&f[0], h);
  ck_assert_str_eq(h, "7FFF7FFFFF0007FF");
  /* special frames */
  ck_assert_int_eq(MOT_DRIVER_MIT.enable(&c, f, 1), 1);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFC");
  ck_assert_int_eq(MOT_DRIVER_MIT.disable(&c, f, 1), 1);
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFD");
  ck_assert_int_eq(MOT_DRIVER_MIT.set_zero(&c, f, 2), 2);   /* FD before FE */
  hex(&f[0], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFD");
  hex(&f[1], h);
  ck_assert_str_eq(h, "FFFFFFFFFFFFFFFE");
  ck_assert_int_eq(MOT_DRIVER_MIT.set_zero(&c, f, 1), MOT_E_SPACE);
}
END_TEST

START_TEST(mit_rejects_non_finite)
{
  const motor_config c = ak80(3);
  hf_can_frame f;
  memset(&f, 0xAA, sizeof f);
  const double bad[] = {NAN, INFINITY, -INFINITY};
  for (int field = 0; field < 5; field++)
    for (int k = 0; k < 3; k++) {
      motor_setpoint sp = {0, 0, 0, 0, 0};
      double *v = field == 0 ? &sp.q : field == 1 ? &sp.qd : field == 2 ? &sp.kp : field == 3 ? &sp.kd : &sp.tau;
      *v = bad[k];
      ck_assert_int_eq(MOT_DRIVER_MIT.encode(&c, &sp, &f, 1, NULL), MOT_E_NOT_FINITE);
    }
  ck_assert_uint_eq(f.id, 0xAAAAAAAAu);   /* nothing written */
}
END_TEST

START_TEST(mit_round_trip_within_one_step)
{
  const motor_config c = ak80(7);
  const mit_ranges *r = &c.mit;
  pg_rng rng;
  PG_Seed(&rng, 31);
  for (int n = 0; n < 100000; n++) {
    const motor_setpoint sp = {PG_Uniform(&rng, r->p_min, r->p_max), PG_Uniform(&rng, r->v_min, r->v_max),
                               0, 0, PG_Uniform(&rng, r->t_min, r->t_max)};
    hf_can_frame cmd;
    ck_assert_int_eq(MOT_DRIVER_MIT.encode(&c, &sp, &cmd, 1, NULL), 1);
    /* a reply carrying the same p, v and torque fields, as a drive echoes */
    hf_can_frame rep = {0, 6, {7, cmd.data[0], cmd.data[1], cmd.data[2],
                               (uint8_t)((cmd.data[3] & 0xF0) | (cmd.data[6] & 0x0F)), cmd.data[7], 0, 0}};
    motor_feedback fb;
    ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &rep, &fb), 1);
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
  motor_feedback fb;
  hf_can_frame rep8 = {0, 8, {5, 0x80, 0x00, 0x80, 0x08, 0x00, 41, 3}};
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &rep8, &fb), 1);
  ck_assert(fb.has_temperature && fb.temperature == 41.0 && fb.has_error && fb.error == 3);
  hf_can_frame other = rep8;
  other.data[0] = 6;   /* another motor's reply */
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &other, &fb), MOT_E_NOT_MINE);
  hf_can_frame wrong_id = rep8;
  wrong_id.id = 0x10;   /* not from the master id */
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &wrong_id, &fb), MOT_E_NOT_MINE);
  hf_can_frame short7 = rep8;
  short7.len = 7;
  ck_assert_int_eq(MOT_DRIVER_MIT.decode(&c, &short7, &fb), MOT_E_MALFORMED);
  ck_assert_ptr_eq(MOT_FindDriver("mit"), &MOT_DRIVER_MIT);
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

int main(void)
{
  Suite *s = suite_create("drivers");
  TCase *tc = tcase_create("core");
  tcase_set_timeout(tc, 60);
  tcase_add_test(tc, mit_vectors);
  tcase_add_test(tc, mit_rejects_non_finite);
  tcase_add_test(tc, mit_round_trip_within_one_step);
  tcase_add_test(tc, mit_decode_filters);
  tcase_add_test(tc, candump_lines);
  tcase_add_test(tc, bus_budget_figures);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
