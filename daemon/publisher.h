/*
 * publisher.h: hexforced's publisher thread, so that the loop thread makes
 * no LCM or sd_notify system call. The loop encodes each outgoing message
 * (joint command, forces, joint state, status: lcm-gen's encoders write
 * into the slot and allocate nothing) or a notify line into a handoff ring
 * (daemon/handoff.h); the publisher thread sends them in order with
 * lcm_publish (a sendto on udpm, which can block on a full socket buffer)
 * or sd_notify.
 *
 * A full ring drops the message and counts it (PUB_Dropped): a monitor
 * misses one, the loop never waits. The thread looks at the ring once a
 * publishing period (the loop's period times publish_divisor, within 1 and
 * 20 ms): a message waits at most that long, and the thread wakes no more
 * often than the loop publishes (at 2 kHz it cost the TCG test guest a
 * third of its CPU).
 */
#ifndef HEXFORCE_DAEMON_PUBLISHER_H
#define HEXFORCE_DAEMON_PUBLISHER_H

#include <stddef.h>
#include <stdint.h>

#include "daemon/lcm_io.h"

typedef struct pub pub;

/* Starts the thread, publishing on lcm (which outlives it), looking at the
 * ring every period_s (clamped to 1..20 ms). Returns it, or NULL with the
 * reason in err. */
pub *PUB_Start(lio *lcm, double period_s, char *err, size_t err_len);
/* Sends what is queued, then stops the thread and frees it. */
void PUB_Stop(pub *p);

/* The loop thread: queue a message. Each returns 0, or -1 if it was
 * dropped (the ring full, or the message larger than a slot: counted). */
int PUB_JointCommand(pub *p, const hexforce_joint_command_t *msg);
int PUB_Forces(pub *p, const hexforce_force_distribution_t *msg);
int PUB_JointState(pub *p, const hexforce_joint_state_t *msg);
int PUB_Status(pub *p, const hexforce_status_t *msg);
/* sd_notify(state), from the publisher thread. */
int PUB_Notify(pub *p, const char *state);

/* Messages dropped so far; messages sent so far. */
uint64_t PUB_Dropped(const pub *p);
uint64_t PUB_Sent(const pub *p);

#endif
