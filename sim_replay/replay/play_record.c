/* play_record.c: what the player actually played (sim_replay/replay/play_record.h). */
#include "sim_replay/replay/play_record.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int PLY_Init(ply_record *r, long n, long warm, double period, double pause_at, double pause_for)
{
  memset(r, 0, sizeof *r);
  r->handled = calloc((size_t)(n > 0 ? n : 1), 1);
  if (!r->handled)
    return -1;
  r->n = n;
  r->warm = warm;
  r->period = period;
  r->pause_at = pause_for > 0 ? pause_at : -1;
  r->pause_for = pause_for;
  r->pause_from = r->pause_to = INFINITY;
  return 0;
}

void PLY_Free(ply_record *r)
{
  free(r->handled);
  r->handled = NULL;
}

/* Whether the pause withholds the state due now at crawl time tk: it
 * begins at the first state due at or after pause_at, and ends once the
 * player has been awake in it for pause_for s. */
static int pause_withholds(ply_record *r, double tk, double now)
{
  if (r->pause_at < 0)
    return 0;
  switch (r->stage) {
  case PLY_BEFORE:
    if (tk < r->pause_at)
      return 0;
    r->stage = PLY_DURING;
    r->pause_from = tk;
    r->awake = 0;
    r->last_wake = now;
    return 1;
  case PLY_DURING:
    r->awake += fmin(fmax(now - r->last_wake, 0.0), PLY_AWAKE_GAP_S);
    r->last_wake = now;
    if (r->awake < r->pause_for)
      return 1;
    r->stage = PLY_AFTER;
    r->pause_to = tk;
    return 0;
  default:
    return 0;
  }
}

int PLY_Handle(ply_record *r, long k, double tk, double now)
{
  /* standing states before the crawl are never withheld */
  const int withheld = k >= r->warm && pause_withholds(r, tk, now);
  if (k >= 0 && k < r->n)
    r->handled[k] = 1;
  return withheld;
}

void PLY_Late(ply_record *r, long skipped, double late_s, double tk)
{
  if (skipped <= 0)
    return;
  r->late_wakes++;
  r->skipped += skipped;
  if (late_s > r->longest_late) {
    r->longest_late = late_s;
    r->longest_late_at = tk;
  }
}

int PLY_Pause(const ply_record *r, double *from, double *to)
{
  if (r->pause_at < 0)
    return -1;
  *from = r->pause_from;
  *to = r->pause_to;
  return 0;
}

static pc_phase phase_at(const pc_scenario *sc, const hf_robot *rb, double tk)
{
  pc_state st;
  PC_State(sc, rb, tk, &st);
  return st.phase;
}

/* Whether state k was played: handed out, or in the pause as played
 * (withheld there by design, a stall's skip changes nothing). */
static int played(const ply_record *r, long k)
{
  const double tk = (double)(k - r->warm) * r->period;
  return r->handled[k] || (tk >= r->pause_from && tk < r->pause_to);
}

/* The crawl's phases, each stretch of states in one phase: one line for
 * each stretch none of whose states was played. */
static int report_phases(const ply_record *r, const pc_scenario *sc, const hf_robot *rb, FILE *out)
{
  int departures = 0;
  long from = r->warm;
  while (from < r->n) {
    const pc_phase ph = phase_at(sc, rb, (double)(from - r->warm) * r->period);
    long to = from;
    int handled = 0;
    while (to < r->n && phase_at(sc, rb, (double)(to - r->warm) * r->period) == ph)
      handled |= played(r, to++);
    if (!handled) {
      departures++;
      fprintf(out, "hexforce-replay: not played as declared: the %s phase at crawl time %.3f to %.3f s "
              "was skipped whole (the player woke too late for any of its states)\n", PC_PhaseName(ph),
              (double)(from - r->warm) * r->period, (double)(to - r->warm) * r->period);
    }
    from = to;
  }
  return departures;
}

int PLY_Report(const ply_record *r, const pc_scenario *sc, const hf_robot *rb, double crawl_seconds,
               double recover_s, FILE *out)
{
  int departures = report_phases(r, sc, rb, out);
  if (r->late_wakes > 0)
    fprintf(out, "hexforce-replay: the player woke late %ld time(s) and skipped %ld state(s); the longest "
            "%.3f s, up to crawl time %.3f s\n", r->late_wakes, r->skipped, r->longest_late,
            r->longest_late_at);
  if (r->pause_at < 0)
    return departures;
  if (isinf(r->pause_from)) {
    departures++;
    fprintf(out, "hexforce-replay: not played as declared: the pause at crawl time %.3f s never began\n",
            r->pause_at);
  } else if (isinf(r->pause_to) || r->pause_to + recover_s > crawl_seconds) {
    departures++;
    fprintf(out, "hexforce-replay: not played as declared: the pause began at crawl time %.3f s and %s, too "
            "late for the daemon's return to RUNNING (within %.2f s) before the crawl's end at %.3f s\n",
            r->pause_from, isinf(r->pause_to) ? "never ended" : "ended late", recover_s, crawl_seconds);
  } else if (r->pause_from - r->pause_at > 2 * r->period ||
             fabs(r->pause_to - r->pause_from - r->pause_for) > 2 * r->period) {
    fprintf(out, "hexforce-replay: the pause played from crawl time %.3f to %.3f s (asked: %.3f s for %.3f "
            "s; the player's stalls do not count in it)\n", r->pause_from, r->pause_to, r->pause_at,
            r->pause_for);
  }
  return departures;
}
