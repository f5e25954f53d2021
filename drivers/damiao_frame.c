/*
 * damiao_frame.c: the Damiao DM-J frame layout (see damiao_frame.h).
 */
#include <string.h>

#include "drivers/damiao_frame.h"
#include "drivers/mit_frame.h"

static int plain_frame(const hf_can_frame *f)
{
  return !(f->id & (CANF_EFF | CANF_RTR | CANF_ERR)) && f->len == 8;
}

void DMF_PackSpecial(uint32_t can_id, unsigned code, hf_can_frame *f)
{
  MITF_PackSpecial(can_id, code, f);   /* the same FF x 7, code */
}

unsigned DMF_Special(const hf_can_frame *f)
{
  if (f->len != 8)
    return 0;
  for (int i = 0; i < 7; i++)
    if (f->data[i] != 0xFF)
      return 0;
  return f->data[7] >= DMF_CLEAR_ERROR && f->data[7] <= DMF_SET_ZERO ? f->data[7] : 0u;
}

void DMF_PackRegister(uint32_t id, const dmf_register *r, hf_can_frame *f)
{
  memset(f, 0, sizeof *f);
  f->id = id;
  f->len = 8;
  f->data[0] = (uint8_t)(r->can_id & 0xFFu);
  f->data[1] = (uint8_t)(r->can_id >> 8 & 0x07u);
  f->data[2] = (uint8_t)r->op;
  f->data[3] = (uint8_t)r->rid;
  for (int i = 0; i < 4; i++)
    f->data[4 + i] = (uint8_t)(r->value >> (8 * i));
}

int DMF_UnpackRegister(const hf_can_frame *f, dmf_register *r)
{
  if (!plain_frame(f) || (f->data[2] != DMF_OP_READ && f->data[2] != DMF_OP_WRITE))
    return -1;
  const uint8_t *d = f->data;
  r->can_id = (uint32_t)d[0] | (uint32_t)d[1] << 8;
  r->op = d[2];
  r->rid = d[3];
  r->value = (uint32_t)d[4] | (uint32_t)d[5] << 8 | (uint32_t)d[6] << 16 | (uint32_t)d[7] << 24;
  return 0;
}

uint32_t DMF_FloatBits(float x)
{
  uint32_t u;
  memcpy(&u, &x, sizeof u);
  return u;
}

float DMF_BitsFloat(uint32_t bits)
{
  float x;
  memcpy(&x, &bits, sizeof x);
  return x;
}

void DMF_PackFeedback(uint32_t master_id, const dmf_feedback *raw, hf_can_frame *f)
{
  memset(f, 0, sizeof *f);
  f->id = master_id;
  f->len = 8;
  f->data[0] = (uint8_t)((raw->state & 0xFu) << 4 | (raw->motor & 0xFu));
  f->data[1] = (uint8_t)(raw->p >> 8);
  f->data[2] = (uint8_t)(raw->p & 0xFFu);
  f->data[3] = (uint8_t)(raw->v >> 4);
  f->data[4] = (uint8_t)((raw->v & 0xFu) << 4 | raw->t >> 8);
  f->data[5] = (uint8_t)(raw->t & 0xFFu);
  f->data[6] = raw->mos_temperature;
  f->data[7] = raw->rotor_temperature;
}

int DMF_UnpackFeedback(const hf_can_frame *f, dmf_feedback *raw)
{
  if (!plain_frame(f))
    return -1;
  const uint8_t *d = f->data;
  raw->state = d[0] >> 4;
  raw->motor = d[0] & 0xFu;
  raw->p = (unsigned)d[1] << 8 | d[2];
  raw->v = (unsigned)d[3] << 4 | d[4] >> 4;
  raw->t = ((unsigned)d[4] & 0xFu) << 8 | d[5];
  raw->mos_temperature = d[6];
  raw->rotor_temperature = d[7];
  return 0;
}

void DMF_FeedbackToSi(const mit_ranges *r, const dmf_feedback *raw, motor_feedback *fb)
{
  memset(fb, 0, sizeof *fb);
  fb->q = MITF_UintToFloat(raw->p, r->p_min, r->p_max, 16);
  fb->qd = MITF_UintToFloat(raw->v, r->v_min, r->v_max, 12);
  fb->tau = MITF_UintToFloat(raw->t, r->t_min, r->t_max, 12);
  fb->has_temperature = 1;
  fb->temperature = raw->mos_temperature > raw->rotor_temperature ? raw->mos_temperature
                                                                   : raw->rotor_temperature;
  fb->has_error = 1;
  fb->error = DMF_STATE_IS_FAULT(raw->state) ? raw->state : 0u;
}

void DMF_FeedbackFromSi(const mit_ranges *r, unsigned state, uint32_t can_id, const motor_feedback *fb,
                        dmf_feedback *raw)
{
  memset(raw, 0, sizeof *raw);
  raw->state = state & 0xFu;
  raw->motor = can_id & 0xFu;
  raw->p = MITF_FloatToUint(fb->q, r->p_min, r->p_max, 16);
  raw->v = MITF_FloatToUint(fb->qd, r->v_min, r->v_max, 12);
  raw->t = MITF_FloatToUint(fb->tau, r->t_min, r->t_max, 12);
  const double t = fb->has_temperature ? fb->temperature : 0.0;
  raw->mos_temperature = raw->rotor_temperature = (uint8_t)(t < 0.0 ? 0.0 : t > 255.0 ? 255.0 : t);
}

int DMF_RangeRegisters(const mit_ranges *r, float *pmax, float *vmax, float *tmax)
{
  *pmax = (float)r->p_max;
  *vmax = (float)r->v_max;
  *tmax = (float)r->t_max;
  return r->p_min == -r->p_max && r->v_min == -r->v_max && r->t_min == -r->t_max;
}
