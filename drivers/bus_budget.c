/* bus_budget.c: CAN bus load per interface (see bus_budget.h). */
#include "drivers/bus_budget.h"

#include <math.h>
#include <stdio.h>

int BB_FrameBits(int data_bytes)
{
  return 55 + 10 * data_bytes;
}

int BB_ExtendedFrameBits(int data_bytes)
{
  return 80 + 10 * data_bytes;
}

int BB_Compute(const bb_motor *motors, int nmotors, double rate_hz, double heartbeat_hz,
               bb_bus *buses, int nbus)
{
  if (nbus < 0 || nbus > BB_MAX_BUSES || nmotors < 0 || !(rate_hz > 0.0) ||
      !(heartbeat_hz >= 0.0) || !isfinite(rate_hz) || !isfinite(heartbeat_hz))
    return -1;
  int sync_needed[BB_MAX_BUSES] = {0};
  for (int b = 0; b < nbus; b++) {
    if (!(buses[b].bitrate > 0.0) || !isfinite(buses[b].bitrate))
      return -1;
    buses[b].motors = 0;
    buses[b].bits_per_cycle = 0.0;
    buses[b].bits_per_second = 0.0;
    buses[b].load = 0.0;
  }
  for (int i = 0; i < nmotors; i++) {
    const bb_motor *m = &motors[i];
    if (m->bus < 0 || m->bus >= nbus)
      return -1;
    bb_bus *b = &buses[m->bus];
    b->motors++;
    switch (m->protocol) {
    case BB_MIT:
      if (m->reply_bytes != 6 && m->reply_bytes != 8)
        return -1;
      b->bits_per_cycle += BB_FrameBits(8) + BB_FrameBits(m->reply_bytes);
      break;
    case BB_CIA402:
      b->bits_per_cycle += BB_FrameBits(4) + BB_FrameBits(6) + BB_FrameBits(6);
      b->bits_per_second += heartbeat_hz * BB_FrameBits(1);
      sync_needed[m->bus] = 1;
      break;
    case BB_ROBSTRIDE:
      b->bits_per_cycle += 2 * BB_ExtendedFrameBits(8);
      break;
    case BB_DAMIAO:   /* the MIT command and the 8-byte feedback */
      b->bits_per_cycle += 2 * BB_FrameBits(8);
      break;
    default:
      return -1;
    }
  }
  int over = 0;
  for (int b = 0; b < nbus; b++) {
    if (sync_needed[b])
      buses[b].bits_per_cycle += BB_FrameBits(0);
    buses[b].bits_per_second += buses[b].bits_per_cycle * rate_hz;
    buses[b].load = buses[b].bits_per_second / buses[b].bitrate;
    over += buses[b].load > BB_MAX_LOAD;
  }
  return over;
}

int BB_FormatTable(const bb_bus *buses, int nbus, double rate_hz, char *buf, size_t len)
{
  size_t used = 0;
  int total = snprintf(buf, len, "bus budget at %g Hz (worst-case stuffing: 55 + 10 n bits a frame, 80 + 10 n with a 29-bit id)\n"
                                 "%-10s %6s %10s %12s %7s  %s\n", rate_hz, "bus", "motors",
                       "bits/cycle", "bit/s", "load", "verdict");
  for (int b = 0; b < nbus; b++) {
    used = total < 0 ? len : (size_t)total < len ? (size_t)total : len;
    const bb_bus *x = &buses[b];
    const char *verdict = x->load > BB_MAX_LOAD ? "REFUSED (over 100 %)"
                          : x->load > BB_WARN_LOAD ? "warning (over 80 %)"
                                                   : "ok";
    const int w = snprintf(buf + used, len - used, "%-10s %6d %10.0f %12.0f %6.1f%%  %s\n",
                           x->name ? x->name : "?", x->motors, x->bits_per_cycle,
                           x->bits_per_second, 100.0 * x->load, verdict);
    if (w < 0)
      return w;
    total += w;
  }
  return total;
}
