/*
 * input_threads.h: hexforced's LCM and command gate threads, so that the loop
 * thread only ticks. The LCM thread waits on LCM (poll, then lcm_handle),
 * copies each body state with its arrival time into a handoff ring for
 * the loop, and each command packet into a ring for the gate thread. The
 * gate thread passes each command through the command gate (decode, MAC,
 * state file: work that allocates, calls OpenSSL or waits on the disk)
 * before handing what the gate lets through to the loop (an ESTOP is
 * recorded right after it is handed over: it never waits on its own
 * record). So a disk that is slow to take a CLEAR_FAULT's record holds
 * back the commands behind it, never the body states (on a loaded machine
 * an fsync took over 5 s, and the robot went SAFE on stale input while it
 * waited). The loop takes both without a lock or a system call (ITH_Take),
 * at the start of each tick.
 *
 * A body state that finds its ring full is dropped and counted (the loop
 * keeps only the newest anyway, and a full ring means the loop has not
 * ticked for 16 of them); so is a command packet that finds 16 still
 * waiting for the gate (logged: the disk is hung, and the LCM thread must
 * not wait on it). The gate thread never drops a command it let through:
 * it waits for room.
 */
#ifndef HEXFORCE_DAEMON_LCM_THREAD_H
#define HEXFORCE_DAEMON_LCM_THREAD_H

#include <stddef.h>
#include <stdint.h>

#include "daemon/core/command_gate.h"
#include "daemon/core/controller.h"
#include "daemon/io/lcm_io.h"

typedef struct ith ith;

/* Opens LCM at url and starts the thread, which hands commands through
 * gate. Returns it, or NULL with the reason in err. */
ith *ITH_Start(const char *url, cgt_gate *gate, char *err, size_t err_len);
/* Stops both threads (within their 50 ms waits), closes LCM, frees t.
 * Returns 0, or -1 if a thread did not stop within 2 s (the gate thread
 * stuck in a state file write): logged, and t and the gate are left to it
 * (the caller must not free the gate). NULL is allowed (returns 0). */
int ITH_Stop(ith *t);

/* The loop thread: every body state and command waiting, into c (body
 * states stamped with their arrival). Returns how many were taken. */
int ITH_Take(ith *t, controller *c);

/* For publishing from the loop thread. */
lio *ITH_Lio(ith *t);
/* 1 once LCM has reported an error (the watchdog then goes unpetted). */
int ITH_Failed(ith *t);
/* Body states dropped because the loop had not taken the ones before. */
uint64_t ITH_Dropped(ith *t);

#endif
