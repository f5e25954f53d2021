/*
 * cia402_frame.c: the CANopen / CiA 402 frames (see cia402_frame.h).
 */
#include <string.h>

#include "drivers/cia402_frame.h"

uint16_t CIA_GetU16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }

int32_t CIA_GetS32(const uint8_t *p)
{
  return (int32_t)((uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24);
}

static void CIA_PutU16(uint8_t *p, uint16_t v)
{
  p[0] = (uint8_t)(v & 0xFF);
  p[1] = (uint8_t)(v >> 8);
}

static void CIA_PutU32(uint8_t *p, uint32_t v)
{
  for (int i = 0; i < 4; i++)
    p[i] = (uint8_t)(v >> (8 * i));
}

static void frame(uint32_t id, int len, hf_can_frame *f)
{
  memset(f, 0, sizeof *f);
  f->id = id;
  f->len = (uint8_t)len;
}

void CIA_PackNmt(uint8_t command, uint32_t node, hf_can_frame *f)
{
  frame(CIA_COB_NMT, 2, f);
  f->data[0] = command;
  f->data[1] = (uint8_t)node;
}

void CIA_PackSync(hf_can_frame *f)
{
  frame(CIA_COB_SYNC, 0, f);
}

void CIA_PackHeartbeat(uint32_t node, uint8_t state, hf_can_frame *f)
{
  frame(CIA_COB_HEARTBEAT + node, 1, f);
  f->data[0] = state;
}

void CIA_PackRpdo1(uint32_t node, uint16_t controlword, int16_t torque, hf_can_frame *f)
{
  frame(CIA_COB_RPDO1 + node, 4, f);
  CIA_PutU16(&f->data[0], controlword);
  CIA_PutU16(&f->data[2], (uint16_t)torque);
}

int CIA_UnpackRpdo1(const hf_can_frame *f, uint16_t *controlword, int16_t *torque)
{
  if (f->len < 4)
    return -1;
  *controlword = CIA_GetU16(&f->data[0]);
  *torque = (int16_t)CIA_GetU16(&f->data[2]);
  return 0;
}

void CIA_PackTpdo1(uint32_t node, uint16_t statusword, int32_t position, hf_can_frame *f)
{
  frame(CIA_COB_TPDO1 + node, 6, f);
  CIA_PutU16(&f->data[0], statusword);
  CIA_PutU32(&f->data[2], (uint32_t)position);
}

int CIA_UnpackTpdo1(const hf_can_frame *f, uint16_t *statusword, int32_t *position)
{
  if (f->len < 6)
    return -1;
  *statusword = CIA_GetU16(&f->data[0]);
  *position = CIA_GetS32(&f->data[2]);
  return 0;
}

void CIA_PackTpdo2(uint32_t node, int32_t velocity, int16_t torque, hf_can_frame *f)
{
  frame(CIA_COB_TPDO2 + node, 6, f);
  CIA_PutU32(&f->data[0], (uint32_t)velocity);
  CIA_PutU16(&f->data[4], (uint16_t)torque);
}

int CIA_UnpackTpdo2(const hf_can_frame *f, int32_t *velocity, int16_t *torque)
{
  if (f->len < 6)
    return -1;
  *velocity = CIA_GetS32(&f->data[0]);
  *torque = (int16_t)CIA_GetU16(&f->data[4]);
  return 0;
}

void CIA_PackSdoAnswer(uint32_t node, const hf_can_frame *request, uint8_t answer,
                       uint32_t abort_code, hf_can_frame *f)
{
  frame(CIA_COB_SDO_TX + node, 8, f);
  f->data[0] = answer;
  memcpy(&f->data[1], &request->data[1], 3);
  if (answer == CIA_SDO_ABORT)
    CIA_PutU32(&f->data[4], abort_code);
}
