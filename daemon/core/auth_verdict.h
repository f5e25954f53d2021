/*
 * auth_verdict.h: what checking a signed command can conclude. Pure (the
 * controller's core uses it); the checking itself, with OpenSSL, is
 * daemon/io/command_auth.h's.
 */
#ifndef HEXFORCE_DAEMON_AUTH_VERDICT_H
#define HEXFORCE_DAEMON_AUTH_VERDICT_H

typedef enum {
  CAU_OK = 0,
  CAU_UNSIGNED,     /* mac all zero */
  CAU_BAD_MAC,      /* mac does not match */
  CAU_REPLAYED,     /* counter not above the last accepted */
  CAU_AHEAD,        /* counter too far ahead of the daemon's clock (controller's check) */
  CAU_NOT_PERSISTED,/* accepted, but the state file could not record its counter */
  CAU_ERROR         /* could not compute (encoding or crypto failure) */
} cau_verdict;

/* "ok", "unsigned", "bad_mac", ... */
const char *CAU_VerdictName(cau_verdict v);

#endif
