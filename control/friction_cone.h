/*
 * friction_cone.h: the friction cone |f_t| <= mu f_n as an inscribed
 * polygonal pyramid that is refined where the optimum touches it
 * (docs/design.md section 3.3).
 *
 * A facet is the chord between two unit directions u and v of the tangent
 * plane (coordinates along the ground frame's t1, t2; v counter-clockwise
 * of u by less than half a turn). Its row, in the ground frame (t1, t2, n):
 *   m . f_t - mu cos(d/2) f_n <= 0,   m = (u + v) / |u + v|,  cos(d/2) = |u + v| / 2
 * with d the angle from u to v: every point of the chord's pyramid is
 * inside the cone (its vertices u, v lie on it), so a refined pyramid never
 * admits a force the cone would not.
 *
 * Pure arithmetic: no I/O, no allocation, no libm call but sqrt.
 */
#ifndef HEXFORCE_CONTROL_FRICTION_CONE_H
#define HEXFORCE_CONTROL_FRICTION_CONE_H

typedef struct {
  double u[2], v[2];   /* unit directions in the tangent plane, v counter-clockwise of u */
} fc_facet;

/* A facet is fine enough when cos(d/2) >= FC_FINE_COS: its chord lies
 * within 0.05 % of mu f_n of the cone (d <= 3.6 deg). */
#define FC_FINE_COS 0.9995
/* A coarse facet is cut about the optimum's direction q (clamped to the
 * facet's arc) when q is well inside it: at q turned by -+ the fine half
 * angle, both cuts inside the arc by at least FC_CUT_MARGIN (the sine of an
 * angle). The part holding q is then fine, where the finer pyramid's
 * optimum will be when q has barely moved. Otherwise (q on or near a
 * vertex: the optimum is held there by a coarse facet, and may lie anywhere
 * along it) the facet is halved, which shrinks it geometrically. */
#define FC_FINE_HALF_COS 0.99995   /* cos of the fine facet's half angle (0.57 deg): >= FC_FINE_COS */
#define FC_FINE_HALF_SIN 0.009999874999218955 /* its sine */
#define FC_CUT_MARGIN 0.0025       /* a quarter of the fine half angle */

/* The facet's row on the force f = f1 t1 + f2 t2 + fn n, as coefficients of
 * (f1, f2, fn): a . (f1, f2, fn) <= 0. */
void FC_Row(const fc_facet *facet, double mu, double a[3]);

/* cos(d/2) of the facet: 1 for a point, cos(pi/N) for a regular N-gon's. */
double FC_HalfAngleCos(const fc_facet *facet);

/* Splits `facet` about the tangential force ft (f1, f2) (see
 * FC_CUT_MARGIN): out[0] is the part that holds ft's direction (or, halved,
 * the half nearer it), out[1..] the rest. Returns the parts written (2 or
 * 3), or 0 (nothing written) if the facet is already fine (FC_FINE_COS). */
int FC_Split(const fc_facet *facet, const double ft[2], fc_facet out[3]);

#endif
