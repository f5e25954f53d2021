/*
 * mit_frame.h: the MIT / mini-cheetah frame layout, the one place it is
 * written down (docs/design.md section 5). Everything that packs or unpacks an
 * MIT frame (the driver, the replay's drive emulation and verifier, the
 * benchmarks, the tests) goes through here.
 *
 *   command  id = motor id, 8 bytes, big-endian fields:
 *            p 16 bit | v 12 | Kp 12 | Kd 12 | tau 12
 *   special  id = motor id, FF FF FF FF FF FF FF <code>:
 *            FC enter motor mode, FD exit, FE set the present position zero
 *   reply    id = master id, 6 or 8 bytes: motor id (low byte) | p 16 |
 *            v 12 | tau 12 [| temperature deg C | error code]
 *
 * A field is a raw unsigned value; the SI conversions quantise linearly over
 * the motor model's range (mit_ranges): u = (x - min) (2^bits - 1) / (max -
 * min), x clamped to [min, max]. The manufacturer's sample code scales by
 * 2^bits instead of 2^bits - 1 and ORs Kp bits into d6; this follows the
 * field layout, not that arithmetic. No function allocates or does I/O.
 */
#ifndef HEXFORCE_DRIVERS_MIT_FRAME_H
#define HEXFORCE_DRIVERS_MIT_FRAME_H

#include <stdint.h>

#include "drivers/motor.h"

#define MITF_ENTER 0xFCu      /* special: enter motor mode (also clears a drive error) */
#define MITF_EXIT 0xFDu       /* special: exit motor mode */
#define MITF_SET_ZERO 0xFEu   /* special: the present position becomes zero */

/* A command's raw fields. */
typedef struct {
  unsigned p;    /* 16 bit */
  unsigned v;    /* 12 bit */
  unsigned kp;   /* 12 bit */
  unsigned kd;   /* 12 bit */
  unsigned t;    /* 12 bit */
} mitf_command;

/* A reply's raw fields. */
typedef struct {
  uint8_t motor;         /* the replying motor's id, low byte */
  unsigned p;            /* 16 bit */
  unsigned v;            /* 12 bit */
  unsigned t;            /* 12 bit */
  int extended;          /* the 8-byte firmware: the two bytes below are present */
  uint8_t temperature;   /* deg C */
  uint8_t error;         /* drive error code, 0 none */
} mitf_reply;

/* x quantised to `bits` over [min, max] (clamped; NaN gives min). */
unsigned MITF_FloatToUint(double x, double min, double max, int bits);

/* The value a raw field stands for. */
double MITF_UintToFloat(unsigned u, double min, double max, int bits);

/* Writes the 8-byte command frame to motor `id`. */
void MITF_PackCommand(uint32_t id, const mitf_command *c, hf_can_frame *f);

/* Reads a command frame's fields. Returns 1 for a command, 0 for a special
 * (its code in *special when not NULL), -1 for a frame that is neither
 * (not 8 bytes, or an extended or remote frame). */
int MITF_UnpackCommand(const hf_can_frame *f, mitf_command *c, unsigned *special);

/* Writes the special frame `code` (MITF_ENTER, ...) to motor `id`. */
void MITF_PackSpecial(uint32_t id, unsigned code, hf_can_frame *f);

/* Writes a reply from master id `master_id`: 8 bytes if r->extended, else 6. */
void MITF_PackReply(uint32_t master_id, const mitf_reply *r, hf_can_frame *f);

/* Reads a reply's fields. Returns 0, or -1 if the frame is not 6 or 8
 * bytes (or an extended, remote or error frame). */
int MITF_UnpackReply(const hf_can_frame *f, mitf_reply *r);

/* The SI setpoint <-> raw command over the ranges (the setpoint is
 * clamped to them; callers reject NaN first). */
void MITF_CommandFromSetpoint(const mit_ranges *r, const motor_setpoint *sp, mitf_command *c);
void MITF_CommandToSetpoint(const mit_ranges *r, const mitf_command *c, motor_setpoint *sp);

/* The SI feedback <-> raw reply (fb->has_temperature / has_error follow
 * r->extended). */
void MITF_ReplyToFeedback(const mit_ranges *r, const mitf_reply *raw, motor_feedback *fb);
void MITF_ReplyFromFeedback(const mit_ranges *r, uint8_t motor, const motor_feedback *fb,
                            mitf_reply *raw);

#endif
