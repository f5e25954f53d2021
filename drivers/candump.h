/*
 * candump.h: the can-utils candump log format, read and written:
 *
 *   (1700000000.123456) vcan0 001#7FFF7FF0000007FF
 *
 * Timestamps with 6 or 9 decimals; 3 hex digits for an 11-bit id, 8 for a
 * 29-bit one; "R" for a remote frame (with an optional length digit); an
 * optional trailing " T" or " R" (sent / received, as candump -x and
 * cansend logs have) is accepted and reported. CAN FD ("##") is refused.
 * Pure parsing and formatting: no I/O.
 */
#ifndef HEXFORCE_DRIVERS_CANDUMP_H
#define HEXFORCE_DRIVERS_CANDUMP_H

#include <stddef.h>
#include <stdint.h>

#include "drivers/can_frame.h"

#define CDL_IFNAME_MAX 16   /* as IFNAMSIZ */

typedef struct {
  int64_t sec;
  int32_t nsec;                 /* 0..999999999 */
  char ifname[CDL_IFNAME_MAX];
  hf_can_frame frame;
  char direction;               /* 'T', 'R', or 0 if the line had none */
} cdl_record;

/* Parses one line (a trailing newline is allowed). Returns 0, or -1 with the
 * reason in err (naming the field at fault). */
int CDL_Parse(const char *line, cdl_record *rec, char *err, size_t err_len);

/* Formats rec as a line without newline, 6 decimals (decimals = 6) or 9.
 * Returns the length, or -1 if buf is too small or rec is malformed. */
int CDL_Format(const cdl_record *rec, int decimals, char *buf, size_t len);

#endif
