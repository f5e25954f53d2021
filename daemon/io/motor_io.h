/*
 * motor_io.h: where a tick's frames go and replies come from: one SocketCAN
 * bus per configured interface (drivers/can_transport), or, with --dry-run,
 * a candump log written to a file descriptor (no CAN at all).
 *
 * MIO_Send, MIO_Receive and MIO_Adopt are the loop's only bus calls:
 * non-blocking, allocation-free. On CAN, MIO_Send hands each bus's frames
 * to the kernel in one sendmmsg, or, with one_send, every bus's in one
 * (drivers/can_transport's sender).
 * MIO_Prepare, which reopens interfaces that came back and makes blocking
 * system calls for it, runs on another thread (daemon/io/bus_keeper).
 */
#ifndef HEXFORCE_DAEMON_MOTOR_IO_H
#define HEXFORCE_DAEMON_MOTOR_IO_H

#include <stddef.h>

#include "daemon/core/controller.h"
#include "drivers/can_transport.h"

typedef struct mio mio;

/* Opens every bus of map with filters for its motors' replies; one_send:
 * every bus's frames in one sendmmsg (a sender), else a sendmmsg per bus.
 * Replies are taken in the kernel's stamp order (CANT_SetInOrder, a
 * window of CANT_IN_ORDER_WINDOW_NS): one that comes after a newer one is a
 * stale report, never decoded over the newer.
 * Returns NULL with the reason in err ("can3: no such interface"). */
mio *MIO_OpenCan(const jm_map *map, int one_send, char *err, size_t err_len);
/* No CAN: frames become candump lines (CLOCK_REALTIME stamps) on fd, which
 * stays the caller's. Returns NULL only when out of memory. */
mio *MIO_OpenDryRun(const jm_map *map, int fd, char *err, size_t err_len);
/* Tests: bus b is the datagram socket fds[b] (a socketpair end), owned from
 * now on; io may be NULL. */
mio *MIO_OpenFds(const jm_map *map, const int *fds, const cant_io *io, char *err, size_t err_len);
/* Tests and benchmarks, as CAN does it: bus b receives on fds[b] and its
 * frames go out of send_fd (an unconnected datagram socket), all in one
 * sendmmsg, each to dests[b] (dest_len bytes). Every descriptor is owned
 * from now on, even on failure. */
mio *MIO_OpenShared(const jm_map *map, const int *fds, int send_fd, const void *const *dests,
                    size_t dest_len, const cant_io *io, char *err, size_t err_len);
void MIO_Close(mio *m);
/* Dry run: stamp the candump lines with this time (s since the epoch)
 * instead of the real-time clock; < 0 returns to the clock. For replays of
 * recorded input, whose output must not depend on when they ran. */
void MIO_SetDryRunTime(mio *m, double t);

/* Sends each bus's frames of *out. Returns the number of frames handed to
 * the kernel (or written), the rest counted as dropped. */
int MIO_Send(mio *m, const ctl_output *out);
/* Reads every pending reply of every bus into the controller
 * (CTL_Feedback). Returns the number of frames read. */
int MIO_Receive(mio *m, controller *c, double now);
/* Bus health for CTL_Tick: health[map.nbus]. */
void MIO_Health(const mio *m, ctl_bus_health *health);
/* Not on the loop's thread: for each bus whose interface came back (or was
 * recreated), opens its new socket and parks it (CANT_Prepare). Returns how
 * many were parked. */
int MIO_Prepare(mio *m);
/* The loop's thread: takes the parked sockets and what the last
 * MIO_Prepare found down (CANT_Adopt). Returns how many buses were
 * reopened. */
int MIO_Adopt(mio *m);
/* Counters of bus b (zeros in a dry run but for tx_frames). */
const cant_stats *MIO_Stats(const mio *m, int bus);
int MIO_IsDryRun(const mio *m);

#endif
