/*
 * command_auth.h: authenticated operator commands. LCM has no
 * authentication and udpm is multicast, so ENABLE and CLEAR_FAULT carry an
 * HMAC-SHA256 (OpenSSL) over their own LCM encoding (mac zeroed) and a
 * strictly increasing counter; see lcmtypes/command_t.lcm.
 *
 * The key is 32 bytes, written as 64 hex digits in a file that only its
 * owner may read (mode 0600 or 0400): a key others can read is refused.
 */
#ifndef HEXFORCE_DAEMON_COMMAND_AUTH_H
#define HEXFORCE_DAEMON_COMMAND_AUTH_H

#include <stddef.h>
#include <stdint.h>

#include "daemon/core/auth_verdict.h"
#include "daemon/core/command_gate.h"
#include "hexforce_command_t.h"

#define CAU_KEY_BYTES 32

typedef struct {
  uint8_t key[CAU_KEY_BYTES];
} cau_key;



/* Reads the key file. Returns 0, or -1 with the reason in err ("key: mode
 * 0644: readable by others; chmod 600", "key: expected 64 hex digits"). */
int CAU_LoadKey(const char *path, cau_key *key, char *err, size_t err_len);

/* Fills msg->mac for msg (its other fields set). Returns 0 or -1. */
int CAU_Sign(const cau_key *key, hexforce_command_t *msg);


/* CAU_Verify of the command the gate holds, as the gate's verifier takes
 * it (cgt_verify_fn: key is a const cau_key *): the MAC over command_t's
 * encoding of p's fields, the wire's. */
cau_verdict CAU_VerifyPacket(const void *key, const cgt_packet *p, int64_t *last_counter);

#endif
