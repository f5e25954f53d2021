/*
 * bus_budget.h: worst-case CAN bus load from the loop rate, the joint map
 * and each protocol's frames per cycle (docs/design.md section 5).
 *
 * A classic frame with an 11-bit id and n data bytes takes at most
 * 55 + 10 n bits with worst-case bit stuffing (47 + 8 n bits, interframe
 * space included, and a stuff bit per 4 of the 34 + 8 n from the start of
 * frame to the CRC); one with a 29-bit id 80 + 10 n (67 + 8 n, and a stuff
 * bit per 4 of 54 + 8 n). Per motor per cycle:
 *   MIT       command (8 B) + reply (6 or 8 B): 250 or 270 bits;
 *   CiA 402   RPDO1 (4 B) + TPDO1 (6 B) + TPDO2 (6 B), plus one SYNC (0 B)
 *             per bus per cycle and a heartbeat (1 B) per node at its rate;
 *   RobStride command (8 B) + feedback (8 B), 29-bit ids: 320 bits.
 * Pure arithmetic and text: no I/O.
 */
#ifndef HEXFORCE_DRIVERS_BUS_BUDGET_H
#define HEXFORCE_DRIVERS_BUS_BUDGET_H

#include <stddef.h>

#define BB_MAX_BUSES 16
#define BB_WARN_LOAD 0.80    /* warn above */
#define BB_MAX_LOAD 1.00     /* refuse above */

typedef enum { BB_MIT = 0, BB_CIA402 = 1, BB_ROBSTRIDE = 2, BB_DAMIAO = 3 } bb_protocol;

typedef struct {
  int bus;                   /* index into the bus array */
  bb_protocol protocol;
  int reply_bytes;           /* MIT: 6 or 8 */
} bb_motor;

typedef struct {
  const char *name;          /* interface name, for the table */
  double bitrate;            /* bit/s */
  /* filled by BB_Compute: */
  int motors;
  double bits_per_cycle;     /* frames of one control cycle */
  double bits_per_second;    /* including heartbeats */
  double load;               /* bits_per_second / bitrate */
} bb_bus;

/* Bits of one classic frame with an 11-bit id and `data_bytes` bytes. */
int BB_FrameBits(int data_bytes);

/* Bits of one classic frame with a 29-bit id and `data_bytes` bytes. */
int BB_ExtendedFrameBits(int data_bytes);

/* Fills the load of each of the nbus buses. Returns the number of buses
 * over BB_MAX_LOAD (0: the configuration fits), or -1 on bad arguments
 * (unknown bus index or protocol, rate or bitrate not > 0). */
int BB_Compute(const bb_motor *motors, int nmotors, double rate_hz, double heartbeat_hz,
               bb_bus *buses, int nbus);

/* The table as text ("bus  motors  bits/cycle  load  verdict" per line).
 * Returns the length snprintf would have written. */
int BB_FormatTable(const bb_bus *buses, int nbus, double rate_hz, char *buf, size_t len);

#endif
