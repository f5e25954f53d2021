/* test_lcmtypes.c: the generated LCM types: encode/decode round trips and a
 * publish/subscribe round trip over memq:// (in-process, no network). */
#include <lcm/lcm.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"
#include "hexforce_status_t.h"
#include "test_util.h"

START_TEST(body_state_round_trip)
{
  hexforce_body_state_t a;
  memset(&a, 0, sizeof a);
  a.utime = 1700000000123456;
  a.seq = 42;
  a.orientation[0] = 1.0;
  for (int j = 0; j < 6; j++) {
    a.feet[j][0] = 0.1 * j;
    a.feet[j][2] = -0.35;
    a.mode[j] = j < 3 ? HEXFORCE_BODY_STATE_T_STANCE : HEXFORCE_BODY_STATE_T_SWING;
  }
  a.delta = 0.25;
  const double load[6] = {-5, 10, -250, 3, 1, 2};
  memcpy(a.load, load, sizeof load);
  const int size = hexforce_body_state_t_encoded_size(&a);
  uint8_t buf[1024];
  ck_assert_int_gt(size, 0);
  ck_assert_int_le(size, (int)sizeof buf);
  ck_assert_int_eq(hexforce_body_state_t_encode(buf, 0, size, &a), size);
  hexforce_body_state_t b;
  ck_assert_int_eq(hexforce_body_state_t_decode(buf, 0, size, &b), size);
  ck_assert(b.utime == a.utime && b.seq == 42 && b.delta == 0.25);
  ck_assert(memcmp(b.feet, a.feet, sizeof a.feet) == 0 && memcmp(b.load, a.load, sizeof a.load) == 0);
  ck_assert_int_eq(b.mode[1], HEXFORCE_BODY_STATE_T_STANCE);
  hexforce_body_state_t_decode_cleanup(&b);
  /* a truncated packet is refused */
  ck_assert_int_lt(hexforce_body_state_t_decode(buf, 0, size - 1, &b), 0);
}
END_TEST

static int received;
static void on_command(const lcm_recv_buf_t *rbuf, const char *channel, const hexforce_command_t *msg,
                       void *user)
{
  (void)rbuf; (void)user;
  ck_assert_str_eq(channel, "HEXFORCE_COMMAND");
  ck_assert_int_eq(msg->command, HEXFORCE_COMMAND_T_ESTOP);
  ck_assert_str_eq(msg->reason, "test: operator pressed the button");
  received++;
}

START_TEST(publish_subscribe_memq)
{
  lcm_t *lcm = lcm_create("memq://");
  ck_assert_ptr_nonnull(lcm);
  hexforce_command_t_subscription_t *sub =
      hexforce_command_t_subscribe(lcm, "HEXFORCE_COMMAND", on_command, NULL);
  ck_assert_ptr_nonnull(sub);
  hexforce_command_t cmd = {.utime = 1, .command = HEXFORCE_COMMAND_T_ESTOP,
                            .reason = (char *)"test: operator pressed the button"};
  ck_assert_int_eq(hexforce_command_t_publish(lcm, "HEXFORCE_COMMAND", &cmd), 0);
  ck_assert_int_eq(lcm_handle_timeout(lcm, 1000), 1);
  ck_assert_int_eq(received, 1);
  hexforce_command_t_unsubscribe(lcm, sub);
  lcm_destroy(lcm);
}
END_TEST

START_TEST(status_variable_arrays)
{
  char *faults[2] = {(char *)"stale input", (char *)"can2: bus-off"};
  char *ifs[1] = {(char *)"can0"};
  int64_t tx[1] = {1000}, drop[1] = {2}, rx[1] = {998}, err[1] = {3}, busoff[1] = {1}, passive[1] = {2};
  int64_t unknown[1] = {7};
  double load[1] = {0.75};
  char *rejects[2] = {(char *)"malformed", (char *)"not_finite"};
  int64_t reject_count[2] = {4, 9};
  hexforce_status_t s = {.utime = 5, .state = HEXFORCE_STATUS_T_SAFE, .reason = (char *)"stale input",
                         .nfaults = 2, .faults = faults, .period_us = 2000.0, .wake_p50_us = 80.0,
                         .wake_p99_us = 210.0, .wake_max_us = 3100.0, .overruns = 3,
                         .input_age_us = 51000, .ninterfaces = 1, .ifname = ifs, .tx_frames = tx,
                         .tx_dropped = drop, .rx_frames = rx, .error_frames = err, .bus_off = busoff,
                         .error_passive = passive, .bus_load = load, .unknown_frames = unknown,
                         .nrejects = 2, .reject_reason = rejects, .reject_count = reject_count};
  uint8_t buf[2048];
  const int size = hexforce_status_t_encoded_size(&s);
  ck_assert_int_eq(hexforce_status_t_encode(buf, 0, (int)sizeof buf, &s), size);
  hexforce_status_t d;
  ck_assert_int_eq(hexforce_status_t_decode(buf, 0, size, &d), size);
  ck_assert_int_eq(d.nfaults, 2);
  ck_assert_str_eq(d.faults[1], "can2: bus-off");
  ck_assert_str_eq(d.ifname[0], "can0");
  ck_assert(d.bus_load[0] == 0.75 && d.overruns == 3);
  ck_assert(d.error_frames[0] == 3 && d.bus_off[0] == 1 && d.error_passive[0] == 2);
  ck_assert(d.unknown_frames[0] == 7);
  ck_assert_str_eq(d.reject_reason[1], "not_finite");
  ck_assert(d.reject_count[1] == 9);
  hexforce_status_t_decode_cleanup(&d);
}
END_TEST

/* For the cross-language test: one body state, encoded, into a file. */
static int write_sample(const char *path)
{
  hexforce_body_state_t a;
  memset(&a, 0, sizeof a);
  a.utime = 1700000000123456;
  a.seq = 7;
  a.orientation[0] = 1.0;
  for (int j = 0; j < 6; j++) {
    a.feet[j][0] = 0.5 + j;
    a.mode[j] = (int8_t)(j % 3);
  }
  a.delta = 0.5;
  a.load[2] = -250.0;
  uint8_t buf[1024];
  const int n = hexforce_body_state_t_encode(buf, 0, (int)sizeof buf, &a);
  FILE *f = fopen(path, "wb");
  if (n < 0 || !f || fwrite(buf, 1, (size_t)n, f) != (size_t)n || fclose(f) != 0)
    return 1;
  return 0;
}

int main(int argc, char **argv)
{
  if (argc == 3 && strcmp(argv[1], "--write-sample") == 0)
    return write_sample(argv[2]);
  Suite *su = suite_create("lcmtypes");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, body_state_round_trip);
  tcase_add_test(tc, publish_subscribe_memq);
  tcase_add_test(tc, status_variable_arrays);
  suite_add_tcase(su, tc);
  return TU_Run(su);
}
