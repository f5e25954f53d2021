/* test_friction_cone.c: the facets of the inscribed friction pyramid and
 * their refinement (control/friction_cone.c): a regular pyramid's facet
 * row, every split a chain from u to v of unit vertices whose pyramid
 * holds the facet's (the pyramid only grows, never past the cone), the
 * part that holds the optimum fine after a cut about it, and halving where
 * the optimum sits on a vertex or is nothing. */
#include "control/friction_cone.h"

#include <math.h>

#include "test_util.h"

#define PI 3.14159265358979323846

static fc_facet arc(double from, double to)
{
  return (fc_facet){{cos(from), sin(from)}, {cos(to), sin(to)}};
}

static double row_at(const fc_facet *f, double mu, const double p[3])
{
  double a[3];
  FC_Row(f, mu, a);
  return a[0] * p[0] + a[1] * p[1] + a[2] * p[2];
}

START_TEST(regular_facet_row)
{
  /* facet k of a 4-facet pyramid: normal (1, 0), bound mu cos(pi/4) */
  const fc_facet f = arc(-PI / 4, PI / 4);
  double a[3];
  FC_Row(&f, 0.5, a);
  ck_assert_double_eq_tol(a[0], 1.0, 1e-15);
  ck_assert_double_eq_tol(a[1], 0.0, 1e-15);
  ck_assert_double_eq_tol(a[2], -0.5 * cos(PI / 4), 1e-15);
  ck_assert_double_eq_tol(FC_HalfAngleCos(&f), cos(PI / 4), 1e-15);
  /* its vertices lie on the cone, exactly on the row */
  const double v[3] = {0.5 * cos(PI / 4), 0.5 * sin(PI / 4), 1.0};
  ck_assert_double_eq_tol(row_at(&f, 0.5, v), 0.0, 1e-15);
}
END_TEST

/* The parts of a split: a chain u -> ... -> v of unit vertices (in any
 * order), every vertex on the cone, and the old chord inside every part's
 * row (the refined pyramid holds the old one). */
static void check_split(const fc_facet *f, const fc_facet *parts, int count, double mu)
{
  ck_assert(count == 2 || count == 3);
  for (int k = 0; k < count; k++) {
    ck_assert_double_eq_tol(hypot(parts[k].u[0], parts[k].u[1]), 1.0, 1e-12);
    ck_assert_double_eq_tol(hypot(parts[k].v[0], parts[k].v[1]), 1.0, 1e-12);
    ck_assert_double_gt(parts[k].u[0] * parts[k].v[1] - parts[k].u[1] * parts[k].v[0], 0.0);
  }
  /* from u, each part's v is the next one's u, ending at v */
  double at[2] = {f->u[0], f->u[1]};
  for (int step = 0; step < count; step++) {
    int next = -1;
    for (int k = 0; k < count; k++)
      if (fabs(parts[k].u[0] - at[0]) < 1e-15 && fabs(parts[k].u[1] - at[1]) < 1e-15)
        next = k;
    ck_assert_int_ge(next, 0);
    at[0] = parts[next].v[0];
    at[1] = parts[next].v[1];
  }
  ck_assert(fabs(at[0] - f->v[0]) < 1e-15 && fabs(at[1] - f->v[1]) < 1e-15);
  for (int i = 0; i <= 20; i++) {
    const double t = i / 20.0;
    const double p[3] = {mu * ((1 - t) * f->u[0] + t * f->v[0]), mu * ((1 - t) * f->u[1] + t * f->v[1]), 1.0};
    for (int k = 0; k < count; k++)
      ck_assert_double_le(row_at(&parts[k], mu, p), 1e-12);
  }
}

START_TEST(cut_about_an_inner_optimum)
{
  const fc_facet f = arc(-PI / 4, PI / 4);
  const double ft[2] = {3.0 * cos(0.2), 3.0 * sin(0.2)};
  fc_facet parts[3];
  const int count = FC_Split(&f, ft, parts);
  ck_assert_int_eq(count, 3);
  check_split(&f, parts, count, 0.4);
  /* the home part holds the optimum's direction and is fine */
  const double c = cos(0.2), s = sin(0.2);
  ck_assert_double_gt(parts[0].u[0] * s - parts[0].u[1] * c, 0.0);
  ck_assert_double_gt(c * parts[0].v[1] - s * parts[0].v[0], 0.0);
  ck_assert_double_ge(FC_HalfAngleCos(&parts[0]), FC_FINE_COS);
  fc_facet again[3];
  ck_assert_int_eq(FC_Split(&parts[0], ft, again), 0);
}
END_TEST

START_TEST(halved_on_a_vertex_or_nothing)
{
  const fc_facet f = arc(-PI / 4, PI / 4);
  const double on_vertex[2] = {cos(PI / 4), sin(PI / 4)};
  const double outside[2] = {0.0, 1.0};   /* past v: clamped to it */
  const double nothing[2] = {0.0, 0.0};
  const double *cases[3] = {on_vertex, outside, nothing};
  for (int i = 0; i < 3; i++) {
    fc_facet parts[3];
    const int count = FC_Split(&f, cases[i], parts);
    ck_assert_int_eq(count, 2);
    check_split(&f, parts, count, 0.6);
    /* at the middle, the home half the one nearer v (or either for nothing) */
    ck_assert_double_eq_tol(FC_HalfAngleCos(&parts[0]), cos(PI / 8), 1e-12);
    if (i < 2)
      ck_assert(fabs(parts[0].v[0] - f.v[0]) < 1e-15 && fabs(parts[0].v[1] - f.v[1]) < 1e-15);
  }
}
END_TEST

/* Halving a vertex's facets again and again ends fine in
 * log2(90 / 3.6) passes: the refinement terminates. */
START_TEST(refinement_terminates)
{
  fc_facet f = arc(-PI / 4, PI / 4);
  const double corner[2] = {cos(PI / 4), sin(PI / 4)};
  int passes = 0;
  fc_facet parts[3];
  while (FC_Split(&f, corner, parts) != 0) {
    f = parts[0];
    passes++;
    ck_assert_int_le(passes, 8);
  }
  ck_assert_int_eq(passes, 5);
  ck_assert_double_ge(FC_HalfAngleCos(&f), FC_FINE_COS);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("friction_cone");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, regular_facet_row);
  tcase_add_test(tc, cut_about_an_inner_optimum);
  tcase_add_test(tc, halved_on_a_vertex_or_nothing);
  tcase_add_test(tc, refinement_terminates);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
