/*
 * can_transport.h: raw SocketCAN, one non-blocking socket per interface.
 *
 * Each bus reads only the replies of its own motors (CAN_RAW_FILTER) plus
 * controller error frames (CAN_RAW_ERR_FILTER: bus-off, error-passive,
 * restarted, controller overflow), with kernel receive timestamps
 * (SO_TIMESTAMPNS) and the socket's drop counter (SO_RXQ_OVFL). A cycle's
 * frames go out in one sendmmsg. A full transmit queue (ENOBUFS) or a down
 * interface (ENETDOWN) drops the rest of that cycle, counted: a stale
 * setpoint is never queued behind a fresh one. CANT_Maintain reopens a bus
 * whose interface came back (or was recreated).
 *
 * Every syscall is checked; errors come back as negative errno values with
 * the reason in the stats, and nothing here logs or allocates after
 * CANT_Open.
 */
#ifndef HEXFORCE_DRIVERS_CAN_TRANSPORT_H
#define HEXFORCE_DRIVERS_CAN_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>

#include "drivers/can_frame.h"

#define CANT_MAX_BATCH 32      /* frames per CANT_Send / CANT_Receive call */
#define CANT_MAX_FILTERS 32    /* reply ids per bus */

typedef struct {
  uint64_t tx_frames;          /* handed to the kernel */
  uint64_t tx_dropped_nobufs;  /* dropped: transmit queue full (ENOBUFS / EAGAIN) */
  uint64_t tx_dropped_netdown; /* dropped: interface down (ENETDOWN / ENXIO / ENODEV) */
  uint64_t tx_errors;          /* dropped: any other send error */
  uint64_t rx_frames;          /* data frames received */
  uint64_t rx_kernel_drops;    /* SO_RXQ_OVFL: frames the kernel dropped for this socket */
  uint64_t rx_errors;          /* receive errors other than "nothing to read" */
  uint64_t err_frames;         /* error frames received, and by kind: */
  uint64_t err_bus_off, err_passive, err_restarted, err_ctrl_overflow;
  uint64_t reopens;            /* successful CANT_Maintain reopens */
  int last_errno;              /* of the last failed syscall, 0 if none */
  int down;                    /* 1 after ENETDOWN or a failed reopen, until a send or a reopen works */
} cant_stats;

typedef struct {
  int64_t rx_realtime_ns;      /* kernel receive timestamp, CLOCK_REALTIME; 0 if none */
} cant_rx_meta;

/* The two syscalls the data path makes, replaceable for fault injection in
 * tests (defaults: sendmmsg, recvmmsg). They get the socket and return as
 * the real ones do (-1 with errno). */
struct mmsghdr;
struct timespec;
typedef struct {
  int (*sendmmsg)(int fd, struct mmsghdr *msgs, unsigned n, int flags);
  int (*recvmmsg)(int fd, struct mmsghdr *msgs, unsigned n, int flags, struct timespec *timeout);
} cant_io;

typedef struct cant_bus cant_bus;

/* Opens interface `ifname` reading replies from `ids` (11- or 29-bit, with
 * CANF_EFF for the latter; nids <= CANT_MAX_FILTERS; nids = 0: none).
 * Returns NULL with the reason in err ("can0: socket: Address family not
 * supported by protocol", "can0: no such interface", ...). */
cant_bus *CANT_Open(const char *ifname, const uint32_t *ids, int nids, char *err, size_t err_len);

/* Wraps a datagram socket that carries struct can_frame records (a
 * socketpair in tests); `io` may be NULL. The fd is owned from now on.
 * Returns NULL on bad arguments or out of memory. */
cant_bus *CANT_OpenFd(int fd, const char *name, const cant_io *io, char *err, size_t err_len);

/* Replaces the data-path syscalls; NULL (or a NULL member) keeps the
 * default for that call. */
void CANT_SetIo(cant_bus *bus, const cant_io *io);

/* Sends n frames (n <= CANT_MAX_BATCH) in one batch. Returns the number
 * handed to the kernel (n when all went), or a negative errno when the
 * batch stopped early: the frames not sent are dropped and counted. More
 * than CANT_MAX_BATCH frames: nothing is sent, -EMSGSIZE, counted. */
int CANT_Send(cant_bus *bus, const hf_can_frame *frames, int n);

/* Reads up to max (<= CANT_MAX_BATCH) pending frames without blocking.
 * Data frames go to frames[] (meta[] may be NULL); error frames are
 * counted in the stats and not returned. Returns the number of data
 * frames, 0 if nothing was pending, or a negative errno. */
int CANT_Receive(cant_bus *bus, hf_can_frame *frames, cant_rx_meta *meta, int max);

/* Outside the hot path: if the bus saw its interface go down, or the
 * interface was recreated, and it is up now, reopen the socket with the
 * same filters. Returns 1 if reopened, 0 if nothing to do, negative errno
 * if the interface is still unusable. Not for CANT_OpenFd buses (returns 0). */
int CANT_Maintain(cant_bus *bus);

const cant_stats *CANT_Stats(const cant_bus *bus);
const char *CANT_Name(const cant_bus *bus);
int CANT_Fd(const cant_bus *bus);

/* Closes the socket and frees the bus; NULL is allowed. */
void CANT_Close(cant_bus *bus);

#endif
