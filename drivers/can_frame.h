/*
 * can_frame.h: a classic CAN frame as the drivers and tools pass it around,
 * independent of <linux/can.h> so that codecs and log I/O build and test
 * anywhere. drivers/can_transport maps it onto struct can_frame.
 */
#ifndef HEXFORCE_DRIVERS_CAN_FRAME_H
#define HEXFORCE_DRIVERS_CAN_FRAME_H

#include <stdint.h>

#define CANF_EFF 0x80000000u   /* 29-bit identifier (as CAN_EFF_FLAG) */
#define CANF_RTR 0x40000000u   /* remote frame (as CAN_RTR_FLAG) */
#define CANF_ERR 0x20000000u   /* error frame (as CAN_ERR_FLAG) */
#define CANF_SFF_MASK 0x000007FFu
#define CANF_EFF_MASK 0x1FFFFFFFu

typedef struct {
  uint32_t id;       /* identifier with the CANF_* flags, as can_id */
  uint8_t len;       /* data length, 0..8 */
  uint8_t data[8];
} hf_can_frame;

#endif
