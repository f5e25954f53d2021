/*
 * answer_listener.h: hexforce-replay's listener for the daemon's answers
 * (sim_replay/replay/answer_file.h), on a thread and an LCM socket of its own.
 *
 * The play loop emulates 18 drives and records six buses; in a slow guest it
 * falls behind by tens of milliseconds, long enough for a UDP socket's
 * buffer to drop the daemon's messages it shares with everything else. The
 * listener does nothing but take HEXFORCE_JOINT_COMMAND and HEXFORCE_FORCES
 * off its own socket into memory allocated up front; the answers are
 * written (each seq turned into its crawl state) once it has stopped.
 */
#ifndef HEXFORCE_SIM_REPLAY_ANSWER_LISTENER_H
#define HEXFORCE_SIM_REPLAY_ANSWER_LISTENER_H

#include <stdio.h>

#include "sim_replay/replay/answer_file.h"

typedef struct answer_listener answer_listener;

/* Opens an LCM instance on `url` and starts listening, with room for
 * `capacity` ticks. Returns the listener, or NULL with the reason in err. */
answer_listener *AL_Start(const char *url, long capacity, char *err, size_t err_len);

/* Stops the thread and writes every answer heard to `out`, seqs turned
 * into states by `seqs`. Returns the answers written, or -1 if a write
 * failed. *dropped: ticks heard when the memory was full, or whose two
 * messages did not meet. */
long AL_StopAndWrite(answer_listener *al, const ra_seq_map *seqs, FILE *out, long *dropped);

/* Frees it (stopping it first if need be). */
void AL_Free(answer_listener *al);

#endif
