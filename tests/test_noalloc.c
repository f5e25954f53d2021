/* test_noalloc.c: FD_Solve allocates nothing, on every path (reduced, QP
 * cold and warm, failures). malloc and friends are wrapped by a counter. */
#include "control/fdist.h"

#include <stddef.h>
#include <string.h>

#include "problem_gen.h"
#include "test_util.h"

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void *__libc_memalign(size_t, size_t);

static volatile int counting;
static volatile long allocations;

void *malloc(size_t n) { if (counting) allocations++; return __libc_malloc(n); }
void *calloc(size_t a, size_t b) { if (counting) allocations++; return __libc_calloc(a, b); }
void *realloc(void *p, size_t n) { if (counting) allocations++; return __libc_realloc(p, n); }
int posix_memalign(void **p, size_t al, size_t n)
{
  if (counting) allocations++;
  *p = __libc_memalign(al, n);
  return *p ? 0 : 12;
}

START_TEST(solve_allocates_nothing)
{
  hf_robot robot;
  TU_Ak80Robot(&robot);
  robot.pyramid_facets = 8;
  fd_solver *solver = FD_Create();
  pg_rng rng;
  PG_Seed(&rng, 5);
  fd_problem problems[300];
  for (int i = 0; i < 300; i++)
    while (PG_Random(&rng, &robot, solver, (pg_kind)(i % 3), &problems[i]) != 0) {}
  problems[299].feet[0][0] = NAN;                 /* invalid */
  problems[298].feet[1][0] += 2.0;                /* unreachable */
  problems[297].load[2] = 400.0;                  /* infeasible */
  const hf_method methods[3] = {HF_METHOD_REDUCED, HF_METHOD_QP, HF_METHOD_AUTO};
  hf_robot torque = robot;   /* the torque-weighted objective with p from leg weight */
  torque.weights = HF_WEIGHTS_TORQUE;
  torque.femur_mass = 0.3;
  torque.tibia_mass = 0.2;
  long solved = 0;
  counting = 1;
  allocations = 0;
  for (int w = 0; w < 2; w++)
    for (int m = 0; m < 3; m++)
      for (int i = 0; i < 300; i++) {
        fd_result r;
        FD_Solve(solver, w ? &torque : &robot, &problems[i], methods[m], &r);
        solved += r.status == FD_OK;
      }
  counting = 0;
  ck_assert_int_eq(allocations, 0);
  ck_assert_int_gt(solved, 800);
  /* the counter does count: */
  counting = 1;
  void *p = malloc(16);
  counting = 0;
  free(p);
  ck_assert_int_eq(allocations, 1);
  FD_Destroy(solver);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("noalloc");
  TCase *tc = tcase_create("core");
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, solve_allocates_nothing);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
