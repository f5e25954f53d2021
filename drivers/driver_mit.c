/*
 * driver_mit.c: MIT / mini-cheetah mode (CubeMars AK series with the MIT
 * motor controller firmware), design.md section 5.
 *
 * Command (id = motor id, 8 bytes, big-endian): p 16 bit, v 12, Kp 12,
 * Kd 12, tau 12. Reply (id = master id, 6 or 8 bytes): motor id, p 16, v 12,
 * torque 12 [, temperature, error code]. The manufacturer's sample code
 * scales by 2^bits instead of 2^bits - 1 and ORs Kp bits into d6: this
 * code follows the field layout, not that arithmetic.
 */
#include <math.h>
#include <string.h>

#include "drivers/motor.h"

const mit_ranges MOT_AK80_9 = {"AK80-9", -12.5, 12.5, -50.0, 50.0, 0.0, 500.0, 0.0, 5.0, -18.0, 18.0};

unsigned MOT_FloatToUint(double x, double min, double max, int bits)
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

double MOT_UintToFloat(unsigned u, double min, double max, int bits)
{
  return (double)u * (max - min) / (double)((1u << bits) - 1u) + min;
}

static int ranges_ok(const mit_ranges *r)
{
  return r->p_min < r->p_max && r->v_min < r->v_max && r->kp_min < r->kp_max &&
         r->kd_min < r->kd_max && r->t_min < r->t_max && isfinite(r->p_max - r->p_min) &&
         isfinite(r->v_max - r->v_min) && isfinite(r->kp_max - r->kp_min) &&
         isfinite(r->kd_max - r->kd_min) && isfinite(r->t_max - r->t_min);
}

/* FF FF FF FF FF FF FF <last>: enter (FC), exit (FD), set zero (FE). */
static int special(const motor_config *cfg, uint8_t last, hf_can_frame *out, int max)
{
  if (max < 1)
    return MOT_E_SPACE;
  if (cfg->node_id > CANF_SFF_MASK)
    return MOT_E_CONFIG;
  out->id = cfg->node_id;
  out->len = 8;
  memset(out->data, 0xFF, 7);
  out->data[7] = last;
  return 1;
}

static int mit_enable(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  st->enable_requested = 1;
  return special(cfg, 0xFC, out, max);
}

/* The command's torque range: what the drive applies is clamped to it. */
static double mit_max_torque(const motor_config *cfg)
{
  const double lo = -cfg->mit.t_min, hi = cfg->mit.t_max;
  return lo < hi ? lo : hi;
}

/* An MIT drive clears its error when it enters motor mode again. */
static int mit_fault_reset(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  if (!st->enable_requested)
    return 0;   /* disabled: the next enable enters motor mode anyway */
  return special(cfg, 0xFC, out, max);
}

static int mit_disable(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  st->enable_requested = 0;
  return special(cfg, 0xFD, out, max);
}

/* The zero command is only accepted by the drive outside motor mode: exit
 * first (FD), then zero (FE). */
static int mit_set_zero(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  st->enable_requested = 0;   /* the FD leaves motor mode */
  if (max < 2)
    return MOT_E_SPACE;
  if (special(cfg, 0xFD, &out[0], 1) < 0)
    return MOT_E_CONFIG;
  special(cfg, 0xFE, &out[1], 1);
  return 2;
}

static int mit_encode(const motor_config *cfg, motor_state *st, const motor_setpoint *sp,
                      hf_can_frame *out, int max, unsigned *clamped)
{
  const mit_ranges *r = &cfg->mit;
  if (max < 1)
    return MOT_E_SPACE;
  if (!(isfinite(sp->q) && isfinite(sp->qd) && isfinite(sp->kp) && isfinite(sp->kd) &&
        isfinite(sp->tau)))
    return MOT_E_NOT_FINITE;
  if (!ranges_ok(r) || cfg->node_id > CANF_SFF_MASK)
    return MOT_E_CONFIG;
  if (!st->enable_requested) {
    /* not enabled (or disabled since): whatever was asked, the drive gets
     * no gains and no torque, in case it is still in motor mode */
    const motor_setpoint zero = {0.0, 0.0, r->kp_min, r->kd_min, 0.0};
    st->enable_requested = 1;
    const int n = mit_encode(cfg, st, &zero, out, max, NULL);
    st->enable_requested = 0;
    if (clamped)
      *clamped = MOT_NOT_ENABLED;
    return n;
  }
  if (clamped) {
    unsigned c = 0;
    c |= (sp->q < r->p_min || sp->q > r->p_max) ? MOT_CLAMP_Q : 0u;
    c |= (sp->qd < r->v_min || sp->qd > r->v_max) ? MOT_CLAMP_QD : 0u;
    c |= (sp->kp < r->kp_min || sp->kp > r->kp_max) ? MOT_CLAMP_KP : 0u;
    c |= (sp->kd < r->kd_min || sp->kd > r->kd_max) ? MOT_CLAMP_KD : 0u;
    c |= (sp->tau < r->t_min || sp->tau > r->t_max) ? MOT_CLAMP_TAU : 0u;
    *clamped = c;
  }
  const unsigned p = MOT_FloatToUint(sp->q, r->p_min, r->p_max, 16);
  const unsigned v = MOT_FloatToUint(sp->qd, r->v_min, r->v_max, 12);
  const unsigned kp = MOT_FloatToUint(sp->kp, r->kp_min, r->kp_max, 12);
  const unsigned kd = MOT_FloatToUint(sp->kd, r->kd_min, r->kd_max, 12);
  const unsigned t = MOT_FloatToUint(sp->tau, r->t_min, r->t_max, 12);
  out->id = cfg->node_id;
  out->len = 8;
  out->data[0] = (uint8_t)(p >> 8);
  out->data[1] = (uint8_t)(p & 0xFF);
  out->data[2] = (uint8_t)(v >> 4);
  out->data[3] = (uint8_t)((v & 0xF) << 4 | kp >> 8);
  out->data[4] = (uint8_t)(kp & 0xFF);
  out->data[5] = (uint8_t)(kd >> 4);
  out->data[6] = (uint8_t)((kd & 0xF) << 4 | t >> 8);
  out->data[7] = (uint8_t)(t & 0xFF);
  return 1;
}

static int mit_decode(const motor_config *cfg, motor_state *st, const hf_can_frame *f, double now,
                      motor_feedback *fb)
{
  const mit_ranges *r = &cfg->mit;
  if ((f->id & (CANF_EFF | CANF_RTR | CANF_ERR)) || (f->id & CANF_SFF_MASK) != cfg->master_id ||
      f->len < 1 || f->data[0] != (cfg->node_id & 0xFF))
    return MOT_E_NOT_MINE;
  if (f->len != 6 && f->len != 8)
    return MOT_E_MALFORMED;
  const unsigned p = (unsigned)f->data[1] << 8 | f->data[2];
  const unsigned v = (unsigned)f->data[3] << 4 | f->data[4] >> 4;
  const unsigned t = (unsigned)(f->data[4] & 0xF) << 8 | f->data[5];
  memset(fb, 0, sizeof *fb);
  st->last_rx = now;
  fb->q = MOT_UintToFloat(p, r->p_min, r->p_max, 16);
  fb->qd = MOT_UintToFloat(v, r->v_min, r->v_max, 12);
  fb->tau = MOT_UintToFloat(t, r->t_min, r->t_max, 12);
  if (f->len == 8) {
    /* 8-byte firmware: d6 temperature (deg C), d7 drive error code */
    fb->has_temperature = 1;
    fb->temperature = (double)f->data[6];
    fb->has_error = 1;
    fb->error = f->data[7];
  }
  return 1;
}

const motor_driver MOT_DRIVER_MIT = {
    .name = "mit",
    .heartbeats = 0,                /* none: liveness is the reply alone */
    .synchronous = 0,               /* a command acts on arrival */
    .enable = mit_enable,           /* FC: enter motor mode */
    .disable = mit_disable,         /* FD: exit motor mode */
    .set_zero = mit_set_zero,       /* FD, then FE */
    .fault_reset = mit_fault_reset, /* FC again (an operator's CLEAR_FAULT) */
    .max_torque = mit_max_torque,   /* the command's torque range */
    .poll = NULL,                   /* no bring-up: ready once in motor mode */
    .describe_bringup = NULL,
    .encode = mit_encode,           /* the 8-byte command */
    .decode = mit_decode,           /* the 6- or 8-byte reply from the master id */
};

