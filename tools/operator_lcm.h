/*
 * operator_lcm.h: what the operator's tools (hexforce-command,
 * hexforce-monitor) share about listening to a running hexforced.
 */
#ifndef HEXFORCE_TOOLS_OPERATOR_LCM_H
#define HEXFORCE_TOOLS_OPERATOR_LCM_H

#include <lcm/lcm.h>

/* Handles LCM until `until` (CLK_MonoS's clock) or until one message came.
 * Returns 0, or -1 if LCM failed. */
int OL_HandleUntil(lcm_t *lcm, double until);

/* The name of a HEXFORCE_STATUS state: IDLE, RUNNING, SAFE, ESTOP (else
 * "unknown"). */
const char *OL_StateName(int state);

/* The name of a command_t command, as the daemon logs it: enable, disable,
 * estop, clear_fault (else "unknown"). */
const char *OL_CommandName(int command);

#endif
