/* test_can_transport.c: the SocketCAN transport's data path on a
 * socketpair (no root, no CAN needed): batching, receive, error frames,
 * and injected ENOBUFS / ENETDOWN. The real-interface tests are in
 * test_vcan.c. */
#define _GNU_SOURCE
#include "drivers/can_transport.h"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "test_util.h"

static int pair[2];
static cant_bus *bus;

static void setup(void)
{
  ck_assert_int_eq(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, pair), 0);
  char err[128];
  bus = CANT_OpenFd(pair[0], "pair0", NULL, err, sizeof err);
  ck_assert_msg(bus != NULL, "%s", err);
}

static void teardown(void)
{
  CANT_Close(bus);
  close(pair[1]);
}

static hf_can_frame frame(uint32_t id, int len, uint8_t fill)
{
  hf_can_frame f;
  memset(&f, 0, sizeof f);
  f.id = id;
  f.len = (uint8_t)len;
  memset(f.data, fill, (size_t)len);
  return f;
}

START_TEST(open_fd_refuses_a_bad_descriptor_or_name)
{
  char err[128];
  ck_assert_ptr_null(CANT_OpenFd(-1, "pairX", NULL, err, sizeof err));
  ck_assert_ptr_nonnull(strstr(err, "bad descriptor or name"));
  err[0] = '\0';
  ck_assert_ptr_null(CANT_OpenFd(pair[1], NULL, NULL, err, sizeof err));
  ck_assert_ptr_nonnull(strstr(err, "bad descriptor or name"));
}
END_TEST

START_TEST(send_batch_reaches_the_peer)
{
  hf_can_frame out[18];
  for (int i = 0; i < 18; i++)
    out[i] = frame((uint32_t)(i + 1), 8, (uint8_t)i);
  ck_assert_int_eq(CANT_Send(bus, out, 18), 18);
  for (int i = 0; i < 18; i++) {
    struct can_frame c;
    ck_assert_int_eq(read(pair[1], &c, sizeof c), (int)sizeof c);
    ck_assert_uint_eq(c.can_id, (unsigned)(i + 1));
    ck_assert_int_eq(c.len, 8);
    ck_assert_int_eq(c.data[7], i);
  }
  ck_assert_uint_eq(CANT_Stats(bus)->tx_frames, 18);
  /* 29-bit and remote frames keep their flags */
  hf_can_frame ext = frame(0x1ABCDEF0u | CANF_EFF | CANF_RTR, 0, 0);
  ck_assert_int_eq(CANT_Send(bus, &ext, 1), 1);
  struct can_frame c;
  ck_assert_int_eq(read(pair[1], &c, sizeof c), (int)sizeof c);
  ck_assert_uint_eq(c.can_id, 0x1ABCDEF0u | CAN_EFF_FLAG | CAN_RTR_FLAG);
}
END_TEST

START_TEST(receive_data_and_error_frames)
{
  hf_can_frame in[8];
  ck_assert_int_eq(CANT_Receive(bus, in, NULL, 8), 0);   /* nothing pending: 0, no block */
  struct can_frame reply = {.can_id = 0x000, .len = 6, .data = {1, 2, 3, 4, 5, 6}};
  struct can_frame busoff = {.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF, .len = CAN_ERR_DLC};
  struct can_frame passive = {.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL, .len = CAN_ERR_DLC};
  passive.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  struct can_frame overflow = {.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL, .len = CAN_ERR_DLC};
  overflow.data[1] = CAN_ERR_CRTL_RX_OVERFLOW;
  struct can_frame restarted = {.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED, .len = CAN_ERR_DLC};
  const struct can_frame *seq[] = {&reply, &busoff, &passive, &overflow, &restarted, &reply};
  for (unsigned i = 0; i < 6; i++)
    ck_assert_int_eq(write(pair[1], seq[i], sizeof *seq[i]), (int)sizeof *seq[i]);
  cant_rx_meta meta[8];
  ck_assert_int_eq(CANT_Receive(bus, in, meta, 8), 2);   /* the two data frames */
  ck_assert_int_eq(in[0].len, 6);
  ck_assert_int_eq(in[1].data[5], 6);
  const cant_stats *st = CANT_Stats(bus);
  ck_assert_uint_eq(st->rx_frames, 2);
  ck_assert_uint_eq(st->err_frames, 4);
  ck_assert_uint_eq(st->err_bus_off, 1);
  ck_assert_uint_eq(st->err_passive, 1);
  ck_assert_uint_eq(st->err_ctrl_overflow, 1);
  ck_assert_uint_eq(st->err_restarted, 1);
  /* a record of the wrong size (CAN FD or garbage) is counted, not returned */
  const char junk[5] = {0};
  ck_assert_int_eq(write(pair[1], junk, sizeof junk), 5);
  ck_assert_int_eq(CANT_Receive(bus, in, meta, 8), 0);
  ck_assert_uint_eq(st->rx_errors, 1);
}
END_TEST

static int fail_errno, fail_after;
static int injected_sendmmsg(int fd, struct mmsghdr *m, unsigned n, int flags)
{
  if (fail_after <= 0) {
    errno = fail_errno;
    return -1;
  }
  const unsigned k = (unsigned)fail_after < n ? (unsigned)fail_after : n;
  fail_after -= (int)k;
  return sendmmsg(fd, m, k, flags);
}

START_TEST(injected_enobufs_and_enetdown)
{
  const cant_io inject = {injected_sendmmsg, NULL};   /* receive stays the real one */
  CANT_SetIo(bus, &inject);
  hf_can_frame out[6];
  for (int i = 0; i < 6; i++)
    out[i] = frame((uint32_t)(0x10 + i), 8, 0x55);
  /* queue full after 2 frames: the other 4 are dropped, counted, never queued */
  fail_errno = ENOBUFS;
  fail_after = 2;
  ck_assert_int_eq(CANT_Send(bus, out, 6), -ENOBUFS);
  const cant_stats *st = CANT_Stats(bus);
  ck_assert_uint_eq(st->tx_frames, 2);
  ck_assert_uint_eq(st->tx_dropped_nobufs, 4);
  ck_assert_int_eq(st->last_errno, ENOBUFS);
  /* the next cycle goes out whole: nothing stale was kept */
  fail_after = 100;
  ck_assert_int_eq(CANT_Send(bus, out, 6), 6);
  int got = 0;
  struct can_frame c;
  while (read(pair[1], &c, sizeof c) == (int)sizeof c)
    got++;
  ck_assert_int_eq(got, 8);
  /* interface down: the whole cycle dropped, the bus marked down until a
   * send succeeds again */
  fail_errno = ENETDOWN;
  fail_after = 0;
  ck_assert_int_eq(CANT_Send(bus, out, 6), -ENETDOWN);
  ck_assert_uint_eq(st->tx_dropped_netdown, 6);
  ck_assert_int_eq(st->down, 1);
  fail_after = 100;
  ck_assert_int_eq(CANT_Send(bus, out, 6), 6);
  ck_assert_int_eq(st->down, 0);
  ck_assert_uint_eq(st->tx_frames, 14);
  /* any other error: counted as such */
  fail_errno = EINVAL;
  fail_after = 0;
  ck_assert_int_eq(CANT_Send(bus, out, 3), -EINVAL);
  ck_assert_uint_eq(st->tx_errors, 3);
  /* a batch over the limit is refused whole, counted */
  hf_can_frame many[CANT_MAX_BATCH + 8];
  memset(many, 0, sizeof many);
  ck_assert_int_eq(CANT_Send(bus, many, CANT_MAX_BATCH + 8), -EMSGSIZE);
  ck_assert_uint_eq(st->tx_errors, 3 + CANT_MAX_BATCH + 8);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("can_transport");
  TCase *tc = tcase_create("socketpair");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_add_test(tc, open_fd_refuses_a_bad_descriptor_or_name);
  tcase_add_test(tc, send_batch_reaches_the_peer);
  tcase_add_test(tc, receive_data_and_error_frames);
  tcase_add_test(tc, injected_enobufs_and_enetdown);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
