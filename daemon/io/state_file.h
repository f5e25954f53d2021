/*
 * state_file.h: what must outlive a restart of hexforced (docs/design.md
 * section 5): the e-stop latch, the last accepted command counter and the
 * torque scale an operator set.
 *
 * The file is lines of text ("estop 1", "counter 1765800000000000",
 * "torque_scale 0.3"; a file without the last, from before it, means 1),
 * replaced atomically: written to FILE.tmp, fsync'd, renamed over FILE,
 * and the directory fsync'd, so that after a crash at any point the file
 * holds either the old state or the new one. Under systemd it lives in the
 * unit's StateDirectory (/var/lib/hexforce/state).
 *
 * Every function returns 0, or -1 with the reason in err ("FILE: ...").
 */
#ifndef HEXFORCE_DAEMON_STATE_FILE_H
#define HEXFORCE_DAEMON_STATE_FILE_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
  int estop;              /* an e-stop is latched: start in ESTOP */
  int64_t counter;        /* the last accepted command counter (us of wall clock), 0 none */
  double torque_scale;    /* 0 < s <= 1: every joint's torque limit x s (1: full) */
} stf_state;

/* Reads `path` into *st. A file that does not exist yet is the empty state
 * (no e-stop, counter 0, torque scale 1) and returns 0; a file that exists but does not
 * parse is an error (the caller must not guess: it starts latched). */
int STF_Load(const char *path, stf_state *st, char *err, size_t err_len);

/* Replaces `path` with *st atomically and durably (see above). */
int STF_Save(const char *path, const stf_state *st, char *err, size_t err_len);

/* Can `path` be saved? Its directory must exist, be a directory and take
 * a file: one is written beside it (PATH.check), fsync'd and removed, as a
 * save would. Checked at start, so that a directory that is missing or
 * read-only is found before the first e-stop, not by it. The error names
 * the path and what is wrong ("PATH: directory DIR does not exist"). */
int STF_Check(const char *path, char *err, size_t err_len);

#endif
