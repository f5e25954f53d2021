/*
 * budget_json.h: the bus budget (drivers/bus_budget.h) as JSON (jansson),
 * for every command that prints it with --json (hexforced --check-config,
 * hexforce-motor budget): one shape, so a script reads either alike.
 */
#ifndef HEXFORCE_CONFIG_BUDGET_JSON_H
#define HEXFORCE_CONFIG_BUDGET_JSON_H

#include <jansson.h>

#include "drivers/bus_budget.h"

/* {"rate_hz": R, "buses": [{"bus", "motors", "bits_per_cycle", "bits_per_second",
 * "load", "verdict": "ok" | "warning" | "refused"}, ...]}: a new reference
 * (the caller's to json_decref), or NULL when out of memory. load is a
 * fraction (0.375), the verdict the table's (over 80 %: warning; over
 * 100 %: refused). */
json_t *BJ_Budget(const bb_bus *buses, int nbus, double rate_hz);

/* Writes obj on one line and a newline to stdout, and drops the reference.
 * Returns 0, or -1 if it could not be written (or obj is NULL). */
int BJ_Print(json_t *obj);

#endif
