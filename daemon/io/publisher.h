/*
 * publisher.h: the loop's LCM messages (HEXFORCE_JOINT_COMMAND,
 * HEXFORCE_FORCES, HEXFORCE_JOINT_STATE, HEXFORCE_STATUS) sent from a
 * thread of their own, "hexforced-pub".
 *
 * lcm_publish is a sendto that can block on a full socket buffer, and
 * takes LCM's transmit lock, which the LCM thread holds too. So the loop
 * thread only encodes each message into a slot of a lock-free ring
 * (spsc_ring.h: no lock, no allocation) and, once the tick's messages are
 * queued, posts a semaphore (PUB_Wake), and goes on; the publisher thread
 * wakes at once and publishes what the rings hold, in the order the loop
 * queued it. (At once: the physics lockstep waits for each
 * HEXFORCE_FORCES, and a publisher that polled once a period lengthened
 * every step of it.) The post is a futex wake only while the publisher
 * waits, and never blocks. The thread runs on SCHED_FIFO just below the
 * loop where it may (PUB_SetPriority): on the normal scheduler, a guest
 * whose CPUs the drives' emulator kept busy held its messages back for
 * seconds. When the ring is
 * full (the publisher held up for over a second, below), the message is
 * dropped and counted
 * (PUB_Dropped): the loop never waits for LCM.
 *
 * One producer (the loop thread) and one consumer (the publisher thread).
 */
#ifndef HEXFORCE_DAEMON_PUBLISHER_H
#define HEXFORCE_DAEMON_PUBLISHER_H

#include <stddef.h>

#include "daemon/io/lcm_io.h"

/* Two rings: the three messages of a tick (each under 1.5 KiB: 18 joints,
 * a reason of 160 bytes), 2048 of them, 1.4 s of ticks at 500 Hz (4 MiB);
 * and the status (its strings up to 4 KiB, 8 buses), 32 of them, 3 s at
 * the 10 Hz status rate. The publisher sends a tick's messages before
 * the status queued after them. */
#define PUB_TICK_BYTES 2048
#define PUB_TICK_SLOTS 2048
#define PUB_STATUS_BYTES 8192
#define PUB_STATUS_SLOTS 32

typedef struct pub pub;

/* Starts the publisher thread, publishing on l (which must outlive it).
 * Returns the handle, or NULL with the reason in err. */
pub *PUB_Start(lio *l, char *err, size_t err_len);
/* Publishes what is still queued, stops the thread and frees p (NULL: a
 * no-op). Returns 0, or -1 if the thread did not stop within its time
 * limit (it is left running, p is not freed). */
int PUB_Stop(pub *p);

/* The loop's side: encodes msg into the ring. Each returns 0, or -1 if
 * the message was dropped (ring full, or larger than a slot: counted). */
int PUB_JointCommand(pub *p, const hexforce_joint_command_t *msg);
int PUB_Forces(pub *p, const hexforce_force_distribution_t *msg);
int PUB_JointState(pub *p, const hexforce_joint_state_t *msg);
int PUB_Status(pub *p, const hexforce_status_t *msg);

/* The loop's side, after a tick's messages: wakes the publisher if any
 * was queued since the last call. */
void PUB_Wake(pub *p);

/* Puts the publisher thread on SCHED_FIFO at priority (<= 0: left on
 * the normal scheduler). Returns 0, or the pthread error number. */
int PUB_SetPriority(pub *p, int priority);

/* Messages dropped before the publisher took them (a full ring, or one
 * too large to encode), from any thread. */
unsigned long PUB_Dropped(const pub *p);
/* Messages queued and not yet published (a snapshot). */
unsigned PUB_Queued(const pub *p);
/* Messages the publisher handed to LCM that it failed to send. */
unsigned long PUB_SendErrors(const pub *p);

#endif
