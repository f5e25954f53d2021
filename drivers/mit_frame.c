/*
 * mit_frame.c: the MIT frame layout (see mit_frame.h).
 */
#include <string.h>

#include "drivers/mit_frame.h"

unsigned MITF_FloatToUint(double x, double min, double max, int bits)
{
  const double span = max - min;
  const double top = (double)((1u << bits) - 1u);
  if (!(x >= min)) x = min;   /* NaN too: callers reject it first, this stays defined */
  if (x > max) x = max;
  double u = (x - min) * top / span;
  if (u > top) u = top;   /* rounding at x = max */
  if (u < 0.0) u = 0.0;
  return (unsigned)u;
}

double MITF_UintToFloat(unsigned u, double min, double max, int bits)
{
  return (double)u * (max - min) / (double)((1u << bits) - 1u) + min;
}

static int plain_frame(const hf_can_frame *f)
{
  return !(f->id & (CANF_EFF | CANF_RTR | CANF_ERR));
}

void MITF_PackCommand(uint32_t id, const mitf_command *c, hf_can_frame *f)
{
  memset(f, 0, sizeof *f);
  f->id = id;
  f->len = 8;
  f->data[0] = (uint8_t)(c->p >> 8);
  f->data[1] = (uint8_t)(c->p & 0xFF);
  f->data[2] = (uint8_t)(c->v >> 4);
  f->data[3] = (uint8_t)((c->v & 0xF) << 4 | c->kp >> 8);
  f->data[4] = (uint8_t)(c->kp & 0xFF);
  f->data[5] = (uint8_t)(c->kd >> 4);
  f->data[6] = (uint8_t)((c->kd & 0xF) << 4 | c->t >> 8);
  f->data[7] = (uint8_t)(c->t & 0xFF);
}

int MITF_UnpackCommand(const hf_can_frame *f, mitf_command *c, unsigned *special)
{
  if (!plain_frame(f) || f->len != 8)
    return -1;
  const uint8_t *d = f->data;
  int all_ff = 1;
  for (int i = 0; i < 7; i++)
    all_ff &= d[i] == 0xFF;
  if (all_ff && d[7] >= MITF_ENTER && d[7] <= MITF_SET_ZERO) {
    if (special)
      *special = d[7];
    return 0;
  }
  c->p = (unsigned)d[0] << 8 | d[1];
  c->v = (unsigned)d[2] << 4 | d[3] >> 4;
  c->kp = ((unsigned)d[3] & 0xF) << 8 | d[4];
  c->kd = (unsigned)d[5] << 4 | d[6] >> 4;
  c->t = ((unsigned)d[6] & 0xF) << 8 | d[7];
  return 1;
}

void MITF_PackSpecial(uint32_t id, unsigned code, hf_can_frame *f)
{
  f->id = id;
  f->len = 8;
  memset(f->data, 0xFF, 7);
  f->data[7] = (uint8_t)code;
}

void MITF_PackReply(uint32_t master_id, const mitf_reply *r, hf_can_frame *f)
{
  memset(f, 0, sizeof *f);
  f->id = master_id;
  f->len = (uint8_t)(r->extended ? 8 : 6);
  f->data[0] = r->motor;
  f->data[1] = (uint8_t)(r->p >> 8);
  f->data[2] = (uint8_t)(r->p & 0xFF);
  f->data[3] = (uint8_t)(r->v >> 4);
  f->data[4] = (uint8_t)((r->v & 0xF) << 4 | r->t >> 8);
  f->data[5] = (uint8_t)(r->t & 0xFF);
  if (r->extended) {
    f->data[6] = r->temperature;
    f->data[7] = r->error;
  }
}

int MITF_UnpackReply(const hf_can_frame *f, mitf_reply *r)
{
  if (!plain_frame(f) || (f->len != 6 && f->len != 8))
    return -1;
  const uint8_t *d = f->data;
  memset(r, 0, sizeof *r);
  r->motor = d[0];
  r->p = (unsigned)d[1] << 8 | d[2];
  r->v = (unsigned)d[3] << 4 | d[4] >> 4;
  r->t = ((unsigned)d[4] & 0xF) << 8 | d[5];
  r->extended = f->len == 8;
  if (r->extended) {
    r->temperature = d[6];
    r->error = d[7];
  }
  return 0;
}

void MITF_CommandFromSetpoint(const mit_ranges *r, const motor_setpoint *sp, mitf_command *c)
{
  c->p = MITF_FloatToUint(sp->q, r->p_min, r->p_max, 16);
  c->v = MITF_FloatToUint(sp->qd, r->v_min, r->v_max, 12);
  c->kp = MITF_FloatToUint(sp->kp, r->kp_min, r->kp_max, 12);
  c->kd = MITF_FloatToUint(sp->kd, r->kd_min, r->kd_max, 12);
  c->t = MITF_FloatToUint(sp->tau, r->t_min, r->t_max, 12);
}

void MITF_CommandToSetpoint(const mit_ranges *r, const mitf_command *c, motor_setpoint *sp)
{
  sp->q = MITF_UintToFloat(c->p, r->p_min, r->p_max, 16);
  sp->qd = MITF_UintToFloat(c->v, r->v_min, r->v_max, 12);
  sp->kp = MITF_UintToFloat(c->kp, r->kp_min, r->kp_max, 12);
  sp->kd = MITF_UintToFloat(c->kd, r->kd_min, r->kd_max, 12);
  sp->tau = MITF_UintToFloat(c->t, r->t_min, r->t_max, 12);
}

void MITF_ReplyToFeedback(const mit_ranges *r, const mitf_reply *raw, motor_feedback *fb)
{
  memset(fb, 0, sizeof *fb);
  fb->q = MITF_UintToFloat(raw->p, r->p_min, r->p_max, 16);
  fb->qd = MITF_UintToFloat(raw->v, r->v_min, r->v_max, 12);
  fb->tau = MITF_UintToFloat(raw->t, r->t_min, r->t_max, 12);
  if (raw->extended) {
    fb->has_temperature = 1;
    fb->temperature = (double)raw->temperature;
    fb->has_error = 1;
    fb->error = raw->error;
  }
}

void MITF_ReplyFromFeedback(const mit_ranges *r, uint8_t motor, const motor_feedback *fb,
                            mitf_reply *raw)
{
  memset(raw, 0, sizeof *raw);
  raw->motor = motor;
  raw->p = MITF_FloatToUint(fb->q, r->p_min, r->p_max, 16);
  raw->v = MITF_FloatToUint(fb->qd, r->v_min, r->v_max, 12);
  raw->t = MITF_FloatToUint(fb->tau, r->t_min, r->t_max, 12);
  raw->extended = fb->has_temperature || fb->has_error;
  if (raw->extended) {
    raw->temperature = (uint8_t)(fb->temperature < 0 ? 0 : fb->temperature > 255 ? 255 : fb->temperature);
    raw->error = (uint8_t)fb->error;
  }
}
