/* daemon_settings.c: defaults of the daemon: section. */
#include "config/daemon_settings.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void DSET_SetDefaults(hf_daemon_settings *s)
{
  s->rate_hz = 500.0;
  s->publish_divisor = 1;
  s->status_hz = 10.0;
  s->input_timeout_s = 0.050;
  s->infeasible_cycles = 10;
  s->motor_timeout_s = 0.020;
  s->heartbeat_timeout_s = 0.300;
  s->bringup_timeout_s = 0.100;
  s->bringup_tries = 3;
  s->auto_enable = 0;
  s->auto_recover = 0;
  s->damping_kd = 1.0;
  s->stance_kd = 0.5;
  s->swing_kp = 30.0;
  s->swing_kd = 1.0;
  s->quaternion_tolerance = 1e-3;
  s->sched_priority = 50;
  s->cpu = -1;
  s->lock_memory = 1;
  snprintf(s->lcm_url, sizeof s->lcm_url, "%s", HF_DEFAULT_LCM_URL);
  s->command_key[0] = '\0';
  s->state_file[0] = '\0';
  s->allow_unauthenticated = 0;
}

int DSET_LcmTtl(const char *url)
{
  if (strncmp(url, "udpm://", 7) != 0)
    return -1;
  const char *q = strchr(url, '?');
  int ttl = 0;
  /* options: ?a=1&b=2; the last ttl given is the one LCM applies */
  for (const char *o = q; o && *o; o = strchr(o + 1, '&')) {
    if (strncmp(o + 1, "ttl=", 4) != 0)
      continue;
    const char *v = o + 5;
    char *end;
    const long t = strtol(v, &end, 10);
    if (end == v || (*end != '\0' && *end != '&') || t < 0 || t > 255)
      return -2;
    ttl = (int)t;
  }
  return ttl;
}
