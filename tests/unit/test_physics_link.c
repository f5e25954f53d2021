/* test_physics_link.c: the world link's messages (sim_replay/sim/physics_link.c)
 * over a socketpair: what one end sends the other reads whole, bytes that
 * are not a message are skipped to the next one, a payload too long for
 * the reader is skipped with -EMSGSIZE, and the end of the stream and a
 * silent peer are told apart (-EPIPE, -ETIMEDOUT). */
#define _GNU_SOURCE
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "sim_replay/sim/physics_link.h"
#include "test_util.h"

static int end[2];

static void setup(void)
{
  ck_assert_int_eq(socketpair(AF_UNIX, SOCK_STREAM, 0, end), 0);
}

static void teardown(void)
{
  close(end[0]);
  if (end[1] >= 0)
    close(end[1]);
}

START_TEST(a_message_arrives_whole)
{
  wl_step st;
  memset(&st, 0, sizeof st);
  st.tau[5][2] = -3.25;
  st.push[1] = 60.0;
  ck_assert_int_eq(WL_Send(end[0], WL_STEP, &st, sizeof st), 0);
  wl_step got;
  uint32_t type = 0;
  size_t len = 0;
  ck_assert_int_eq(WL_Receive(end[1], &type, &got, sizeof got, &len, 1000), 0);
  ck_assert_uint_eq(type, WL_STEP);
  ck_assert_uint_eq(len, sizeof st);
  ck_assert(memcmp(&got, &st, sizeof st) == 0);
}
END_TEST

START_TEST(bytes_that_are_not_a_message_are_skipped)
{
  /* a torn message (a header's first bytes, junk) and then a whole one */
  const unsigned char junk[] = {0x48, 0x46, 0x57, 0x00, 1, 2, 3, 0x48, 0x46, 9, 9, 9, 9, 9, 9, 9, 9};
  ck_assert_int_eq(write(end[0], junk, sizeof junk), (ssize_t)sizeof junk);
  ck_assert_int_eq(WL_Send(end[0], WL_ERROR, "late", 4), 0);
  char buf[16];
  uint32_t type = 0;
  size_t len = 0;
  ck_assert_int_eq(WL_Receive(end[1], &type, buf, sizeof buf, &len, 1000), 0);
  ck_assert_uint_eq(type, WL_ERROR);
  ck_assert_uint_eq(len, 4);
  ck_assert(memcmp(buf, "late", 4) == 0);
}
END_TEST

START_TEST(a_payload_too_long_is_skipped)
{
  char big[256];
  memset(big, 'x', sizeof big);
  ck_assert_int_eq(WL_Send(end[0], WL_CREATE, big, sizeof big), 0);
  ck_assert_int_eq(WL_Send(end[0], WL_ERROR, "next", 4), 0);
  char buf[16];
  uint32_t type = 0;
  size_t len = 0;
  ck_assert_int_eq(WL_Receive(end[1], &type, buf, sizeof buf, &len, 1000), -EMSGSIZE);
  ck_assert_uint_eq(type, WL_CREATE);
  ck_assert_uint_eq(len, sizeof big);
  ck_assert_int_eq(WL_Receive(end[1], &type, buf, sizeof buf, &len, 1000), 0);   /* the next one intact */
  ck_assert_uint_eq(type, WL_ERROR);
  ck_assert(memcmp(buf, "next", 4) == 0);
  /* and a sender refuses what no reader would take */
  ck_assert_int_eq(WL_Send(end[0], WL_CREATE, big, WL_MAX_PAYLOAD + 1), -EMSGSIZE);
}
END_TEST

START_TEST(the_end_and_silence_are_told_apart)
{
  char buf[16];
  uint32_t type = 0;
  size_t len = 0;
  ck_assert_int_eq(WL_Receive(end[1], &type, buf, sizeof buf, &len, 50), -ETIMEDOUT);
  /* half a header, then the peer goes: the end of the stream, not a message */
  const uint32_t magic = WL_MAGIC;
  ck_assert_int_eq(write(end[0], &magic, sizeof magic), (ssize_t)sizeof magic);
  close(end[0]);
  end[0] = -1;
  ck_assert_int_eq(WL_Receive(end[1], &type, buf, sizeof buf, &len, 1000), -EPIPE);
  end[0] = dup(end[1]);   /* (for teardown) */
}
END_TEST

START_TEST(open_names_what_is_wrong)
{
  char err[256];
  ck_assert_int_eq(WL_Open("/nonexistent/world.sock", err, sizeof err), -ENOENT);
  ck_assert_ptr_nonnull(strstr(err, "/nonexistent/world.sock: "));
  /* a socket nobody listens on */
  char path[] = "/tmp/hexforce-wl-XXXXXX";
  ck_assert_ptr_nonnull(mkdtemp(path));
  char sock[64];
  snprintf(sock, sizeof sock, "%s/s", path);
  const int l = socket(AF_UNIX, SOCK_STREAM, 0);
  struct sockaddr_un a;
  memset(&a, 0, sizeof a);
  a.sun_family = AF_UNIX;
  snprintf(a.sun_path, sizeof a.sun_path, "%s", sock);
  ck_assert_int_eq(bind(l, (const struct sockaddr *)&a, sizeof a), 0);
  close(l);   /* bound, never listened on */
  ck_assert_int_eq(WL_Open(sock, err, sizeof err), -ECONNREFUSED);
  ck_assert_ptr_nonnull(strstr(err, "connect"));
  unlink(sock);
  rmdir(path);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("world_link");
  TCase *tc = tcase_create("world_link");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_add_test(tc, a_message_arrives_whole);
  tcase_add_test(tc, bytes_that_are_not_a_message_are_skipped);
  tcase_add_test(tc, a_payload_too_long_is_skipped);
  tcase_add_test(tc, the_end_and_silence_are_told_apart);
  tcase_add_test(tc, open_names_what_is_wrong);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
