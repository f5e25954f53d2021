/*
 * cia402_frame.h: the CANopen (CiA 301) and CiA 402 facts this project
 * uses on the bus, in one place (docs/design.md section 5): COB-IDs, NMT
 * commands and states, controlwords, the process data objects as
 * drivers/driver_cia402.c maps them, and the SDO answers. The driver, the
 * replay's drive emulation and verifier, and the tests use these; nobody
 * writes 0x180 by hand. All CANopen data is little-endian.
 *
 *   NMT        0x000      [command, node]
 *   SYNC       0x080      []
 *   TPDO1      0x180 + n  0x6041 statusword (u16) + 0x6064 position (s32)
 *   RPDO1      0x200 + n  0x6040 controlword (u16) + 0x6071 target torque (s16, per mille
 *                         of the rated torque 0x6076)
 *   TPDO2      0x280 + n  0x606C velocity (s32) + 0x6077 torque (s16, per mille)
 *   SDO tx     0x580 + n  the drive's answers
 *   SDO rx     0x600 + n  the host's requests
 *   heartbeat  0x700 + n  [NMT state]
 */
#ifndef HEXFORCE_DRIVERS_CIA402_FRAME_H
#define HEXFORCE_DRIVERS_CIA402_FRAME_H

#include <stdint.h>

#include "drivers/can_frame.h"

#define CIA_COB_NMT 0x000u
#define CIA_COB_SYNC 0x080u
#define CIA_COB_TPDO1 0x180u
#define CIA_COB_RPDO1 0x200u
#define CIA_COB_TPDO2 0x280u
#define CIA_COB_SDO_TX 0x580u
#define CIA_COB_SDO_RX 0x600u
#define CIA_COB_HEARTBEAT 0x700u
#define CIA_COB_FUNCTION_MASK 0x780u   /* the function code part of a COB-ID */
#define CIA_NODE_MIN 1u
#define CIA_NODE_MAX 127u

/* NMT commands (byte 0 of an NMT frame) */
#define CIA_NMT_START 0x01u
#define CIA_NMT_STOP 0x02u
#define CIA_NMT_PRE_OPERATIONAL 0x80u
#define CIA_NMT_RESET_NODE 0x81u
#define CIA_NMT_RESET_COMMUNICATION 0x82u

/* NMT states (a heartbeat's byte) */
#define CIA_STATE_BOOT_UP 0x00u
#define CIA_STATE_STOPPED 0x04u
#define CIA_STATE_OPERATIONAL 0x05u
#define CIA_STATE_PRE_OPERATIONAL 0x7Fu

/* controlwords (0x6040) */
#define CIA_CW_DISABLE_VOLTAGE 0x0000u
#define CIA_CW_SHUTDOWN 0x0006u
#define CIA_CW_SWITCH_ON 0x0007u
#define CIA_CW_ENABLE_OPERATION 0x000Fu
#define CIA_CW_FAULT_RESET 0x0080u

/* statuswords (0x6041) of the states a drive passes through */
#define CIA_SW_SWITCH_ON_DISABLED 0x0040u
#define CIA_SW_READY_TO_SWITCH_ON 0x0021u
#define CIA_SW_SWITCHED_ON 0x0023u
#define CIA_SW_OPERATION_ENABLED 0x0027u
#define CIA_SW_FAULT 0x0008u

/* SDO command specifiers (byte 0) */
#define CIA_SDO_DOWNLOAD_1 0x2Fu   /* expedited download, 1 byte */
#define CIA_SDO_DOWNLOAD_2 0x2Bu   /* ... 2 bytes */
#define CIA_SDO_DOWNLOAD_4 0x23u   /* ... 4 bytes */
#define CIA_SDO_DOWNLOAD_OK 0x60u  /* answer: download confirmed */
#define CIA_SDO_ABORT 0x80u        /* answer: refused, abort code in bytes 4..7 */

/* The objects the bring-up writes and the emulation keeps. */
#define CIA_OBJ_MODES_OF_OPERATION 0x6060u
#define CIA_MODE_CYCLIC_SYNC_TORQUE 10

uint16_t CIA_GetU16(const uint8_t *p);
int32_t CIA_GetS32(const uint8_t *p);

/* Frames of node `node` (n); each Pack fills the whole frame. Each Unpack
 * returns 0, or -1 when the frame is too short for its fields (the id is
 * the caller's to match). */
void CIA_PackNmt(uint8_t command, uint32_t node, hf_can_frame *f);
void CIA_PackSync(hf_can_frame *f);
void CIA_PackHeartbeat(uint32_t node, uint8_t state, hf_can_frame *f);
void CIA_PackRpdo1(uint32_t node, uint16_t controlword, int16_t torque, hf_can_frame *f);
int CIA_UnpackRpdo1(const hf_can_frame *f, uint16_t *controlword, int16_t *torque);
void CIA_PackTpdo1(uint32_t node, uint16_t statusword, int32_t position, hf_can_frame *f);
int CIA_UnpackTpdo1(const hf_can_frame *f, uint16_t *statusword, int32_t *position);
void CIA_PackTpdo2(uint32_t node, int32_t velocity, int16_t torque, hf_can_frame *f);
int CIA_UnpackTpdo2(const hf_can_frame *f, int32_t *velocity, int16_t *torque);
/* An SDO answer of node n to the request `request` (index and sub-index
 * copied): CIA_SDO_DOWNLOAD_OK, or CIA_SDO_ABORT with `abort_code`. */
void CIA_PackSdoAnswer(uint32_t node, const hf_can_frame *request, uint8_t answer,
                       uint32_t abort_code, hf_can_frame *f);

#endif
