/*
 * lcm_thread.h: hexforced's LCM thread, so that the loop thread only
 * ticks. It waits on LCM (poll, then lcm_handle), copies each body state
 * with its arrival time into a handoff ring, and passes each command
 * through the command gate (decode, MAC, state file: work that allocates,
 * calls OpenSSL or waits on the disk) before handing what the gate lets
 * through to the loop (an ESTOP is recorded right after it is handed
 * over: it never waits on the disk). The loop takes both without a lock or a system call
 * (LTH_Take), at the start of each tick.
 *
 * A body state that finds its ring full is dropped and counted (the loop
 * keeps only the newest anyway, and a full ring means the loop has not
 * ticked for 16 of them); a command is never dropped: the thread waits
 * for room.
 */
#ifndef HEXFORCE_DAEMON_LCM_THREAD_H
#define HEXFORCE_DAEMON_LCM_THREAD_H

#include <stddef.h>
#include <stdint.h>

#include "daemon/command_gate.h"
#include "daemon/controller.h"
#include "daemon/lcm_io.h"

typedef struct lth lth;

/* Opens LCM at url and starts the thread, which hands commands through
 * gate. Returns it, or NULL with the reason in err. */
lth *LTH_Start(const char *url, cgt_gate *gate, char *err, size_t err_len);
/* Stops the thread (within its 50 ms poll), closes LCM, frees it. A
 * thread that does not stop within 2 s (stuck in a state file write) is
 * logged and left; t is then not freed. */
void LTH_Stop(lth *t);

/* The loop thread: every body state and command waiting, into c (body
 * states stamped with their arrival). Returns how many were taken. */
int LTH_Take(lth *t, controller *c);

/* For publishing from the loop thread. */
lio *LTH_Lio(lth *t);
/* 1 once LCM has reported an error (the watchdog then goes unpetted). */
int LTH_Failed(lth *t);
/* Body states dropped because the loop had not taken the ones before. */
uint64_t LTH_Dropped(lth *t);

#endif
