/*
 * problem_json.h: hexforce-solve's JSON problem and result lines (jansson).
 * Keys are those of docs/design.md section 4, plus `pyramid` (facets: the
 * fixed pyramid's, or the cone's first), `friction` ("cone", "pyramid")
 * and `fz_max`.
 */
#ifndef HEXFORCE_TOOLS_PROBLEM_JSON_H
#define HEXFORCE_TOOLS_PROBLEM_JSON_H

#include <stddef.h>

#include "control/fdist.h"

typedef struct {
  fd_problem problem;
  hf_robot robot;      /* the base robot with this line's overrides */
  hf_method method;
} pj_request;

/* Parses one JSON object (`text`, `len` bytes) over `base`. Returns 0, or -1
 * with a message naming the key and the problem in err. */
int PJ_Parse(const char *text, size_t len, const hf_robot *base, pj_request *req, char *err,
             size_t err_len);

/* Writes the result line (no newline) into buf. `reason` overrides the
 * solver's reason (for parse errors: status "invalid"); solve_ns is the
 * time of assembly and solve. Returns the length, or -1 if buf is small. */
int PJ_FormatResult(const fd_result *res, const char *reason, long long solve_ns, char *buf,
                    size_t len);

/* PJ_FormatResult with, when qp and pb are not NULL, the QP the solver was
 * given as "qp" (FD_LastQP's, in tests/reference/check_cone.py's format:
 * H, f, A_eq, b_eq, the rows other than friction A_in, b_in, the stance
 * feet's normals, mu, and the answer x over them). */
int PJ_FormatResultQP(const fd_result *res, const char *reason, long long solve_ns, const fd_qp_view *qp,
                      const fd_problem *pb, double mu, char *buf, size_t len);

/* The result line for an input that could not be parsed. */
int PJ_FormatInvalid(const char *reason, char *buf, size_t len);

#endif
