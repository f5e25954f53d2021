/* friction_cone.c: facets of the inscribed friction pyramid and their
 * refinement (see friction_cone.h). */
#include "control/friction_cone.h"

#include <math.h>

/* z of a x b: the sine of the angle from a to b for unit vectors */
static inline double cross2(const double a[2], const double b[2])
{
  return a[0] * b[1] - a[1] * b[0];
}

double FC_HalfAngleCos(const fc_facet *f)
{
  const double w0 = 0.5 * (f->u[0] + f->v[0]), w1 = 0.5 * (f->u[1] + f->v[1]);
  return sqrt(w0 * w0 + w1 * w1);
}

void FC_Row(const fc_facet *f, double mu, double a[3])
{
  const double w0 = 0.5 * (f->u[0] + f->v[0]), w1 = 0.5 * (f->u[1] + f->v[1]);
  const double len = sqrt(w0 * w0 + w1 * w1);   /* cos(d/2) > 0: d < pi */
  a[0] = w0 / len;
  a[1] = w1 / len;
  a[2] = -mu * len;
}

/* f as the chord from a to b. */
static void set_facet(fc_facet *f, const double a[2], const double b[2])
{
  *f = (fc_facet){{a[0], a[1]}, {b[0], b[1]}};
}

/* a turned by the angle of (c, s) */
static void turn(const double a[2], double c, double s, double out[2])
{
  out[0] = c * a[0] - s * a[1];
  out[1] = c * a[1] + s * a[0];
}

int FC_Split(const fc_facet *f, const double ft[2], fc_facet out[3])
{
  const double half_cos = FC_HalfAngleCos(f);
  if (half_cos >= FC_FINE_COS)
    return 0;
  const double mid[2] = {0.5 * (f->u[0] + f->v[0]) / half_cos, 0.5 * (f->u[1] + f->v[1]) / half_cos};
  /* q: ft's direction, clamped to the arc (ft nothing: halved) */
  double q[2] = {mid[0], mid[1]};
  const double len = sqrt(ft[0] * ft[0] + ft[1] * ft[1]);
  const int has_direction = len > 0.0 && isfinite(len);
  if (has_direction) {
    q[0] = ft[0] / len;
    q[1] = ft[1] / len;
    if (cross2(f->u, q) < 0.0 || cross2(q, f->v) < 0.0) {
      /* outside the arc (less than half a turn: inside is between both
       * ends): the nearer end */
      const int towards_u = q[0] * f->u[0] + q[1] * f->u[1] > q[0] * f->v[0] + q[1] * f->v[1];
      q[0] = towards_u ? f->u[0] : f->v[0];
      q[1] = towards_u ? f->u[1] : f->v[1];
    }
  }
  double lo[2], hi[2];
  turn(q, FC_FINE_HALF_COS, -FC_FINE_HALF_SIN, lo);
  turn(q, FC_FINE_HALF_COS, FC_FINE_HALF_SIN, hi);
  const int cut_lo = cross2(f->u, lo) > FC_CUT_MARGIN && cross2(lo, f->v) > FC_CUT_MARGIN;
  const int cut_hi = cross2(f->u, hi) > FC_CUT_MARGIN && cross2(hi, f->v) > FC_CUT_MARGIN;
  if (has_direction && cut_lo && cut_hi) {
    set_facet(&out[0], lo, hi);
    set_facet(&out[1], f->u, lo);
    set_facet(&out[2], hi, f->v);
    return 3;
  }
  const int near_u = cross2(mid, q) < 0.0;
  set_facet(&out[near_u ? 0 : 1], f->u, mid);
  set_facet(&out[near_u ? 1 : 0], mid, f->v);
  return 2;
}
