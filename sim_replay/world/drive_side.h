/*
 * drive_side.h: the 18 emulated drives served on their buses, the one loop
 * hexforce-replay and hexforce-sim share (issue 29: the two copies had
 * drifted; the sim's polled in milliseconds and never reopened a bus).
 *
 * One wait (DSD_Wait) polls every bus that is up (a bus that is down is
 * left to the maintenance: its socket may report POLLERR on every poll, and
 * the caller may run SCHED_FIFO) and the caller's own descriptors (LCM,
 * stdin), in nanoseconds (poll's milliseconds would round a wait under
 * 1 ms to none and spin at real-time priority), and serves the buses that
 * have frames: each frame heard is handed to the caller (on_heard: a
 * recording), then, unless it came late (a drive hears its bus in order),
 * to the drives (DEMU_Receive), and the caller is told (on_answered: the
 * sim's lockstep); the drives' answers go out in batches whenever the next
 * frame's might not fit, and each one the kernel took is handed to the
 * caller (on_sent). Every ~100 ms (DSD_Maintain) the buses are maintained
 * (BUS_Maintain: reopened when down) and the drives' heartbeats (10 Hz of
 * wall time, as a drive's) go out the same way.
 */
#ifndef HEXFORCE_SIM_REPLAY_DRIVE_SIDE_H
#define HEXFORCE_SIM_REPLAY_DRIVE_SIDE_H

#include <stdint.h>

#include "sim_replay/world/drive_buses.h"
#include "sim_replay/world/drive_emu.h"

/* What the caller hears of the bus (any may be NULL). */
typedef struct {
  void *ctx;
  /* a frame received on bus b, with its kernel stamp and lateness */
  void (*on_heard)(void *ctx, int b, const hf_can_frame *f, const cant_rx_meta *meta);
  /* the drives have taken a frame of bus b (after DEMU_Receive) */
  void (*on_answered)(void *ctx, int b);
  /* n answers the kernel took on bus b, stamped (CLOCK_REALTIME ns) just
   * before the send: after it, a preempted process would stamp them later
   * than the daemon's frames that already reacted to them */
  void (*on_sent)(void *ctx, int b, const hf_can_frame *f, int n, int64_t realtime_ns);
} dsd_hooks;

typedef struct {
  drive_buses *buses;
  demu *drives;
  int answer;                  /* 0: hear only (a recording without emulation) */
  dsd_hooks hooks;
  double next_maintenance;     /* monotonic s */
  long answers_sent;           /* answers the kernel took, in all */
} drive_side;

/* The drives on the buses (both the caller's, kept open by it). */
void DSD_Init(drive_side *d, drive_buses *buses, demu *drives, int answer, const dsd_hooks *hooks);

/* Waits up to wait_s (< 0: not at all) for a bus or one of the caller's
 * nfd descriptors, serves the buses that are ready, and returns a bit per
 * caller descriptor that is ready (bit i: fds[i]; POLLIN, POLLERR or
 * POLLHUP). */
unsigned DSD_Wait(drive_side *d, const int *fds, int nfd, double wait_s);

/* Every ~100 ms of `now` (monotonic s): the buses maintained, and the
 * drives' heartbeats sent. */
void DSD_Maintain(drive_side *d, double now);

/* What bus b's socket still holds, handed to on_heard only (the play is
 * over: nothing is answered). Returns the frames read. */
int DSD_Drain(drive_side *d, int b);

#endif
