/*
 * lcm_io.h: hexforced's LCM side: HEXFORCE_BODY_STATE and HEXFORCE_COMMAND
 * in (raw packets handed to the caller's handlers: daemon/io/input_threads.h
 * passes them on to the loop), HEXFORCE_JOINT_COMMAND, HEXFORCE_FORCES,
 * HEXFORCE_JOINT_STATE and HEXFORCE_STATUS out (encoded into a buffer
 * allocated once). LCM is thread-safe (lcm.h): one thread drains, another
 * may publish.
 *
 * LIO_Drain never blocks: it handles only what is already pending, up to a
 * bound, so a flood cannot hold the loop (the rest waits for the next gap).
 */
#ifndef HEXFORCE_DAEMON_LCM_IO_H
#define HEXFORCE_DAEMON_LCM_IO_H

#include <stddef.h>

#include "daemon/core/controller.h"
#include "hexforce_force_distribution_t.h"
#include "hexforce_joint_command_t.h"
#include "hexforce_joint_state_t.h"
#include "hexforce_status_t.h"

#define LIO_CH_BODY_STATE "HEXFORCE_BODY_STATE"
#define LIO_CH_COMMAND "HEXFORCE_COMMAND"
#define LIO_CH_JOINT_COMMAND "HEXFORCE_JOINT_COMMAND"
#define LIO_CH_FORCES "HEXFORCE_FORCES"
#define LIO_CH_JOINT_STATE "HEXFORCE_JOINT_STATE"
#define LIO_CH_STATUS "HEXFORCE_STATUS"

typedef struct lio lio;

/* What a received packet is handed to (user: LIO_Open's). */
typedef struct {
  void (*body_state)(void *user, const void *data, int len);
  void (*command)(void *user, const void *data, int len);
} lio_handlers;

/* Opens LCM at url ("udpm://...", "memq://"), received packets to
 * handlers (NULL: a publisher, subscribed to nothing). Returns NULL with
 * the reason in err. */
lio *LIO_Open(const char *url, const lio_handlers *handlers, void *user, char *err, size_t err_len);
void LIO_Close(lio *l);

/* Handles up to max pending packets, without waiting. Returns the number
 * handled, or -1 if LCM reported an error. */
int LIO_Drain(lio *l, int max);

/* Publish; each returns 0, or -1 if encoding or sending failed (counted). */
int LIO_PublishJointCommand(lio *l, const hexforce_joint_command_t *msg);
int LIO_PublishForces(lio *l, const hexforce_force_distribution_t *msg);

/* Publishes raw bytes on `channel` (tests, tools). Returns 0 or -1. */
int LIO_PublishRaw(lio *l, const char *channel, const void *data, int len);

/* The LCM file descriptor (for poll), or -1. */
int LIO_Fd(const lio *l);

#endif
