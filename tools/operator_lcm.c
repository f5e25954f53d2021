/*
 * operator_lcm.c: listening to a running hexforced (see operator_lcm.h).
 */
#include "tools/operator_lcm.h"

#include <errno.h>
#include <poll.h>
#include "cli/clock.h"

int OL_HandleUntil(lcm_t *lcm, double until)
{
  const double left = until - CLK_MonoS();
  if (left <= 0)
    return 0;
  struct pollfd p = {.fd = lcm_get_fileno(lcm), .events = POLLIN};
  const int r = poll(&p, 1, (int)(left * 1e3) + 1);
  if (r < 0 && errno != EINTR)
    return -1;
  return r > 0 ? lcm_handle(lcm) : 0;
}

const char *OL_StateName(int state)
{
  static const char *names[] = {"IDLE", "RUNNING", "SAFE", "ESTOP"};
  return state >= 0 && state < 4 ? names[state] : "unknown";
}

const char *OL_CommandName(int command)
{
  static const char *names[] = {"?", "enable", "disable", "estop", "clear_fault", "set_torque_scale"};
  return command >= 1 && command < 6 ? names[command] : "unknown";
}
