/* problem_json.c: JSON Lines problem parsing and result formatting. */
#include "tools/problem_json.h"

#include "control/qp.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define FAIL(...) do { snprintf(err, err_len, __VA_ARGS__); goto out; } while (0)

static int get_number(json_t *v, double *out)
{
  if (!json_is_number(v))
    return -1;
  *out = json_number_value(v);
  return isfinite(*out) ? 0 : -1;
}

/* rows x 3 array of numbers */
static int get_matrix(json_t *v, double (*m)[3], int rows, const char *key, char *err,
                      size_t err_len)
{
  if (!json_is_array(v) || (int)json_array_size(v) != rows) {
    snprintf(err, err_len, "%s: expected %d rows of 3 numbers", key, rows);
    return -1;
  }
  for (int r = 0; r < rows; r++) {
    json_t *row = json_array_get(v, (size_t)r);
    if (!json_is_array(row) || json_array_size(row) != 3) {
      snprintf(err, err_len, "%s[%d]: expected 3 numbers", key, r);
      return -1;
    }
    for (int c = 0; c < 3; c++)
      if (get_number(json_array_get(row, (size_t)c), &m[r][c]) != 0) {
        snprintf(err, err_len, "%s[%d][%d]: not a finite number", key, r, c);
        return -1;
      }
  }
  return 0;
}

static int get_vector(json_t *v, double *out, int n, const char *key, char *err, size_t err_len)
{
  if (!json_is_array(v) || (int)json_array_size(v) != n) {
    snprintf(err, err_len, "%s: expected %d numbers", key, n);
    return -1;
  }
  for (int i = 0; i < n; i++)
    if (get_number(json_array_get(v, (size_t)i), &out[i]) != 0) {
      snprintf(err, err_len, "%s[%d]: not a finite number", key, i);
      return -1;
    }
  return 0;
}

static const char *const known_keys[] = {"feet", "mode", "load", "mu", "tau_max", "method",
                                         "weights", "latched", "delta", "loading", "pyramid", "friction",
                                         "fz_max", "normals", "id", NULL};

/* As FAIL, in the helpers below: the reason, then -1. */
#define BAD(...) do { snprintf(err, err_len, __VA_ARGS__); return -1; } while (0)

/* Every key of the object is one this format knows. */
static int check_keys(json_t *root, char *err, size_t err_len)
{
  const char *key;
  json_t *val;
  json_object_foreach(root, key, val) {
    int known = 0;
    for (int i = 0; known_keys[i]; i++)
      known |= strcmp(known_keys[i], key) == 0;
    if (!known)
      BAD("%s: unknown key", key);
  }
  return 0;
}

/* feet, mode and load (all required); *unloading counts the unloading legs. */
static int parse_stance(json_t *root, fd_problem *pb, int *unloading, char *err, size_t err_len)
{
  json_t *feet = json_object_get(root, "feet");
  if (!feet)
    BAD("feet: missing (6 rows of body-frame x, y, z)");
  if (get_matrix(feet, pb->feet, HF_LEGS, "feet", err, err_len) != 0)
    return -1;
  json_t *mode = json_object_get(root, "mode");
  if (!json_is_array(mode) || json_array_size(mode) != HF_LEGS)
    BAD("mode: expected 6 of \"swing\", \"stance\", \"unloading\", \"loading\"");
  *unloading = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    const char *s = json_string_value(json_array_get(mode, (size_t)j));
    if (s && strcmp(s, "swing") == 0) pb->mode[j] = HF_MODE_SWING;
    else if (s && strcmp(s, "stance") == 0) pb->mode[j] = HF_MODE_STANCE;
    else if (s && strcmp(s, "unloading") == 0) { pb->mode[j] = HF_MODE_UNLOADING; (*unloading)++; }
    else if (s && strcmp(s, "loading") == 0) pb->mode[j] = HF_MODE_LOADING;
    else BAD("mode[%d]: expected \"swing\", \"stance\", \"unloading\" or \"loading\"", j);
  }
  json_t *load = json_object_get(root, "load");
  if (!load)
    BAD("load: missing ([Fx, Fy, Fz, Mx, My, Mz] on the body)");
  return get_vector(load, pb->load, 6, "load", err, err_len);
}

/* latched and delta (required with unloading legs), loading (with loading
 * legs), the contact normals. */
static int parse_contacts(json_t *root, fd_problem *pb, int unloading, char *err, size_t err_len)
{
  json_t *v;
  if ((v = json_object_get(root, "latched"))) {
    if (get_matrix(v, pb->latched, HF_LEGS, "latched", err, err_len) != 0)
      return -1;
  } else if (unloading) {
    BAD("latched: required with unloading legs (6 rows of forces at lift-start)");
  }
  /* contact normals, body frame; absent or a zero row: the body's z axis */
  if ((v = json_object_get(root, "normals"))) {
    if (get_matrix(v, pb->normals, HF_LEGS, "normals", err, err_len) != 0)
      return -1;
    for (int j = 0; j < HF_LEGS; j++) {
      const double *n = pb->normals[j];
      const double length = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (length != 0.0 && !(length > 1e-6))
        BAD("normals[%d]: too short to give a direction (|n| = %g; 0 means the body's z axis)", j, length);
    }
  }
  pb->delta = 0.0;
  if ((v = json_object_get(root, "delta"))) {
    if (get_number(v, &pb->delta) != 0)
      BAD("delta: not a finite number");
    if (pb->delta < 0.0 || pb->delta > 1.0)
      BAD("delta: %g is outside [0, 1]", pb->delta);
  } else if (unloading) {
    BAD("delta: required with unloading legs");
  }
  int loading = 0;
  for (int j = 0; j < HF_LEGS; j++)
    loading += pb->mode[j] == HF_MODE_LOADING;
  pb->lambda = 0.0;
  if ((v = json_object_get(root, "loading"))) {
    if (get_number(v, &pb->lambda) != 0)
      BAD("loading: not a finite number");
    if (pb->lambda < 0.0 || pb->lambda > 1.0)
      BAD("loading: %g is outside [0, 1]", pb->lambda);
  } else if (loading) {
    BAD("loading: required with loading legs (0 at touchdown to 1 loaded)");
  }
  return 0;
}

/* mu and tau_max over the robot's. */
static int parse_limits(json_t *root, hf_robot *rb, char *err, size_t err_len)
{
  json_t *v;
  if ((v = json_object_get(root, "mu"))) {
    if (get_number(v, &rb->mu) != 0 || rb->mu <= 0.0)
      BAD("mu: expected a number > 0");
  }
  if ((v = json_object_get(root, "tau_max"))) {
    double t[3];
    if (get_vector(v, t, 3, "tau_max", err, err_len) != 0)
      return -1;
    for (int i = 0; i < 3; i++) {
      if (t[i] <= 0.0)
        BAD("tau_max[%d]: must be > 0", i);
      for (int j = 0; j < HF_LEGS; j++)
        rb->leg[j].tau_max[i] = t[i];
    }
  }
  return 0;
}

/* method, weights, pyramid and fz_max over the robot's (and the default
 * method, auto). */
static int parse_method(json_t *root, pj_request *req, char *err, size_t err_len)
{
  hf_robot *rb = &req->robot;
  json_t *v;
  if ((v = json_object_get(root, "method"))) {
    const char *s = json_string_value(v);
    if (s && strcmp(s, "reduced") == 0) req->method = HF_METHOD_REDUCED;
    else if (s && strcmp(s, "qp") == 0) req->method = HF_METHOD_QP;
    else if (s && strcmp(s, "auto") == 0) req->method = HF_METHOD_AUTO;
    else if (s && strcmp(s, "pinv") == 0) req->method = HF_METHOD_PINV;
    else BAD("method: expected \"reduced\", \"qp\", \"auto\" or \"pinv\" (a baseline)");
  }
  if ((v = json_object_get(root, "weights"))) {
    const char *s = json_string_value(v);
    if (s && strcmp(s, "identity") == 0) rb->weights = HF_WEIGHTS_IDENTITY;
    else if (s && strcmp(s, "torque") == 0) rb->weights = HF_WEIGHTS_TORQUE;
    else BAD("weights: expected \"identity\" or \"torque\"");
  }
  if ((v = json_object_get(root, "pyramid"))) {
    if (!json_is_integer(v) || json_integer_value(v) < HF_MIN_FACETS || json_integer_value(v) > HF_MAX_FACETS)
      BAD("pyramid: expected an integer number of facets, %d..%d", HF_MIN_FACETS, HF_MAX_FACETS);
    rb->pyramid_facets = (int)json_integer_value(v);
  }
  if ((v = json_object_get(root, "friction"))) {
    const char *s = json_string_value(v);
    if (s && strcmp(s, "cone") == 0) rb->friction = HF_FRICTION_CONE;
    else if (s && strcmp(s, "pyramid") == 0) rb->friction = HF_FRICTION_PYRAMID;
    else BAD("friction: expected \"cone\" or \"pyramid\" (the fixed pyramid of `pyramid` facets)");
  }
  if ((v = json_object_get(root, "fz_max"))) {
    if (json_is_null(v))
      rb->fz_max = 0.0;
    else if (get_number(v, &rb->fz_max) != 0 || rb->fz_max <= 0.0)
      BAD("fz_max: expected a number > 0, or null for none");
  }
  return 0;
}

int PJ_Parse(const char *text, size_t len, const hf_robot *base, pj_request *req, char *err,
             size_t err_len)
{
  int rc = -1;
  json_error_t jerr;
  json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &jerr);
  memset(req, 0, sizeof *req);
  req->robot = *base;
  req->method = HF_METHOD_AUTO;
  if (!root)
    FAIL("JSON: %s (column %d)", jerr.text, jerr.column);
  if (!json_is_object(root))
    FAIL("expected a JSON object");
  int unloading;
  if (check_keys(root, err, err_len) == 0 && parse_stance(root, &req->problem, &unloading, err, err_len) == 0 &&
      parse_contacts(root, &req->problem, unloading, err, err_len) == 0 &&
      parse_limits(root, &req->robot, err, err_len) == 0 && parse_method(root, req, err, err_len) == 0)
    rc = 0;
out:
  json_decref(root);
  return rc;
}

/* 6 x 3 as nested arrays; NULL if any value cannot be written (jansson
 * refuses NaN and Inf: the line then fails loudly instead of losing a row). */
static json_t *matrix_json(const double (*m)[3])
{
  json_t *a = json_array();
  for (int j = 0; a && j < HF_LEGS; j++) {
    json_t *row = json_pack("[fff]", m[j][0], m[j][1], m[j][2]);
    if (!row || json_array_append_new(a, row) != 0) {
      json_decref(a);
      a = NULL;
    }
  }
  return a;
}

/* Sets key to value, taking ownership; -1 if value is NULL (a failed pack). */
static int set_new(json_t *o, const char *key, json_t *value)
{
  return value ? json_object_set_new(o, key, value) : -1;
}

static int dump(json_t *o, char *buf, size_t len)
{
  const size_t need = json_dumpb(o, buf, len, JSON_COMPACT | JSON_REAL_PRECISION(17));
  json_decref(o);
  if (need == 0 || need >= len)
    return -1;
  buf[need] = '\0';
  return (int)need;
}

/* The certificate as {"checked", "ok", "primal", ..., "tolerance": {...},
 * "active"[, "qp_distance", "qp_objective_gap"]}. */
static json_t *certificate_json(const fd_certificate *c)
{
  static const char *const names[FD_KKT_CONDITIONS] = {"primal", "dual", "complementarity", "stationarity"};
  json_t *o = json_object(), *tol = json_object();
  int bad = !o || !tol;
  bad |= set_new(o, "checked", json_boolean(c->checked));
  bad |= set_new(o, "ok", json_boolean(c->checked && c->ok));
  for (int k = 0; k < FD_KKT_CONDITIONS; k++) {
    bad |= set_new(o, names[k], json_real(c->kkt[k]));
    bad |= set_new(tol, names[k], json_real(c->tol[k]));
  }
  bad |= set_new(o, "tolerance", tol);
  tol = NULL;
  bad |= set_new(o, "active", json_integer(c->active));
  if (c->qp_compared) {
    bad |= set_new(o, "qp_distance", json_real(c->qp_distance));
    bad |= set_new(o, "qp_objective_gap", json_real(c->qp_objective_gap));
  }
  json_decref(tol);
  if (bad) {
    json_decref(o);
    return NULL;
  }
  return o;
}

static json_t *vector_json(const double *v, int n)
{
  json_t *a = json_array();
  for (int i = 0; a && i < n; i++)
    if (json_array_append_new(a, json_real(v[i])) != 0) {
      json_decref(a);
      return NULL;
    }
  return a;
}

/* rows x cols, element (r, c) at m[r * rs + c * cs], as rows of arrays. */
static json_t *rows_json(const double *m, int rows, int cols, int rs, int cs)
{
  json_t *a = json_array();
  for (int r = 0; a && r < rows; r++) {
    double row[QP_MAX_N];
    for (int c = 0; c < cols; c++)
      row[c] = m[r * rs + c * cs];
    if (json_array_append_new(a, vector_json(row, cols)) != 0) {
      json_decref(a);
      return NULL;
    }
  }
  return a;
}

/* The QP's rows of friction (friction != 0) or the others, dense over n:
 * a[m][n] x <= b[m]; m. */
static int dense_rows(const fd_qp_view *v, int friction, double a[QP_MAX_INEQ][QP_MAX_N],
                      double b[QP_MAX_INEQ])
{
  const qp_row *rows = v->rows;
  int m = 0;
  for (int r = 0; r < v->nineq; r++) {
    if ((v->refs[r].cls == FD_C_FRICTION) != (friction != 0))
      continue;
    for (int i = 0; i < v->n; i++) {
      const int c = i - 3 * rows[r].block;
      a[m][i] = c >= 0 && c < 3 ? rows[r].a[c] : 0.0;
    }
    b[m++] = rows[r].ub;
  }
  return m;
}

/* The QP the solver was given (FD_LastQP): objective H, f; equilibrium
 * A_eq, b_eq; its rows other than friction A_in x <= b_in and its
 * friction rows A_fr x <= b_fr (the pyramid's facets, or the cone's as
 * refined for this answer), dense; each stance foot's normal and the
 * robot's mu; our answer x over the stance legs. The format of
 * tests/reference/check_cone.py. */
static json_t *qp_json(const fd_qp_view *v, const fd_problem *pb, const fd_result *res, double mu)
{
  const int n = v->n;
  double ain[QP_MAX_INEQ][QP_MAX_N], afr[QP_MAX_INEQ][QP_MAX_N], bin[QP_MAX_INEQ], bfr[QP_MAX_INEQ];
  double x[QP_MAX_N], normals[HF_LEGS][3];
  const int m = dense_rows(v, 0, ain, bin), mf = dense_rows(v, 1, afr, bfr);
  int a = 0;
  for (int j = 0; j < HF_LEGS && a < n / 3; j++)
    if (pb->mode[j] == HF_MODE_STANCE || pb->mode[j] == HF_MODE_LOADING) {
      memcpy(normals[a], pb->normals[j], sizeof normals[a]);
      memcpy(&x[3 * a++], res->forces[j], sizeof(double) * 3);
    }
  return json_pack("{s:i, s:f, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o}", "n", n, "mu", mu, "H",
                   rows_json(v->H, n, n, 1, n), "f", vector_json(v->g, n), "A_eq",
                   rows_json(v->aeq, v->meq, n, n, 1), "b_eq", vector_json(v->beq, v->meq), "A_in",
                   rows_json(&ain[0][0], m, n, QP_MAX_N, 1), "b_in", vector_json(bin, m), "A_fr",
                   rows_json(&afr[0][0], mf, n, QP_MAX_N, 1), "b_fr", vector_json(bfr, mf), "normals",
                   rows_json(&normals[0][0], a, 3, 3, 1), "x", vector_json(x, 3 * a));
}

int PJ_FormatResult(const fd_result *res, const char *reason, long long solve_ns, char *buf,
                    size_t len)
{
  return PJ_FormatResultQP(res, reason, solve_ns, NULL, NULL, 0.0, buf, len);
}

int PJ_FormatResultQP(const fd_result *res, const char *reason, long long solve_ns, const fd_qp_view *qp,
                      const fd_problem *pb, double mu, char *buf, size_t len)
{
  char why[256];
  if (!reason) {
    FD_DescribeResult(res, why, sizeof why);
    reason = why;
  }
  json_t *o = json_object();
  if (!o)
    return -1;
  int bad = 0;
  bad |= set_new(o, "status", json_string(FD_StatusName(res->status)));
  bad |= set_new(o, "reason", json_string(reason));
  bad |= set_new(o, "method", json_string(ROB_MethodName(res->method)));
  bad |= set_new(o, "forces", matrix_json(res->forces));
  bad |= set_new(o, "joints", matrix_json(res->joints));
  bad |= set_new(o, "torques", matrix_json(res->torques));
  bad |= set_new(o, "objective", json_real(res->objective));
  bad |= set_new(o, "residual", json_real(res->residual));
  bad |= set_new(o, "solve_ns", json_integer(solve_ns));
  bad |= set_new(o, "certificate", certificate_json(&res->cert));
  bad |= set_new(o, "stage_ns", json_pack("{s:I, s:I, s:I, s:I}", "kinematics",
                                          (json_int_t)res->stage_ns[FD_STAGE_KINEMATICS], "assembly",
                                          (json_int_t)res->stage_ns[FD_STAGE_ASSEMBLY], "solve",
                                          (json_int_t)res->stage_ns[FD_STAGE_SOLVE], "certificate",
                                          (json_int_t)res->stage_ns[FD_STAGE_CERTIFICATE]));
  json_t *legs = json_array();
  for (int j = 0; legs && j < HF_LEGS; j++)
    if (json_array_append_new(legs, json_string(KIN_StatusName(res->kin[j]))) != 0)
      bad = -1;
  bad |= set_new(o, "leg_kinematics", legs);
  if (res->method == HF_METHOD_REDUCED && res->status == FD_OK) {
    bad |= set_new(o, "k", json_real(res->k));
    bad |= set_new(o, "mu_star", json_real(res->mu_star));
  }
  if (res->method == HF_METHOD_QP)
    bad |= set_new(o, "qp_iterations", json_integer(res->qp_iterations));
  if (qp && pb)
    bad |= set_new(o, "qp", qp_json(qp, pb, res, mu));
  if (bad) {
    json_decref(o);
    return -1;
  }
  return dump(o, buf, len);
}

int PJ_FormatInvalid(const char *reason, char *buf, size_t len)
{
  fd_result res;
  memset(&res, 0, sizeof res);
  res.status = FD_INVALID;
  res.method = HF_METHOD_AUTO;
  for (int j = 0; j < HF_LEGS; j++) {
    res.joints[j][2] = HF_PI / 2;
    res.kin[j] = KIN_NOT_RUN;
  }
  return PJ_FormatResult(&res, reason, 0, buf, len);
}
