/*
 * auth_verdict.c: the names of command authentication verdicts.
 */
#include "daemon/core/auth_verdict.h"

const char *CAU_VerdictName(cau_verdict v)
{
  switch (v) {
  case CAU_OK: return "ok";
  case CAU_UNSIGNED: return "unsigned";
  case CAU_BAD_MAC: return "bad_mac";
  case CAU_REPLAYED: return "replayed";
  case CAU_AHEAD: return "counter ahead of the daemon's clock";
  case CAU_NOT_PERSISTED: return "state file not written";
  case CAU_ERROR: return "error";
  }
  return "unknown";
}
