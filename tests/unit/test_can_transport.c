/* test_can_transport.c: the SocketCAN transport's data path on a
 * socketpair (no root, no CAN needed): batching, receive, error frames,
 * and injected ENOBUFS / ENETDOWN. The real-interface tests are in
 * test_vcan.c. */
#define _GNU_SOURCE
#include "drivers/can_transport.h"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <stdio.h>
#include <string.h>
#include <stddef.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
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

/* No room asked for: nothing received, nothing claimed (the frames wait). */
START_TEST(receive_with_no_room_takes_nothing)
{
  const struct can_frame reply = {.can_id = 0x123, .len = 2, .data = {0xab, 0xcd}};
  ck_assert_int_eq(write(pair[1], &reply, sizeof reply), (int)sizeof reply);
  hf_can_frame got[2];
  ck_assert_int_eq(CANT_Receive(bus, got, NULL, 0), 0);
  ck_assert_int_eq(CANT_Receive(bus, got, NULL, -1), 0);
  ck_assert_int_eq(CANT_Receive(bus, got, NULL, 2), 1);
  ck_assert(got[0].id == 0x123 && got[0].len == 2 && got[0].data[1] == 0xcd);
}
END_TEST

/* A bus with as many reply ids as a socket's filters take (32: eight
 * CiA 402 drives' four PDOs) opens or fails cleanly, on any machine (no
 * such interface here, or no CAN in this kernel: its filters are built
 * first either way); one more is refused before anything is opened. */
START_TEST(open_takes_the_most_reply_ids_and_refuses_more)
{
  uint32_t ids[CANT_MAX_FILTERS + 1];
  for (int i = 0; i <= CANT_MAX_FILTERS; i++)
    ids[i] = i % 2 ? (0x100u + (uint32_t)i) : ((0x1000u + (uint32_t)i) | CANF_EFF);
  char err[160];
  cant_bus *b = CANT_Open("hfnone0", ids, CANT_MAX_FILTERS, err, sizeof err);
  ck_assert_ptr_null(b);   /* no interface of that name */
  ck_assert_msg(strstr(err, "hfnone0") && (strstr(err, "no such interface") || strstr(err, "socket(PF_CAN)")),
                "%s", err);
  ck_assert_ptr_null(CANT_Open("hfnone0", ids, CANT_MAX_FILTERS + 1, err, sizeof err));
  ck_assert_ptr_nonnull(strstr(err, "more than 32 reply ids"));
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

/* A recvmmsg that hands out fake_rx's frames, each with its kernel stamp
 * (SO_TIMESTAMPNS) in its control buffer, as the kernel does. */
static struct {
  uint32_t id;
  int64_t ns;
} fake_rx[16];
static int fake_n;
static int stamped_recvmmsg(int fd, struct mmsghdr *m, unsigned n, int flags, struct timespec *t)
{
  (void)fd;
  (void)flags;
  (void)t;
  unsigned k = 0;
  for (; k < n && (int)k < fake_n; k++) {
    struct can_frame *c = m[k].msg_hdr.msg_iov[0].iov_base;
    memset(c, 0, sizeof *c);
    c->can_id = fake_rx[k].id;
    c->len = 1;
    c->data[0] = (uint8_t)k;
    m[k].msg_len = sizeof *c;
    struct msghdr *h = &m[k].msg_hdr;
    struct cmsghdr *cm = CMSG_FIRSTHDR(h);
    ck_assert_ptr_nonnull(cm);
    cm->cmsg_level = SOL_SOCKET;
    cm->cmsg_type = SO_TIMESTAMPNS;
    cm->cmsg_len = CMSG_LEN(sizeof(struct timespec));
    const struct timespec ts = {(time_t)(fake_rx[k].ns / 1000000000), (long)(fake_rx[k].ns % 1000000000)};
    memcpy(CMSG_DATA(cm), &ts, sizeof ts);
    h->msg_controllen = CMSG_SPACE(sizeof ts);
  }
  fake_n = 0;
  if (k == 0) {
    errno = EAGAIN;
    return -1;
  }
  return (int)k;
}

/* Receives frames (id, stamp in ms after a base time), in that order;
 * returns how many were delivered, each one's index in idx and its mark
 * in late (with meta). */
typedef struct {
  uint32_t id;
  double ms;
} stamped_frame;
static int receive_stamped(const stamped_frame *in, int n, int *idx, int *late)
{
  const int64_t base = 1800000000LL * 1000000000LL;
  for (int i = 0; i < n; i++) {
    fake_rx[i].id = in[i].id;
    fake_rx[i].ns = base + (int64_t)(in[i].ms * 1e6);
  }
  fake_n = n;
  hf_can_frame got[16];
  cant_rx_meta meta[16];
  const int k = CANT_Receive(bus, got, meta, 16);
  for (int i = 0; i < k; i++) {
    idx[i] = got[i].data[0];
    if (late)
      late[i] = meta[i].late;
    /* each frame carries the kernel's stamp, to the nanosecond */
    const int64_t want = base + (int64_t)(in[idx[i]].ms * 1e6);
    if (meta[i].rx_realtime_ns != want)
      ck_abort_msg("frame %d: stamped %lld ns, the kernel said %lld", idx[i], (long long)meta[i].rx_realtime_ns,
                   (long long)want);
  }
  return k;
}

/* CANT_SetInOrder: a frame stamped before one of the same id already
 * delivered came late (vcan's per-CPU backlog under a real-time thread)
 * and is dropped, counted; in the same batch or a later one. Another id's
 * newer frame never makes one late (a one-off answer is kept). One stamped
 * a window or more back (the clock set back) is taken and the order
 * restarts from it. Off: all go. keep_late: delivered, marked. */
START_TEST(in_order_drops_a_frame_heard_after_a_newer_one)
{
  const cant_io stamped = {NULL, stamped_recvmmsg};
  CANT_SetIo(bus, &stamped);
  int idx[16], late[16];
  const uint32_t A = 0x181, B = 0x581;
  const stamped_frame first[] = {{A, 10}, {A, 30}, {A, 20}, {B, 5}};
  ck_assert_int_eq(receive_stamped(first, 4, idx, NULL), 4);   /* off: as it comes */
  ck_assert_uint_eq(CANT_Stats(bus)->rx_late, 0);
  CANT_SetInOrder(bus, 1000000000LL, 0);
  ck_assert_int_eq(receive_stamped(first, 4, idx, NULL), 3);
  ck_assert_int_eq(idx[0], 0);
  ck_assert_int_eq(idx[1], 1);   /* A at 20 ms came after A at 30 ms */
  ck_assert_int_eq(idx[2], 3);   /* B at 5 ms: no newer B */
  ck_assert_uint_eq(CANT_Stats(bus)->rx_late, 1);
  const stamped_frame later[] = {{A, 25}, {A, 30}, {A, 40}, {B, 4}};   /* across batches; equal is not late */
  ck_assert_int_eq(receive_stamped(later, 4, idx, NULL), 2);
  ck_assert_int_eq(idx[0], 1);
  ck_assert_int_eq(idx[1], 2);
  ck_assert_uint_eq(CANT_Stats(bus)->rx_late, 3);
  const stamped_frame set_back[] = {{A, 40 - 5000}, {A, 41 - 5000}, {A, 39 - 5000}, {A, 42 - 5000}};
  ck_assert_int_eq(receive_stamped(set_back, 4, idx, NULL), 3);   /* the clock 5 s back */
  ck_assert_int_eq(idx[2], 3);
  ck_assert_uint_eq(CANT_Stats(bus)->rx_late, 4);
  ck_assert_uint_eq(CANT_Stats(bus)->rx_frames, 4 + 3 + 2 + 3);
  CANT_SetInOrder(bus, 1000000000LL, 1);
  ck_assert_int_eq(receive_stamped(first, 4, idx, late), 4);
  ck_assert_int_eq(late[0] + late[1] + late[3], 0);
  ck_assert_int_eq(late[2], 1);
  ck_assert_uint_eq(CANT_Stats(bus)->rx_late, 5);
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

/* --- one sendmmsg for every bus (CANT_SendAll) ----------------------------
 * Three buses whose frames go out of one unconnected datagram socket, each
 * to its bus's far end (an abstract AF_UNIX address), as the sender does on
 * CAN with each interface's own address. */

#define NB 3
static int far[NB], rx_pair[NB][2], send_fd;
static cant_bus *buses[NB];
static struct sockaddr_un far_addr[NB];
static socklen_t far_len[NB];

static void all_setup(void)
{
  char err[128];
  for (int b = 0; b < NB; b++) {
    far[b] = socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    ck_assert_int_ge(far[b], 0);
    memset(&far_addr[b], 0, sizeof far_addr[b]);
    far_addr[b].sun_family = AF_UNIX;
    const int n = snprintf(far_addr[b].sun_path + 1, sizeof far_addr[b].sun_path - 1,
                           "hexforce-test-%d-%d", (int)getpid(), b);
    far_len[b] = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + (size_t)n);
    ck_assert_int_eq(bind(far[b], (struct sockaddr *)&far_addr[b], far_len[b]), 0);
    ck_assert_int_eq(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, rx_pair[b]), 0);
    char name[16];
    snprintf(name, sizeof name, "bus%d", b);
    buses[b] = CANT_OpenFd(rx_pair[b][0], name, NULL, err, sizeof err);
    ck_assert_msg(buses[b] != NULL, "%s", err);
    ck_assert_int_eq(CANT_SetDestination(buses[b], &far_addr[b], far_len[b]), 0);
  }
  send_fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  ck_assert_int_ge(send_fd, 0);
}

static void all_teardown(void)
{
  for (int b = 0; b < NB; b++) {
    CANT_Close(buses[b]);
    close(rx_pair[b][1]);
    close(far[b]);
  }
}

/* The kernel's sendmmsg, one message at a time, counting calls; a message
 * whose frame id is refuse_id is refused with refuse_errno (-1 if it is the
 * first of the call, else the count sent before it, as the kernel does). */
static int calls, refuse_errno;
static uint32_t refuse_id[4];
static int refusing(const struct mmsghdr *m)
{
  const struct can_frame *c = m->msg_hdr.msg_iov[0].iov_base;
  for (int i = 0; i < 4; i++)
    if (refuse_id[i] && c->can_id == refuse_id[i])
      return 1;
  return 0;
}

static int counting_sendmmsg(int fd, struct mmsghdr *m, unsigned n, int flags)
{
  calls++;
  unsigned k = 0;
  for (; k < n; k++) {
    if (refusing(&m[k]))
      break;
    if (sendmmsg(fd, &m[k], 1, flags) != 1)
      break;
  }
  if (k == 0 && n > 0) {
    errno = refusing(&m[0]) ? refuse_errno : errno;
    return -1;
  }
  return (int)k;
}

static hf_can_frame bus_frames[NB][4];
static int bus_n[NB];

static int send_all(cant_sender *s)
{
  const hf_can_frame *f[NB];
  for (int b = 0; b < NB; b++)
    f[b] = bus_frames[b];
  return CANT_SendAll(s, buses, f, bus_n, NB);
}

/* Frame ids read from far end b, into ids[]; returns how many. */
static int far_read(int b, uint32_t *ids, int max)
{
  int n = 0;
  struct can_frame c;
  while (n < max && read(far[b], &c, sizeof c) == (ssize_t)sizeof c)
    ids[n++] = c.can_id;
  return n;
}

START_TEST(send_all_in_one_call_each_frame_to_its_bus)
{
  char err[128];
  const cant_io io = {counting_sendmmsg, NULL};
  cant_sender *s = CANT_SenderOpenFd(send_fd, 16, &io, err, sizeof err);
  ck_assert_msg(s != NULL, "%s", err);
  for (int b = 0; b < NB; b++) {
    bus_n[b] = 3;
    for (int k = 0; k < 3; k++)
      bus_frames[b][k] = frame((uint32_t)(0x10 * (b + 1) + k), 8, (uint8_t)b);
  }
  calls = 0;
  memset(refuse_id, 0, sizeof refuse_id);
  ck_assert_int_eq(send_all(s), 9);
  ck_assert_int_eq(calls, 1);   /* the point: one system call for every bus */
  for (int b = 0; b < NB; b++) {
    uint32_t ids[8];
    ck_assert_int_eq(far_read(b, ids, 8), 3);
    for (int k = 0; k < 3; k++)
      ck_assert_uint_eq(ids[k], (unsigned)(0x10 * (b + 1) + k));
    ck_assert_uint_eq(CANT_Stats(buses[b])->tx_frames, 3);
  }
  /* a bus with nothing to send: the others still go, in one call */
  bus_n[1] = 0;
  calls = 0;
  ck_assert_int_eq(send_all(s), 6);
  ck_assert_int_eq(calls, 1);
  uint32_t ids[8];
  ck_assert_int_eq(far_read(1, ids, 8), 0);
  CANT_SenderClose(s);
}
END_TEST

START_TEST(send_all_a_refused_frame_drops_only_its_own_bus)
{
  char err[128];
  const cant_io io = {counting_sendmmsg, NULL};
  cant_sender *s = CANT_SenderOpenFd(send_fd, 16, &io, err, sizeof err);
  ck_assert_msg(s != NULL, "%s", err);
  for (int b = 0; b < NB; b++) {
    bus_n[b] = 3;
    for (int k = 0; k < 3; k++)
      bus_frames[b][k] = frame((uint32_t)(0x10 * (b + 1) + k), 8, 0);
  }
  /* bus 1's second frame meets a full queue: its third is stale and must
   * not go; buses 0 and 2 lose nothing */
  memset(refuse_id, 0, sizeof refuse_id);
  refuse_id[0] = 0x21;
  refuse_errno = ENOBUFS;
  calls = 0;
  ck_assert_int_eq(send_all(s), 7);
  ck_assert_int_eq(calls, 3);   /* up to it, it, after it */
  uint32_t ids[8];
  ck_assert_int_eq(far_read(0, ids, 8), 3);
  ck_assert_int_eq(far_read(1, ids, 8), 1);
  ck_assert_uint_eq(ids[0], 0x20);
  ck_assert_int_eq(far_read(2, ids, 8), 3);
  const cant_stats *s1 = CANT_Stats(buses[1]);
  ck_assert_uint_eq(s1->tx_frames, 1);
  ck_assert_uint_eq(s1->tx_dropped_nobufs, 2);
  ck_assert_int_eq(s1->last_errno, ENOBUFS);
  ck_assert_uint_eq(CANT_Stats(buses[0])->tx_dropped_nobufs, 0);
  ck_assert_uint_eq(CANT_Stats(buses[2])->tx_dropped_nobufs, 0);
  /* bus 2 down (its first frame: ENETDOWN), bus 0 refused at its last: each
   * counted on its own bus; bus 2 is down, bus 0 and 1 are not */
  refuse_id[0] = 0x12;
  refuse_id[1] = 0x30;
  refuse_errno = ENETDOWN;
  ck_assert_int_eq(send_all(s), 5);
  ck_assert_int_eq(far_read(0, ids, 8), 2);
  ck_assert_int_eq(far_read(1, ids, 8), 3);
  ck_assert_int_eq(far_read(2, ids, 8), 0);
  ck_assert_uint_eq(CANT_Stats(buses[2])->tx_dropped_netdown, 3);
  ck_assert_int_eq(CANT_Stats(buses[2])->down, 1);
  ck_assert_uint_eq(CANT_Stats(buses[0])->tx_dropped_netdown, 1);
  ck_assert_int_eq(CANT_Stats(buses[1])->down, 0);
  /* all through again: bus 2 is up once its whole cycle went */
  memset(refuse_id, 0, sizeof refuse_id);
  ck_assert_int_eq(send_all(s), 9);
  ck_assert_int_eq(CANT_Stats(buses[2])->down, 0);
  ck_assert_int_eq(CANT_Stats(buses[0])->down, 0);
  for (int b = 0; b < NB; b++)
    ck_assert_int_eq(far_read(b, ids, 8), 3);
  CANT_SenderClose(s);
}
END_TEST

START_TEST(send_all_refuses_what_cannot_go)
{
  char err[128];
  ck_assert_ptr_null(CANT_SenderOpenFd(-1, 16, NULL, err, sizeof err));
  ck_assert_ptr_nonnull(strstr(err, "bad descriptor"));
  ck_assert_ptr_null(CANT_SenderOpenFd(send_fd, 0, NULL, err, sizeof err));
  ck_assert_int_eq(CANT_SetDestination(buses[0], &far_addr[0], 0), -EINVAL);
  cant_sender *s = CANT_SenderOpenFd(send_fd, 5, NULL, err, sizeof err);
  ck_assert_msg(s != NULL, "%s", err);
  /* bus 0 has no destination (a fresh bus), bus 1 fits, bus 2 does not fit
   * in the sender's 5 slots: each refused whole and counted, on its own */
  CANT_Close(buses[0]);
  int sv[2];
  ck_assert_int_eq(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
  close(rx_pair[0][1]);
  rx_pair[0][1] = sv[1];
  buses[0] = CANT_OpenFd(sv[0], "bus0", NULL, err, sizeof err);
  bus_n[0] = 2;
  bus_n[1] = 3;
  bus_n[2] = 3;
  for (int b = 0; b < NB; b++)
    for (int k = 0; k < 3; k++)
      bus_frames[b][k] = frame((uint32_t)(0x10 * (b + 1) + k), 8, 0);
  ck_assert_int_eq(send_all(s), 3);
  ck_assert_uint_eq(CANT_Stats(buses[0])->tx_errors, 2);
  ck_assert_int_eq(CANT_Stats(buses[0])->last_errno, EDESTADDRREQ);
  ck_assert_uint_eq(CANT_Stats(buses[1])->tx_frames, 3);
  ck_assert_uint_eq(CANT_Stats(buses[2])->tx_errors, 3);
  ck_assert_int_eq(CANT_Stats(buses[2])->last_errno, EMSGSIZE);
  uint32_t ids[8];
  ck_assert_int_eq(far_read(1, ids, 8), 3);
  ck_assert_int_eq(far_read(2, ids, 8), 0);
  CANT_SenderClose(s);
}
END_TEST

/* A wrapped descriptor is no interface: nothing to reopen, nothing to take. */
START_TEST(prepare_and_adopt_leave_a_wrapped_descriptor_alone)
{
  const int fd = CANT_Fd(bus);
  ck_assert_int_eq(CANT_Prepare(bus), 0);
  ck_assert_int_eq(CANT_Adopt(bus), 0);
  ck_assert_int_eq(CANT_Maintain(bus), 0);
  ck_assert_int_eq(CANT_Fd(bus), fd);
  ck_assert_uint_eq(CANT_Stats(bus)->reopens, 0);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("can_transport");
  TCase *tc = tcase_create("socketpair");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_add_test(tc, open_fd_refuses_a_bad_descriptor_or_name);
  tcase_add_test(tc, open_takes_the_most_reply_ids_and_refuses_more);
  tcase_add_test(tc, receive_with_no_room_takes_nothing);
  tcase_add_test(tc, send_batch_reaches_the_peer);
  tcase_add_test(tc, receive_data_and_error_frames);
  tcase_add_test(tc, injected_enobufs_and_enetdown);
  tcase_add_test(tc, prepare_and_adopt_leave_a_wrapped_descriptor_alone);
  tcase_add_test(tc, in_order_drops_a_frame_heard_after_a_newer_one);
  suite_add_tcase(s, tc);
  TCase *all = tcase_create("send_all");
  tcase_add_checked_fixture(all, all_setup, all_teardown);
  tcase_add_test(all, send_all_in_one_call_each_frame_to_its_bus);
  tcase_add_test(all, send_all_a_refused_frame_drops_only_its_own_bus);
  tcase_add_test(all, send_all_refuses_what_cannot_go);
  suite_add_tcase(s, all);
  return TU_Run(s);
}
