/*
 * crawl_scenario.h: a crawl scenario (sim_replay/world/paper_crawl.h) from YAML,
 * over the paper's defaults with the stated deviations. Keys (all
 * optional; unknown keys are errors): radius, speed, amplitude, tp, reach,
 * step_height (m, m/s, s), load ([Fx, Fy, Fz, Mx, My, Mz], N and N m, on
 * the body), load_model (constant: `load`; dynamic: m (g - a) of the
 * trajectory, with `mass` in kg), delta (linear | smooth), gait (crawl |
 * stand: all six legs in stance, the body still). Errors read "FILE:LINE: KEY: reason".
 */
#ifndef HEXFORCE_SIM_REPLAY_SCENARIO_FILE_H
#define HEXFORCE_SIM_REPLAY_SCENARIO_FILE_H

#include <stddef.h>

#include "sim_replay/world/paper_crawl.h"

/* Returns 0, or -1 with the reason in err (*sc untouched). */
int SCF_Load(const char *path, pc_scenario *sc, char *err, size_t err_len);

#endif
