/* problem_gen.c: random problems for the benchmark and tests. */
#include "problem_gen.h"

#include <math.h>
#include <string.h>

void PG_Seed(pg_rng *rng, uint64_t seed)
{
  rng->state = seed ? seed : 0x9E3779B97F4A7C15ull;
}

static uint64_t next_u64(pg_rng *rng)
{
  uint64_t x = rng->state;
  x ^= x >> 12;
  x ^= x << 25;
  x ^= x >> 27;
  rng->state = x;
  return x * 0x2545F4914F6CDD1Dull;
}

double PG_Uniform(pg_rng *rng, double lo, double hi)
{
  return lo + (hi - lo) * (double)(next_u64(rng) >> 11) * (1.0 / 9007199254740992.0);
}


int PG_Random(pg_rng *rng, const hf_robot *rb, fd_solver *solver, pg_kind kind, fd_problem *pb)
{
  memset(pb, 0, sizeof *pb);
  const double h = PG_Uniform(rng, 0.31, 0.39);
  for (int j = 0; j < HF_LEGS; j++) {
    const hf_leg_model *m = &rb->leg[j];
    const double ang = m->yaw + PG_Uniform(rng, -0.35, 0.35);
    const double reach = PG_Uniform(rng, 0.06, 0.16);
    pb->feet[j][0] = m->hip[0] + reach * cos(ang);
    pb->feet[j][1] = m->hip[1] + reach * sin(ang);
    pb->feet[j][2] = -h + PG_Uniform(rng, -0.015, 0.015);
  }
  const double base[6] = {-5.0, 10.0, -250.0, 3.0, 1.0, 2.0};
  const double spread[6] = {25.0, 25.0, 40.0, 6.0, 6.0, 6.0};
  for (int i = 0; i < 6; i++)
    pb->load[i] = base[i] + PG_Uniform(rng, -spread[i], spread[i]);
  const int first = PG_Uniform(rng, 0.0, 1.0) < 0.5 ? 0 : 3;   /* stance tripod */
  for (int j = 0; j < HF_LEGS; j++) {
    const int in_stance_tripod = j >= first && j < first + 3;
    pb->mode[j] = kind == PG_SIX || in_stance_tripod ? HF_MODE_STANCE : HF_MODE_SWING;
  }
  if (kind == PG_DOUBLE) {
    /* the outgoing tripod's forces at lift-start: its own tripod solution */
    fd_problem out = *pb;
    for (int j = 0; j < HF_LEGS; j++)
      out.mode[j] = pb->mode[j] == HF_MODE_STANCE ? HF_MODE_SWING : HF_MODE_STANCE;
    fd_result res;
    if (FD_Solve(solver, rb, &out, HF_METHOD_QP, &res) != FD_OK)
      return -1;
    for (int j = 0; j < HF_LEGS; j++)
      if (pb->mode[j] == HF_MODE_SWING) {
        pb->mode[j] = HF_MODE_UNLOADING;
        memcpy(pb->latched[j], res.forces[j], sizeof pb->latched[j]);
      }
    pb->delta = PG_Uniform(rng, 0.02, 0.98);
  }
  return 0;
}
