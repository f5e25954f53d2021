/* can_transport.c: raw SocketCAN buses (see can_transport.h). */
#define _GNU_SOURCE   /* sendmmsg, recvmmsg */
#include "drivers/can_transport.h"

#include <errno.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

struct cant_bus {
  int fd;
  int is_can;                  /* opened by CANT_Open (not a wrapped fd) */
  int ifindex;
  char name[IFNAMSIZ];
  uint32_t ids[CANT_MAX_FILTERS];
  int nids;
  cant_io io;
  cant_stats stats;
  int was_down;                 /* the interface went down since the socket was opened */
  uint32_t last_ovfl;          /* SO_RXQ_OVFL is a running counter */
  int have_ovfl;
  /* preallocated batch buffers */
  struct can_frame tx[CANT_MAX_BATCH], rx[CANT_MAX_BATCH];
  struct iovec tx_iov[CANT_MAX_BATCH], rx_iov[CANT_MAX_BATCH];
  struct mmsghdr tx_msg[CANT_MAX_BATCH], rx_msg[CANT_MAX_BATCH];
  char rx_ctl[CANT_MAX_BATCH][CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t))];
};

static int default_sendmmsg(int fd, struct mmsghdr *m, unsigned n, int flags)
{
  return sendmmsg(fd, m, n, flags);
}

static int default_recvmmsg(int fd, struct mmsghdr *m, unsigned n, int flags, struct timespec *t)
{
  return recvmmsg(fd, m, n, flags, t);
}

static const cant_io default_io = {default_sendmmsg, default_recvmmsg};

static int fail(char *err, size_t len, const char *name, const char *what, int e)
{
  if (len)
    snprintf(err, len, "%s: %s: %s", name, what, strerror(e));
  return -e;
}

/* Socket, options, filters and bind for b->name; returns 0 or -errno. */
static int open_socket(cant_bus *b, char *err, size_t err_len)
{
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0)
    return fail(err, err_len, b->name, "socket(PF_CAN)", errno);
  struct can_filter filters[CANT_MAX_FILTERS];
  for (int i = 0; i < b->nids; i++) {
    const uint32_t id = b->ids[i];
    filters[i].can_id = (id & CANF_EFF) ? (id & CANF_EFF_MASK) | CAN_EFF_FLAG : id & CANF_SFF_MASK;
    filters[i].can_mask = ((id & CANF_EFF) ? CAN_EFF_MASK : CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
  }
  const can_err_mask_t err_mask = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED |
                                  CAN_ERR_TX_TIMEOUT;
  const int one = 1;
  int e = 0;
  const char *what = NULL;
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters,
                 (socklen_t)(sizeof filters[0] * (size_t)b->nids)) < 0)
    what = "setsockopt(CAN_RAW_FILTER)";
  else if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0)
    what = "setsockopt(CAN_RAW_ERR_FILTER)";
  else if (setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0)
    what = "setsockopt(SO_TIMESTAMPNS)";
  else if (setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0)
    what = "setsockopt(SO_RXQ_OVFL)";
  if (what) {
    e = errno;
    close(fd);
    return fail(err, err_len, b->name, what, e);
  }
  const unsigned idx = if_nametoindex(b->name);
  if (idx == 0) {
    e = errno;
    close(fd);
    return fail(err, err_len, b->name, "no such interface", e ? e : ENODEV);
  }
  struct sockaddr_can addr;
  memset(&addr, 0, sizeof addr);
  addr.can_family = AF_CAN;
  addr.can_ifindex = (int)idx;
  if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
    e = errno;
    close(fd);
    return fail(err, err_len, b->name, "bind", e);
  }
  b->fd = fd;
  b->ifindex = (int)idx;
  b->have_ovfl = 0;
  return 0;
}

static cant_bus *alloc_bus(const char *name)
{
  cant_bus *b = calloc(1, sizeof *b);
  if (!b)
    return NULL;
  b->fd = -1;
  snprintf(b->name, sizeof b->name, "%s", name);
  b->io = default_io;
  for (int i = 0; i < CANT_MAX_BATCH; i++) {
    b->tx_iov[i].iov_base = &b->tx[i];
    b->tx_iov[i].iov_len = sizeof b->tx[i];
    b->tx_msg[i].msg_hdr.msg_iov = &b->tx_iov[i];
    b->tx_msg[i].msg_hdr.msg_iovlen = 1;
    b->rx_iov[i].iov_base = &b->rx[i];
    b->rx_iov[i].iov_len = sizeof b->rx[i];
    b->rx_msg[i].msg_hdr.msg_iov = &b->rx_iov[i];
    b->rx_msg[i].msg_hdr.msg_iovlen = 1;
  }
  return b;
}

cant_bus *CANT_Open(const char *ifname, const uint32_t *ids, int nids, char *err, size_t err_len)
{
  if (err_len)
    err[0] = '\0';
  if (!ifname || !*ifname || strlen(ifname) >= IFNAMSIZ || nids < 0 || nids > CANT_MAX_FILTERS ||
      (nids > 0 && !ids)) {
    if (err_len)
      snprintf(err, err_len, "%s: bad interface name or more than %d reply ids",
               ifname ? ifname : "(null)", CANT_MAX_FILTERS);
    return NULL;
  }
  cant_bus *b = alloc_bus(ifname);
  if (!b) {
    if (err_len)
      snprintf(err, err_len, "%s: out of memory", ifname);
    return NULL;
  }
  b->is_can = 1;
  b->nids = nids;
  for (int i = 0; i < nids; i++)
    b->ids[i] = ids[i];
  if (open_socket(b, err, err_len) < 0) {
    free(b);
    return NULL;
  }
  return b;
}

cant_bus *CANT_OpenFd(int fd, const char *name, const cant_io *io, char *err, size_t err_len)
{
  if (fd < 0 || !name) {
    if (err_len)
      snprintf(err, err_len, "CANT_OpenFd: bad descriptor or name");
    return NULL;
  }
  cant_bus *b = alloc_bus(name);
  if (!b) {
    if (err_len)
      snprintf(err, err_len, "%s: out of memory", name);
    return NULL;
  }
  b->fd = fd;
  CANT_SetIo(b, io);
  return b;
}

void CANT_SetIo(cant_bus *b, const cant_io *io)
{
  b->io = default_io;
  if (io && io->sendmmsg)
    b->io.sendmmsg = io->sendmmsg;
  if (io && io->recvmmsg)
    b->io.recvmmsg = io->recvmmsg;
}

static void count_drop(cant_bus *b, int e, int dropped)
{
  b->stats.last_errno = e;
  switch (e) {
  case ENOBUFS:
  case EAGAIN:
    b->stats.tx_dropped_nobufs += (uint64_t)dropped;
    break;
  case ENETDOWN:
  case ENXIO:
  case ENODEV:
    b->stats.tx_dropped_netdown += (uint64_t)dropped;
    b->stats.down = 1;
    b->was_down = 1;
    break;
  default:
    b->stats.tx_errors += (uint64_t)dropped;
    break;
  }
}

int CANT_Send(cant_bus *b, const hf_can_frame *frames, int n)
{
  if (n <= 0)
    return 0;
  if (n > CANT_MAX_BATCH) {   /* a caller bug: refuse the batch whole, counted */
    b->stats.tx_errors += (uint64_t)n;
    b->stats.last_errno = EMSGSIZE;
    return -EMSGSIZE;
  }
  if (b->fd < 0) {
    count_drop(b, ENETDOWN, n);
    return -ENETDOWN;
  }
  for (int i = 0; i < n; i++) {
    const hf_can_frame *f = &frames[i];
    struct can_frame *c = &b->tx[i];
    memset(c, 0, sizeof *c);
    c->can_id = (f->id & CANF_EFF) ? (f->id & CANF_EFF_MASK) | CAN_EFF_FLAG : f->id & CANF_SFF_MASK;
    if (f->id & CANF_RTR)
      c->can_id |= CAN_RTR_FLAG;
    c->len = f->len > 8 ? 8 : f->len;
    memcpy(c->data, f->data, c->len);
  }
  int sent = 0;
  while (sent < n) {
    const int r = b->io.sendmmsg(b->fd, &b->tx_msg[sent], (unsigned)(n - sent), MSG_DONTWAIT);
    if (r < 0) {
      const int e = errno;
      if (e == EINTR)
        continue;
      count_drop(b, e, n - sent);
      b->stats.tx_frames += (uint64_t)sent;
      return -e;
    }
    if (r == 0)
      break;
    sent += r;
  }
  b->stats.tx_frames += (uint64_t)sent;
  if (sent < n) {
    count_drop(b, ENOBUFS, n - sent);
    return -ENOBUFS;
  }
  b->stats.down = 0;
  return n;
}

static void count_error_frame(cant_bus *b, const struct can_frame *c)
{
  b->stats.err_frames++;
  if (c->can_id & CAN_ERR_BUSOFF)
    b->stats.err_bus_off++;
  if (c->can_id & CAN_ERR_RESTARTED)
    b->stats.err_restarted++;
  if (c->can_id & CAN_ERR_CRTL) {
    if (c->data[1] & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE))
      b->stats.err_passive++;
    if (c->data[1] & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW))
      b->stats.err_ctrl_overflow++;
  }
}

int CANT_Receive(cant_bus *b, hf_can_frame *frames, cant_rx_meta *meta, int max)
{
  if (max <= 0 || b->fd < 0)
    return 0;
  if (max > CANT_MAX_BATCH)
    max = CANT_MAX_BATCH;
  for (int i = 0; i < max; i++) {
    b->rx_msg[i].msg_hdr.msg_control = b->rx_ctl[i];
    b->rx_msg[i].msg_hdr.msg_controllen = sizeof b->rx_ctl[i];
    b->rx_msg[i].msg_hdr.msg_flags = 0;
    b->rx_msg[i].msg_len = 0;
  }
  int r;
  do {
    r = b->io.recvmmsg(b->fd, b->rx_msg, (unsigned)max, MSG_DONTWAIT, NULL);
  } while (r < 0 && errno == EINTR);
  if (r < 0) {
    const int e = errno;
    if (e == EAGAIN || e == EWOULDBLOCK)
      return 0;
    b->stats.rx_errors++;
    b->stats.last_errno = e;
    if (e == ENETDOWN || e == ENODEV || e == ENXIO) {
      b->stats.down = 1;
      b->was_down = 1;
    }
    return -e;
  }
  int out = 0;
  for (int i = 0; i < r; i++) {
    const struct can_frame *c = &b->rx[i];
    if (b->rx_msg[i].msg_len != sizeof(struct can_frame)) {   /* CAN FD or garbage */
      b->stats.rx_errors++;
      continue;
    }
    int64_t ts = 0;
    struct msghdr *h = &b->rx_msg[i].msg_hdr;
    for (struct cmsghdr *cm = CMSG_FIRSTHDR(h); cm; cm = CMSG_NXTHDR(h, cm)) {
      if (cm->cmsg_level != SOL_SOCKET)
        continue;
      if (cm->cmsg_type == SO_TIMESTAMPNS) {
        struct timespec t;
        memcpy(&t, CMSG_DATA(cm), sizeof t);
        ts = (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
      } else if (cm->cmsg_type == SO_RXQ_OVFL) {
        uint32_t ovfl;
        memcpy(&ovfl, CMSG_DATA(cm), sizeof ovfl);
        if (b->have_ovfl)
          b->stats.rx_kernel_drops += (uint32_t)(ovfl - b->last_ovfl);
        else
          b->stats.rx_kernel_drops += ovfl;
        b->last_ovfl = ovfl;
        b->have_ovfl = 1;
      }
    }
    if (c->can_id & CAN_ERR_FLAG) {
      count_error_frame(b, c);
      continue;
    }
    hf_can_frame *f = &frames[out];
    f->id = (c->can_id & CAN_EFF_FLAG) ? (c->can_id & CAN_EFF_MASK) | CANF_EFF : c->can_id & CAN_SFF_MASK;
    if (c->can_id & CAN_RTR_FLAG)
      f->id |= CANF_RTR;
    f->len = c->len > 8 ? 8 : c->len;
    memcpy(f->data, c->data, f->len);
    if (meta)
      meta[out].rx_realtime_ns = ts;
    out++;
  }
  b->stats.rx_frames += (uint64_t)out;
  return out;
}

/* Is the interface up? 1 yes, 0 no, negative errno if it does not exist. */
static int interface_up(const char *name, int *ifindex)
{
  const unsigned idx = if_nametoindex(name);
  if (idx == 0)
    return -ENODEV;
  *ifindex = (int)idx;
  const int fd = socket(AF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0)
    return -errno;
  struct ifreq ifr;
  memset(&ifr, 0, sizeof ifr);
  snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", name);
  const int r = ioctl(fd, SIOCGIFFLAGS, &ifr);
  const int e = errno;
  close(fd);
  if (r < 0)
    return -e;
  return (ifr.ifr_flags & IFF_UP) ? 1 : 0;
}

int CANT_Maintain(cant_bus *b)
{
  if (!b->is_can)
    return 0;
  int idx = 0;
  const int up = interface_up(b->name, &idx);
  if (up < 0) {
    b->stats.down = 1;
    b->was_down = 1;
    return up;
  }
  if (!up) {
    b->stats.down = 1;
    b->was_down = 1;
    return -ENETDOWN;
  }
  /* a socket that lived through a down period is replaced even if a send
   * has worked since: its receive side is not to be trusted */
  if (!b->stats.down && !b->was_down && idx == b->ifindex && b->fd >= 0)
    return 0;
  const int old = b->fd;
  char err[128];
  if (open_socket(b, err, sizeof err) < 0) {
    /* the old socket stays (closing it would leave the bus without one),
     * and the bus is down until a reopen works: its status says so */
    b->fd = old;
    b->stats.down = 1;
    b->was_down = 1;
    return -ENETDOWN;
  }
  if (old >= 0)
    close(old);
  b->stats.down = 0;
  b->was_down = 0;
  b->stats.reopens++;
  return 1;
}

const cant_stats *CANT_Stats(const cant_bus *b)
{
  return &b->stats;
}

const char *CANT_Name(const cant_bus *b)
{
  return b->name;
}

int CANT_Fd(const cant_bus *b)
{
  return b->fd;
}

void CANT_Close(cant_bus *b)
{
  if (!b)
    return;
  if (b->fd >= 0)
    close(b->fd);
  free(b);
}
