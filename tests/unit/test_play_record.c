/* test_play_record.c: what the player played (sim_replay/replay/play_record.c): the pause
 * lasts its length of the player's waking time whatever a stall swallows,
 * a phase skipped whole is reported, one state of it played is enough,
 * and a pause that ends too late to see the daemon return is reported. */
#define _GNU_SOURCE   /* open_memstream */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_replay/replay/play_record.h"
#include "test_util.h"

#define RATE 250.0
#define PERIOD (1.0 / RATE)

static pc_scenario sc;
static hf_robot rb;

static void setup(void)
{
  PC_SetPaperDefaults(&sc);
  TU_Ak80Robot(&rb);
}

/* States [0, n) handed out at their due time, except those in
 * [stall_from, stall_to) s, which a stall of the player swallows (the
 * state after it is handed out at its own time, late). */
static void play(ply_record *r, long n, double stall_from, double stall_to, long *withheld)
{
  *withheld = 0;
  for (long k = 0; k < n; k++) {
    const double tk = (double)k * PERIOD;
    if (tk >= stall_from && tk < stall_to)
      continue;
    *withheld += PLY_Handle(r, k, tk, tk);
  }
}

/* PLY_Report's text and return. */
static int report(const ply_record *r, double crawl_s, double recover_s, char **text)
{
  size_t len;
  FILE *f = open_memstream(text, &len);
  ck_assert_ptr_nonnull(f);
  const int departures = PLY_Report(r, &sc, &rb, crawl_s, recover_s, f);
  fclose(f);
  return departures;
}

/* One cycle (4.4 s) with a pause at `at` for `dur` s and the player
 * stalled over [stall_from, stall_to): the pause as played. */
static void play_pause(ply_record *r, double at, double dur, double stall_from, double stall_to, long *withheld,
                       double *from, double *to)
{
  const long n = lround(4.4 * RATE);
  ck_assert_int_eq(PLY_Init(r, n, 0, PERIOD, at, dur), 0);
  play(r, n, stall_from, stall_to, withheld);
  ck_assert_int_eq(PLY_Pause(r, from, to), 0);
}

START_TEST(a_pause_without_stalls_is_as_asked)
{
  ply_record r;
  long withheld;
  double from, to;
  play_pause(&r, 1.0, 1.5, INFINITY, INFINITY, &withheld, &from, &to);
  ck_assert_double_eq_tol(from, 1.0, 1e-9);
  ck_assert_double_eq_tol(to, 2.5, 1.5 * PERIOD);
  ck_assert_int_le(labs(withheld - lround(1.5 * RATE)), 1);
  char *text;
  ck_assert_int_eq(report(&r, 4.4, 1.5, &text), 0);
  ck_assert_ptr_null(strstr(text, "not played"));
  free(text);
  PLY_Free(&r);
}
END_TEST

START_TEST(a_stall_in_the_pause_does_not_shorten_it)
{
  ply_record r;
  long withheld;
  double from, to;
  /* the player stalls from 1.5 to 2.5 s: 0.5 s awake in the pause before
   * it, one capped gap across it, the rest after */
  play_pause(&r, 1.0, 1.5, 1.5, 2.5, &withheld, &from, &to);
  ck_assert_double_eq_tol(from, 1.0, 1e-9);
  ck_assert_double_eq_tol(to, 2.5 + 1.5 - 0.5 - PLY_AWAKE_GAP_S, 2 * PERIOD);
  char *text;
  ck_assert_int_eq(report(&r, 4.4, 0.5, &text), 0);   /* 3.45 + 0.5 s: before the end */
  ck_assert_ptr_nonnull(strstr(text, "the pause played from crawl time 1.000 to 3.4"));
  free(text);
  ck_assert_int_eq(report(&r, 4.4, 1.5, &text), 1);   /* 3.45 + 1.5 s: past it */
  ck_assert_ptr_nonnull(strstr(text, "not played as declared: the pause began at crawl time 1.000 s and ended late"));
  free(text);
  PLY_Free(&r);
}
END_TEST

START_TEST(a_pause_a_stall_runs_past_begins_late)
{
  ply_record r;
  long withheld;
  double from, to;
  play_pause(&r, 1.0, 1.0, 0.9, 2.0, &withheld, &from, &to);
  ck_assert_double_eq_tol(from, 2.0, 1e-9);
  ck_assert_double_eq_tol(to, 3.0, 1.5 * PERIOD);
  PLY_Free(&r);
  /* and one still on at the end never ended */
  play_pause(&r, 4.0, 1.0, INFINITY, INFINITY, &withheld, &from, &to);
  ck_assert(isinf(to));
  char *text;
  ck_assert_int_eq(report(&r, 4.4, 0.5, &text), 1);
  ck_assert_ptr_nonnull(strstr(text, "never ended"));
  free(text);
  PLY_Free(&r);
}
END_TEST

/* The first double support of the crawl, [*from, *to) s. */
static void first_double_support(double *from, double *to)
{
  *from = *to = -1;
  for (long k = 0; k < lround(4.4 * RATE); k++) {
    pc_state st;
    PC_State(&sc, &rb, (double)k * PERIOD, &st);
    const int ds = st.phase == PC_DOUBLE_AB || st.phase == PC_DOUBLE_BA;
    if (ds && *from < 0)
      *from = (double)k * PERIOD;
    if (!ds && *from >= 0) {
      *to = (double)k * PERIOD;
      return;
    }
  }
}

START_TEST(a_phase_skipped_whole_is_reported)
{
  double a, b;
  first_double_support(&a, &b);
  ck_assert_double_gt(a, 0);
  ck_assert_double_eq_tol(b - a, 0.4, 1.5 * PERIOD);   /* 2 tp */
  ply_record r;
  const long n = lround(4.4 * RATE);
  ck_assert_int_eq(PLY_Init(&r, n, 0, PERIOD, -1, 0), 0);
  long withheld;
  play(&r, n, a - 0.05, b + 0.05, &withheld);
  PLY_Late(&r, lround((b - a + 0.1) * RATE), b - a + 0.1, b + 0.05);
  char *text;
  ck_assert_int_eq(report(&r, 4.4, 0.5, &text), 1);
  ck_assert_ptr_nonnull(strstr(text, "not played as declared: the double"));
  ck_assert_ptr_nonnull(strstr(text, "skipped whole"));
  ck_assert_ptr_nonnull(strstr(text, "woke late 1 time(s)"));
  free(text);
  PLY_Free(&r);
  /* one of its states handed out: the phase was played */
  ck_assert_int_eq(PLY_Init(&r, n, 0, PERIOD, -1, 0), 0);
  play(&r, n, a - 0.05, b - PERIOD, &withheld);
  ck_assert_int_eq(report(&r, 4.4, 0.5, &text), 0);
  free(text);
  PLY_Free(&r);
}
END_TEST

START_TEST(standing_states_are_never_withheld)
{
  ply_record r;
  const long warm = 250, n = warm + lround(4.4 * RATE);
  ck_assert_int_eq(PLY_Init(&r, n, warm, PERIOD, 0.0, 1.0), 0);
  /* the standing states' crawl time is 0, inside the pause at 0 */
  for (long k = 0; k < warm; k++)
    ck_assert_int_eq(PLY_Handle(&r, k, 0.0, (double)k * PERIOD), 0);
  ck_assert_int_eq(PLY_Handle(&r, warm, 0.0, (double)warm * PERIOD), 1);
  PLY_Free(&r);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("played");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, NULL);
  tcase_add_test(tc, a_pause_without_stalls_is_as_asked);
  tcase_add_test(tc, a_stall_in_the_pause_does_not_shorten_it);
  tcase_add_test(tc, a_pause_a_stall_runs_past_begins_late);
  tcase_add_test(tc, a_phase_skipped_whole_is_reported);
  tcase_add_test(tc, standing_states_are_never_withheld);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
