/* test_paper_crawl.c: the paper's crawl (sim_replay/world/paper_crawl.c)
 * over many cycles, at the times a player computes them: every state's
 * modes are its phase's (a tripod in stance, the other in the air or
 * unloading; never both in the air), and no foot jumps between states. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sim_replay/world/paper_crawl.h"
#include "test_util.h"

static pc_scenario sc;
static hf_robot rb;

static void setup(void)
{
  PC_SetPaperDefaults(&sc);
  TU_Ak80Robot(&rb);
}

/* The modes of legs 1-3 and 4-6 in each phase (paper_crawl.h; the
 * tripod leaving unloads through its double support). */
static void expected_modes(pc_phase ph, hf_leg_mode *first, hf_leg_mode *second)
{
  switch (ph) {
  case PC_TRIPOD_A: *first = HF_MODE_STANCE; *second = HF_MODE_SWING; return;
  case PC_DOUBLE_AB: *first = HF_MODE_UNLOADING; *second = HF_MODE_STANCE; return;
  case PC_TRIPOD_B: *first = HF_MODE_SWING; *second = HF_MODE_STANCE; return;
  case PC_DOUBLE_BA: *first = HF_MODE_STANCE; *second = HF_MODE_UNLOADING; return;
  }
  ck_abort_msg("phase %d is none of the four", (int)ph);
}

static void assert_modes_are_the_phases(const pc_state *st, double t)
{
  hf_leg_mode first, second;
  expected_modes(st->phase, &first, &second);
  for (int j = 0; j < HF_LEGS; j++)   /* not ck_assert: check writes a pipe for every one */
    if (st->problem.mode[j] != (j < 3 ? first : second))
      ck_abort_msg("t = %.17g s (%s): leg %d is in mode %d, the phase says %d", t, PC_PhaseName(st->phase),
                   j + 1, (int)st->problem.mode[j], (int)(j < 3 ? first : second));
}

/* 20 cycles at each rate a player may run, t = k / rate as
 * hexforce-replay's log writer and k * (1 / rate) as its live player
 * compute it: 10 cycles at 500 Hz once put both tripods in the air at
 * 30.4 s (modes 000222). */
START_TEST(modes_are_the_phases_at_every_players_times)
{
  static const double rates[] = {200.0, 250.0, 333.0, 400.0, 500.0, 800.0, 1000.0, 2000.0};
  for (size_t r = 0; r < sizeof rates / sizeof rates[0]; r++) {
    const double dt = 1.0 / rates[r];
    const long n = lround(20.0 * PC_Period(&sc) * rates[r]);
    for (long k = 0; k < n; k++)
      for (int way = 0; way < 2; way++) {
        const double t = way ? (double)k * dt : (double)k / rates[r];
        pc_state st;
        PC_State(&sc, &rb, t, &st);
        assert_modes_are_the_phases(&st, t);
      }
  }
}
END_TEST

/* At each phase boundary of 200 cycles, computed as a sum of periods and
 * as a product, and one ulp either side. */
START_TEST(modes_are_the_phases_at_the_boundaries)
{
  static const double boundary_tp[] = {0.0, 9.0, 11.0, 20.0};
  const double period = PC_Period(&sc);
  double sum = 0.0;
  for (int c = 0; c < 200; c++, sum += period)
    for (int b = 0; b < 4; b++) {
      const double at[2] = {sum + boundary_tp[b] * sc.tp, c * period + boundary_tp[b] * sc.tp};
      for (int i = 0; i < 2; i++)
        for (int side = -1; side <= 1; side++) {
          const double t = side < 0 ? nextafter(at[i], 0.0) : side > 0 ? nextafter(at[i], INFINITY) : at[i];
          if (t < 0.0)
            continue;
          pc_state st;
          PC_State(&sc, &rb, t, &st);
          assert_modes_are_the_phases(&st, t);
        }
    }
}
END_TEST

/* Between states 0.5 ms apart no foot moves more than 5 mm (10 m/s; the
 * crawl's swing is about 0.1 m in 1.8 s) and the delta no more than its
 * double support's slope allows: a boundary that takes the wrong step's
 * foothold jumps a stride. */
START_TEST(feet_and_delta_are_continuous)
{
  const double dt = 1.0 / 2000.0;
  const long n = lround(20.0 * PC_Period(&sc) / dt);
  pc_state before, st;
  PC_State(&sc, &rb, 0.0, &before);
  double worst = 0.0;
  for (long k = 1; k < n; k++) {
    const double t = (double)k * dt;
    PC_State(&sc, &rb, t, &st);
    for (int j = 0; j < HF_LEGS; j++) {
      double d = 0.0;
      for (int i = 0; i < 3; i++)
        d += pow(st.feet_world[j][i] - before.feet_world[j][i], 2);
      worst = fmax(worst, sqrt(d));
      if (!(sqrt(d) <= 5e-3))
        ck_abort_msg("t = %.6f s: foot %d moved %.4f m in 0.5 ms", t, j + 1, sqrt(d));
    }
    /* delta falls 1 -> 0 over the 2 tp of a double support, then steps
     * back to 1 when the next phase begins: only that step is allowed */
    const double slope = 1.0 / (2.0 * sc.tp) * dt * 1.5 + 1e-12;
    const int new_phase = st.phase != before.phase;
    if (!(new_phase || fabs(st.delta - before.delta) <= slope))
      ck_abort_msg("t = %.6f s: delta %.6f -> %.6f", t, before.delta, st.delta);
    before = st;
  }
  ck_assert(worst > 1e-5);   /* the feet did move */
}
END_TEST

int main(void)
{
  Suite *s = suite_create("paper_crawl");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, NULL);
  tcase_add_test(tc, modes_are_the_phases_at_every_players_times);
  tcase_add_test(tc, modes_are_the_phases_at_the_boundaries);
  tcase_add_test(tc, feet_and_delta_are_continuous);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
