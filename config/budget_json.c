/* budget_json.c: the bus budget as JSON. */
#include "config/budget_json.h"

#include <stdio.h>

static const char *verdict(double load)
{
  return load > BB_MAX_LOAD ? "refused" : load > BB_WARN_LOAD ? "warning" : "ok";
}

json_t *BJ_Budget(const bb_bus *buses, int nbus, double rate_hz)
{
  json_t *list = json_array();
  for (int b = 0; list && b < nbus; b++) {
    const bb_bus *x = &buses[b];
    json_t *row = json_pack("{s:s, s:i, s:f, s:f, s:f, s:s}", "bus", x->name ? x->name : "?",
                            "motors", x->motors, "bits_per_cycle", x->bits_per_cycle,
                            "bits_per_second", x->bits_per_second, "load", x->load, "verdict",
                            verdict(x->load));
    if (json_array_append_new(list, row) != 0) {
      json_decref(list);
      return NULL;
    }
  }
  return list ? json_pack("{s:f, s:o}", "rate_hz", rate_hz, "buses", list) : NULL;
}

int BJ_Print(json_t *obj)
{
  if (!obj)
    return -1;
  const int rc = json_dumpf(obj, stdout, JSON_COMPACT | JSON_PRESERVE_ORDER);
  json_decref(obj);
  return rc == 0 && putchar('\n') != EOF ? 0 : -1;
}
