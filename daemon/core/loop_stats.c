/* loop_stats.c: latency percentiles without allocation. */
#include "daemon/core/loop_stats.h"

#include <math.h>
#include <string.h>

void LST_Init(lst_stats *s)
{
  memset(s, 0, sizeof *s);
}

void LST_Wake(lst_stats *s, double latency)
{
  s->ticks++;
  if (latency > s->window_max_all)
    s->window_max_all = latency;
  if (s->n < LST_WINDOW)
    s->wake[s->n++] = latency;
}

void LST_Sent(lst_stats *s, double seconds)
{
  if (seconds > s->send_max_all)
    s->send_max_all = seconds;
  if (s->nsend < LST_WINDOW)
    s->send[s->nsend++] = seconds;
}

/* p50, p99 and max of x[0..n-1] (n > 0), through scratch. */
static void summarise(const double *x, int n, double *scratch, double *p50, double *p99, double *max)
{
  memcpy(scratch, x, (size_t)n * sizeof scratch[0]);
  *p50 = LST_Quantile(scratch, n, 0.50);
  *p99 = LST_Quantile(scratch, n, 0.99);
  double mx = 0.0;
  for (int i = 0; i < n; i++)
    mx = x[i] > mx ? x[i] : mx;
  *max = mx;
}

/* Hoare's quickselect: the k-th smallest of x[0..n-1]. */
static double select_kth(double *x, int n, int k)
{
  int lo = 0, hi = n - 1;
  while (lo < hi) {
    const double pivot = x[lo + (hi - lo) / 2];
    int i = lo, j = hi;
    while (i <= j) {
      while (x[i] < pivot) i++;
      while (x[j] > pivot) j--;
      if (i <= j) {
        const double t = x[i];
        x[i] = x[j];
        x[j] = t;
        i++;
        j--;
      }
    }
    if (k <= j)
      hi = j;
    else if (k >= i)
      lo = i;
    else
      return x[k];
  }
  return x[k];
}

double LST_Quantile(double *x, int n, double q)
{
  int k = (int)ceil(q * n) - 1;
  if (k < 0) k = 0;
  if (k >= n) k = n - 1;
  return select_kth(x, n, k);
}

void LST_Close(lst_stats *s)
{
  if (s->n == 0)
    return;
  summarise(s->wake, s->n, s->scratch, &s->p50, &s->p99, &s->max);
  s->n = 0;
  if (s->nsend > 0)
    summarise(s->send, s->nsend, s->scratch, &s->send_p50, &s->send_p99, &s->send_max);
  s->nsend = 0;
}
