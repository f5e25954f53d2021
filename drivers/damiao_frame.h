/*
 * damiao_frame.h: the Damiao DM-J (DM-J4310-2EC, DM-J4340-2EC, DM-J8009-2EC,
 * ...) frame layout in MIT mode, the one place it is written down.
 * Everything that packs or unpacks a Damiao frame (the driver, the replay's
 * drive emulation, the tests) goes through here.
 *
 * Source: Damiao "DM-J4310-2EC V1.1 减速电机说明书 V1.0" (2023-11-16),
 * sections "MIT 模式", "反馈帧", "控制与保护" (the same sections in the
 * DM-J4340-2EC and DM-J8009-2EC manuals, github.com/dmBots); checked
 * against the vendor's host library (dmBots/motor-control-routine,
 * u2can/damiao.h, stm32 dm_motor_drv.c) and Enactic's OpenArm SocketCAN
 * driver (enactic/openarm_can, damiao_motor/dm_motor_control.cpp).
 * docs/drives/damiao.md has every fact with its source.
 *
 * Classic CAN, 11-bit identifiers, 8 data bytes in every frame. Two ids
 * per drive, both set in the drive: CAN_ID (frames to it) and MST_ID (its
 * answers):
 *
 *   command   id CAN_ID: the MIT command, the layout of mit_frame.h
 *             (p 16 | v 12 | Kp 12 | Kd 12 | tau 12, big-endian)
 *   special   id CAN_ID: FF FF FF FF FF FF FF <code>: FC enable, FD
 *             disable, FE the present position becomes zero, FB clear
 *             the error
 *   register  id 0x7FF: CAN_ID low, CAN_ID high, op, register, value
 *             (u32 or float, little-endian); op 0x33 read, 0x55 write
 *             (RAM), 0xAA save to flash, 0xCC refresh (answer: feedback)
 *   feedback  id MST_ID: state << 4 | CAN_ID & 0xF, p 16, v 12, tau 12,
 *             MOSFET temperature (u8, deg C), rotor temperature (u8)
 *   answer    id MST_ID: a register read's or write's answer, the request's
 *             layout with the register's (new) value
 *
 * Every command and special is answered by one feedback frame. A feedback
 * and a register answer share MST_ID: an answer is told by its bytes (the
 * drive's CAN_ID, then op 0x33 or 0x55) while one is due (the vendor's
 * newer library does the same). No function allocates or does I/O.
 */
#ifndef HEXFORCE_DRIVERS_DAMIAO_FRAME_H
#define HEXFORCE_DRIVERS_DAMIAO_FRAME_H

#include <stdint.h>

#include "drivers/motor.h"

#define DMF_ENABLE 0xFCu        /* special: enable (the MIT mode's "motor mode") */
#define DMF_DISABLE 0xFDu       /* special: disable */
#define DMF_SET_ZERO 0xFEu      /* special: the present position becomes zero */
#define DMF_CLEAR_ERROR 0xFBu   /* special: clear the error state */

#define DMF_REGISTER_ID 0x7FFu  /* register reads and writes, for every drive */
#define DMF_OP_READ 0x33u
#define DMF_OP_WRITE 0x55u

/* The registers hexforce reads or writes (the vendor's RID numbers). */
#define DMF_RID_TIMEOUT 9u      /* u32: the CAN timeout in 50 us counts; 0 off */
#define DMF_RID_CTRL_MODE 10u   /* u32: 1 MIT, 2 position-velocity, 3 velocity, 4 position-force */
#define DMF_RID_PMAX 21u        /* f32: the MIT frames' position range, +-PMAX rad */
#define DMF_RID_VMAX 22u        /* f32: velocity, +-VMAX rad/s */
#define DMF_RID_TMAX 23u        /* f32: torque, +-TMAX N m */
#define DMF_CTRL_MODE_MIT 1u

#define DMF_TIMEOUT_COUNTS_PER_S 20000.0   /* 50 us a count */

/* The feedback's state (the high nibble of d[0]). */
#define DMF_STATE_DISABLED 0x0u
#define DMF_STATE_ENABLED 0x1u
#define DMF_STATE_OVERVOLTAGE 0x8u
#define DMF_STATE_UNDERVOLTAGE 0x9u
#define DMF_STATE_OVERCURRENT 0xAu
#define DMF_STATE_MOS_OVERTEMP 0xBu
#define DMF_STATE_ROTOR_OVERTEMP 0xCu
#define DMF_STATE_COMM_LOST 0xDu   /* its CAN timeout expired */
#define DMF_STATE_OVERLOAD 0xEu
#define DMF_STATE_IS_FAULT(s) ((s) >= 0x8u)

/* A feedback frame's raw fields. */
typedef struct {
  unsigned state;          /* DMF_STATE_* */
  unsigned motor;          /* CAN_ID & 0xF */
  unsigned p;              /* 16 bit */
  unsigned v;              /* 12 bit */
  unsigned t;              /* 12 bit */
  uint8_t mos_temperature; /* deg C */
  uint8_t rotor_temperature;
} dmf_feedback;

/* A register request or answer. */
typedef struct {
  uint32_t can_id;   /* the drive's CAN_ID */
  unsigned op;       /* DMF_OP_* */
  unsigned rid;      /* DMF_RID_* */
  uint32_t value;    /* the u32, or the f32's bits */
} dmf_register;

/* The special frame `code` (DMF_ENABLE, ...) to the drive `can_id`. */
void DMF_PackSpecial(uint32_t can_id, unsigned code, hf_can_frame *f);

/* The special code (DMF_CLEAR_ERROR .. DMF_SET_ZERO) of an 8-byte frame
 * FF x 7, code; 0 for any other frame. */
unsigned DMF_Special(const hf_can_frame *f);

/* A register request (or, from the drive, its answer on `id`). */
void DMF_PackRegister(uint32_t id, const dmf_register *r, hf_can_frame *f);

/* Reads a register frame: 0, or -1 if it is not 8 bytes of an 11-bit data
 * frame or its op is not read or write. */
int DMF_UnpackRegister(const hf_can_frame *f, dmf_register *r);

/* A float register's value as its u32 bits, and back. */
uint32_t DMF_FloatBits(float x);
float DMF_BitsFloat(uint32_t bits);

/* The feedback frame from `master_id`. */
void DMF_PackFeedback(uint32_t master_id, const dmf_feedback *raw, hf_can_frame *f);

/* Reads a feedback frame: 0, or -1 if it is not 8 bytes of an 11-bit
 * data frame. */
int DMF_UnpackFeedback(const hf_can_frame *f, dmf_feedback *raw);

/* The SI feedback <-> the raw one over the ranges; fb->error is the state
 * when it is a fault (DMF_STATE_IS_FAULT), else 0; the temperature is the
 * hotter of the two. */
void DMF_FeedbackToSi(const mit_ranges *r, const dmf_feedback *raw, motor_feedback *fb);
void DMF_FeedbackFromSi(const mit_ranges *r, unsigned state, uint32_t can_id, const motor_feedback *fb,
                        dmf_feedback *raw);

/* The ranges' half-spans a drive's PMAX, VMAX, TMAX registers must hold
 * for frames quantised over `r` (each range symmetric about 0): 1 if r is
 * symmetric, else 0 (a Damiao drive maps -X..X only). */
int DMF_RangeRegisters(const mit_ranges *r, float *pmax, float *vmax, float *tmax);

#endif
