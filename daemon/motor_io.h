/*
 * motor_io.h: where a tick's frames go and replies come from: one SocketCAN
 * bus per configured interface (drivers/can_transport), or, with --dry-run,
 * a candump log written to a file descriptor (no CAN at all).
 *
 * MIO_Send and MIO_Receive are the loop's only bus calls: non-blocking,
 * allocation-free. MIO_Maintain (reopening interfaces that came back) is
 * for outside the tick.
 */
#ifndef HEXFORCE_DAEMON_MOTOR_IO_H
#define HEXFORCE_DAEMON_MOTOR_IO_H

#include <stddef.h>

#include "daemon/controller.h"
#include "drivers/can_transport.h"

typedef struct mio mio;

/* Opens every bus of map with filters for its motors' replies. Returns
 * NULL with the reason in err ("can3: no such interface"). */
mio *MIO_OpenCan(const jm_map *map, char *err, size_t err_len);
/* No CAN: frames become candump lines (CLOCK_REALTIME stamps) on fd, which
 * stays the caller's. Returns NULL only when out of memory. */
mio *MIO_OpenDryRun(const jm_map *map, int fd, char *err, size_t err_len);
/* Tests: bus b is the datagram socket fds[b] (a socketpair end), owned from
 * now on; io may be NULL. */
mio *MIO_OpenFds(const jm_map *map, const int *fds, const cant_io *io, char *err, size_t err_len);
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
/* Reopens buses whose interface came back. Returns how many were reopened.
 * Outside the tick. */
int MIO_Maintain(mio *m);
/* Counters of bus b (zeros in a dry run but for tx_frames). */
const cant_stats *MIO_Stats(const mio *m, int bus);
int MIO_IsDryRun(const mio *m);

#endif
