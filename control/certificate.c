/* certificate.c: the KKT conditions of a force distribution, from the
 * problem and the answer alone (see certificate.h). */
#include "control/certificate.h"

#include <math.h>
#include <string.h>

#include "control/linalg.h"

static inline double max2(double a, double b) { return a > b ? a : b; }

/* What one unknown of the stationarity rows is. */
typedef enum {
  COL_EQ,        /* an equality row's multiplier y_e (free) */
  COL_ROW,       /* an active row's m_i >= 0 */
  COL_FACET,     /* an active pyramid facet's multiplier >= 0 */
  COL_WEDGE,     /* z_a along an edge of its wedge about the cone's normal (>= 0) */
  COL_APEX       /* a component of z_a at the apex (free) */
} col_kind;

/* A multiplier that must not be negative (the others are free). */
static int signed_kind(col_kind k) { return k == COL_ROW || k == COL_FACET || k == COL_WEDGE; }

/* z_a judged whole against K_a* (a cone's foot, the apex). */
static int foot_kind(col_kind k) { return k == COL_WEDGE || k == COL_APEX; }

#define MAX_ROWS (3 * HF_LEGS)
#define MAX_COLS LA_MAX_N
/* The Gram matrix's ridge, relative to its largest diagonal entry: makes it
 * positive definite where the multipliers are not unique (the reduced
 * method's 9 equality rows have rank 8), choosing among them as the least
 * norm would, and moves a unique solution by about this much. */
#define GRAM_RIDGE 1e-12

typedef struct {
  int rows;                               /* 3 legs */
  int cols;
  double m[MAX_COLS][MAX_ROWS];           /* column-major: m[c] is column c */
  col_kind kind[MAX_COLS];
  int foot[MAX_COLS];                  /* COL_FACET, COL_FOOT: which */
  double slack[MAX_COLS];              /* COL_ROW, COL_FACET: the constraint's, N */
} columns;

/* Where one foot's friction stands at its force. */
typedef struct {
  int apex;          /* the foot carries nothing: z_a free, judged against K* */
  int cone;          /* on the cone's boundary band: z_a in f_a's orthogonal plane */
  int facets;        /* on a pyramid: 0 (inside), 1 (a facet) or 2 (an edge) */
  int facet[2];
  double slack[2];   /* the facets' slacks, N */
} foot_friction;

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* v in the foot's ground frame (rows t1, t2, n), and back. */
static void to_ground(const double rg[3][3], const double v[3], double g[3])
{
  for (int i = 0; i < 3; i++)
    g[i] = dot3(rg[i], v);
}
static void to_body(const double rg[3][3], const double g[3], double v[3])
{
  for (int i = 0; i < 3; i++)
    v[i] = rg[0][i] * g[0] + rg[1][i] * g[1] + rg[2][i] * g[2];
}

/* The pyramid's facets as unit rows in the ground frame (a . f <= 0,
 * facet k's normal at 2 pi k / N) and its vertex rays as unit vectors
 * (ray k between facets k and k + 1), turned by a rotation of one facet at
 * a time (two sincos for the lot, not three a facet). */
typedef struct {
  int facets;
  double row[32][3], ray[32][3];
} pyramid;

static void pyramid_of(const cert_problem *pb, pyramid *py)
{
  py->facets = pb->friction == CERT_PYRAMID ? pb->facets : 0;
  if (!py->facets)
    return;
  const int n = py->facets;
  const double mu = pb->mu, apothem = mu * cos(HF_PI / n);
  const double rl = sqrt(1.0 + apothem * apothem), vl = sqrt(1.0 + mu * mu);
  const double c = cos(2.0 * HF_PI / n), sn = sin(2.0 * HF_PI / n);
  double fc = 1.0, fs = 0.0, vc = cos(HF_PI / n), vs = sin(HF_PI / n);
  for (int k = 0; k < n; k++) {
    py->row[k][0] = fc / rl;
    py->row[k][1] = fs / rl;
    py->row[k][2] = -apothem / rl;
    py->ray[k][0] = mu * vc / vl;
    py->ray[k][1] = mu * vs / vl;
    py->ray[k][2] = 1.0 / vl;
    const double f2 = fc * c - fs * sn, v2 = vc * c - vs * sn;
    fs = fs * c + fc * sn;
    fc = f2;
    vs = vs * c + vc * sn;
    vc = v2;
  }
}

/* Foot a's friction at its force: where it stands (into *ff) and how far
 * outside the cone or pyramid it is (N, returned). */
static double friction_at(const cert_problem *pb, const pyramid *py, int a, double act, foot_friction *ff)
{
  double g[3];
  to_ground(pb->ground[a], pb->f[a], g);
  memset(ff, 0, sizeof *ff);
  if (pb->friction == CERT_ROWS)
    return 0.0;
  const double ft = sqrt(g[0] * g[0] + g[1] * g[1]), mu = pb->mu;
  ff->apex = sqrt(ft * ft + g[2] * g[2]) <= act;
  if (pb->friction == CERT_CONE) {
    const double slack = (mu * g[2] - ft) / sqrt(1.0 + mu * mu);   /* its distance, N */
    ff->cone = !ff->apex && ft >= FC_FINE_COS * mu * g[2] - act;
    return max2(-slack, 0.0);
  }
  double worst = 0.0;
  for (int k = 0; k < pb->facets; k++) {
    const double s = -dot3(py->row[k], g);
    worst = max2(worst, -s);
    if (ff->apex || s > act)
      continue;
    if (ff->facets == 2) {   /* three facets at once: the apex, to rounding */
      ff->apex = 1;
      continue;
    }
    ff->facet[ff->facets] = k;
    ff->slack[ff->facets++] = max2(s, 0.0);
  }
  if (ff->apex)
    ff->facets = 0;
  return worst;
}

/* How far z (body frame, foot a) is outside the dual cone K_a*, in the
 * stationarity rows' units. */
static double dual_cone_violation(const cert_problem *pb, const pyramid *py, int a, const double z[3])
{
  double g[3];
  to_ground(pb->ground[a], z, g);
  const double mu = pb->mu;
  if (pb->friction == CERT_CONE)   /* K* = {mu |z_t| <= z_n} */
    return max2(mu * sqrt(g[0] * g[0] + g[1] * g[1]) - g[2], 0.0) / sqrt(1.0 + mu * mu);
  double worst = 0.0;              /* K* = {z . e_k >= 0 for every vertex ray} */
  for (int k = 0; k < py->facets; k++)
    worst = max2(worst, -dot3(g, py->ray[k]));
  return worst;
}

/* A new zero column; its index, or -1 when the solve takes no more. */
static int add_column(columns *cs, col_kind kind, int foot, double slack)
{
  if (cs->cols >= MAX_COLS)
    return -1;
  const int c = cs->cols++;
  memset(cs->m[c], 0, sizeof cs->m[c]);
  cs->kind[c] = kind;
  cs->foot[c] = foot;
  cs->slack[c] = slack;
  return c;
}

/* Column -d (z_a = u d enters the rows as -z_a) on foot a's rows. */
static int add_direction(columns *cs, col_kind kind, int a, double slack, const double d[3])
{
  const int c = add_column(cs, kind, a, slack);
  for (int k = 0; c >= 0 && k < 3; k++)
    cs->m[c][3 * a + k] = -d[k];
  return c;
}

/* Foot a's friction unknowns: a pyramid's active facets (>= 0); on the
 * cone's boundary band, z_a in the plane orthogonal to f_a (so that z_a .
 * f_a = 0), within the wedge of CERT_CONE_TURN about the cone's normal
 * there (its two edges, >= 0); at the apex, z_a whole. 0, or -1 when the
 * solve takes no more columns. */
static int friction_columns(const cert_problem *pb, const pyramid *py, int a, const foot_friction *ff, columns *cs)
{
  const double (*rg)[3] = (const double (*)[3])pb->ground[a];
  for (int k = 0; k < ff->facets; k++) {
    const double *row = py->row[ff->facet[k]];
    const double n[3] = {-row[0], -row[1], -row[2]};
    double d[3];
    to_body(rg, n, d);
    if (add_direction(cs, COL_FACET, a, ff->slack[k], d) < 0)
      return -1;
  }
  if (ff->apex) {
    for (int k = 0; k < 3; k++) {
      const double e[3] = {k == 0, k == 1, k == 2};
      if (add_direction(cs, COL_APEX, a, 0.0, e) < 0)
        return -1;
    }
  }
  if (!ff->cone)
    return 0;
  double g[3];
  to_ground(rg, pb->f[a], g);
  const double ft = sqrt(g[0] * g[0] + g[1] * g[1]), fl = sqrt(ft * ft + g[2] * g[2]);
  /* turn: the tangent of the circle f_t traces; normal: orthogonal to it
   * and to f, towards +n (the cone's inward normal when f is on the cone) */
  const double turn[3] = {-g[1] / ft, g[0] / ft, 0.0};
  const double normal[3] = {-g[0] * g[2] / ft / fl, -g[1] * g[2] / ft / fl, ft / fl};
  const double len = sqrt(1.0 + CERT_CONE_TURN * CERT_CONE_TURN);
  for (int side = -1; side <= 1; side += 2) {
    double edge[3], d[3];
    for (int k = 0; k < 3; k++)
      edge[k] = (normal[k] + side * CERT_CONE_TURN * turn[k]) / len;
    to_body(rg, edge, d);
    if (add_direction(cs, COL_WEDGE, a, 0.0, d) < 0)
      return -1;
  }
  return 0;
}

/* The primal residual and the unknowns: equilibrium (y), every active row
 * (m_i, its unit normal), every foot's active friction. Returns the primal
 * residual, or -1 when there are more unknowns than the solve takes. */
static double primal_and_columns(const cert_problem *pb, const pyramid *py, double fs, columns *cs,
                                 foot_friction ff[HF_LEGS])
{
  const int n = 3 * pb->legs;
  const double act = CERT_ACTIVE_REL * fs;
  double bmax = 0.0, eq = 0.0, viol = 0.0;
  cs->cols = 0;
  cs->rows = n;
  for (int e = 0; e < pb->meq; e++) {
    double v = -pb->beq[e];
    for (int c = 0; c < n; c++)
      v += pb->aeq[e][c] * pb->f[c / 3][c % 3];
    eq = max2(eq, fabs(v));
    bmax = max2(bmax, fabs(pb->beq[e]));
    const int col = add_column(cs, COL_EQ, -1, 0.0);
    if (col < 0)
      return -1.0;
    for (int c = 0; c < n; c++)
      cs->m[col][c] = -pb->aeq[e][c];
  }
  for (int i = 0; i < pb->nrows; i++) {
    const cert_row *r = &pb->rows[i];
    const double len = sqrt(dot3(r->a, r->a));
    if (!(len > 0.0))
      continue;   /* 0 . f <= ub: no direction (a negative ub is a model error ROB_Validate stops) */
    const double slack = (r->ub - dot3(r->a, pb->f[r->block])) / len;
    viol = max2(viol, -slack);
    if (slack > act)
      continue;
    const double d[3] = {-r->a[0] / len, -r->a[1] / len, -r->a[2] / len};   /* the rows take +m_i r_i */
    if (add_direction(cs, COL_ROW, r->block, max2(slack, 0.0), d) < 0)
      return -1.0;
  }
  for (int a = 0; a < pb->legs; a++) {
    viol = max2(viol, friction_at(pb, py, a, act, &ff[a]));
    if (friction_columns(pb, py, a, &ff[a], cs) != 0)
      return -1.0;
  }
  return max2(eq / (1.0 + bmax), viol / fs);
}

static int finite_problem(const cert_problem *pb)
{
  if (pb->legs < 1 || pb->legs > HF_LEGS || pb->meq < 0 || pb->meq > CERT_MAX_EQ || pb->nrows < 0 ||
      pb->nrows > CERT_MAX_ROWS || !(pb->mu > 0.0 && isfinite(pb->mu)) ||
      (pb->friction == CERT_PYRAMID && (pb->facets < 3 || pb->facets > 32)))
    return 0;
  double sum = 0.0;
  for (int a = 0; a < pb->legs; a++)
    for (int r = 0; r < 3; r++)
      sum += pb->f[a][r] + pb->p[a][r] + dot3(pb->q[a][r], pb->q[a][r]) + dot3(pb->ground[a][r], pb->ground[a][r]);
  for (int e = 0; e < pb->meq; e++) {
    sum += pb->beq[e];
    for (int c = 0; c < 3 * pb->legs; c++)
      sum += pb->aeq[e][c];
  }
  for (int i = 0; i < pb->nrows; i++) {
    if (pb->rows[i].block < 0 || pb->rows[i].block >= pb->legs)
      return 0;
    sum += dot3(pb->rows[i].a, pb->rows[i].a) + pb->rows[i].ub;
  }
  return isfinite(sum);
}

/* Dual and complementarity residuals of the multipliers u (unscaled):
 * signs of the rows' and facets' multipliers, each foot's z_a against K_a*
 * and f_a (relative to g, or to |z_a| where larger). */
static void judge_multipliers(const cert_problem *pb, const pyramid *py, const columns *cs, const double *u, double g,
                              double *dual, double *comp)
{
  double z[HF_LEGS][3];
  memset(z, 0, sizeof z);
  *dual = *comp = 0.0;
  for (int c = 0; c < cs->cols; c++) {
    if (cs->kind[c] == COL_EQ)
      continue;
    const int a = cs->foot[c];
    for (int k = 0; k < 3 && cs->kind[c] != COL_ROW; k++)   /* z_a: its friction columns' */
      z[a][k] -= cs->m[c][3 * a + k] * u[c];
    if (signed_kind(cs->kind[c]))
      *dual = max2(*dual, -u[c]);
    if (cs->kind[c] == COL_ROW || cs->kind[c] == COL_FACET)
      *comp = max2(*comp, fabs(u[c]) * cs->slack[c]);
  }
  for (int a = 0; a < pb->legs; a++) {
    int whole = 0;
    for (int c = 0; c < cs->cols; c++)
      whole |= foot_kind(cs->kind[c]) && cs->foot[c] == a;
    if (!whole)
      continue;
    *dual = max2(*dual, dual_cone_violation(pb, py, a, z[a]) * g / max2(g, sqrt(dot3(z[a], z[a]))));
    *comp = max2(*comp, fabs(dot3(z[a], pb->f[a])));
  }
}

/* The normal equations of the stationarity rows: gram = M^T M (with its
 * ridge) and mtb = M^T b. A column other than an equality row's touches
 * its own foot's 3 rows only. */
static void normal_equations(const columns *cs, const double *b, double gram[MAX_COLS][MAX_COLS], double *mtb)
{
  double dmax = 0.0;
  for (int c = 0; c < cs->cols; c++) {
    const int lo = cs->kind[c] == COL_EQ ? 0 : 3 * cs->foot[c], hi = cs->kind[c] == COL_EQ ? cs->rows : lo + 3;
    mtb[c] = 0.0;
    for (int j = lo; j < hi; j++)
      mtb[c] += cs->m[c][j] * b[j];
    for (int d = 0; d <= c; d++) {
      int l = lo, h = hi;
      if (cs->kind[d] != COL_EQ) {   /* the rows both touch */
        l = l > 3 * cs->foot[d] ? l : 3 * cs->foot[d];
        h = h < 3 * cs->foot[d] + 3 ? h : 3 * cs->foot[d] + 3;
      }
      double v = 0.0;
      for (int j = l; j < h; j++)
        v += cs->m[c][j] * cs->m[d][j];
      gram[d][c] = gram[c][d] = v;
    }
    dmax = max2(dmax, gram[c][c]);
  }
  for (int c = 0; c < cs->cols; c++)
    gram[c][c] += GRAM_RIDGE * dmax;
}

/* The least-squares multipliers with the columns of `passive` only (the
 * others 0). 0, or -1 when the solve fails. */
static int solve_on(const columns *cs, double gram[MAX_COLS][MAX_COLS], const double *mtb,
                    const unsigned char *passive, double *u)
{
  double sub[MAX_COLS][MAX_COLS], rhs[MAX_COLS];
  int map[MAX_COLS], k = 0;
  for (int c = 0; c < cs->cols; c++)
    if (passive[c])
      map[k++] = c;
  for (int c = 0; c < cs->cols; c++)
    u[c] = 0.0;
  if (k == 0)
    return 0;
  for (int c = 0; c < k; c++) {   /* sub column-major, (r, c) at sub[c][r]: its lower triangle */
    rhs[c] = mtb[map[c]];
    for (int r = c; r < k; r++)
      sub[c][r] = gram[map[r]][map[c]];
  }
  if (LA_SolvePositive(k, &sub[0][0], MAX_COLS, rhs, rhs) != 0)
    return -1;
  for (int i = 0; i < k; i++)
    u[map[i]] = rhs[i];
  return 0;
}

/* The least-squares multipliers with the signed ones >= 0, where the plain
 * solution has a negative one (the multipliers are not unique: several
 * feet at their friction limit at once, say): Lawson and Hanson's NNLS
 * ("Solving Least Squares Problems", 1974, ch. 23) on the normal
 * equations, with the free columns always in its passive set. 0, or -1
 * when a solve fails. */
static int nonnegative_multipliers(const columns *cs, double gram[MAX_COLS][MAX_COLS], const double *mtb, double *u)
{
  unsigned char passive[MAX_COLS];
  double z[MAX_COLS];
  for (int c = 0; c < cs->cols; c++)
    passive[c] = !signed_kind(cs->kind[c]);
  if (solve_on(cs, gram, mtb, passive, u) != 0)
    return -1;
  double scale = 1.0;
  for (int c = 0; c < cs->cols; c++)
    scale = max2(scale, fabs(mtb[c]));
  for (int outer = 0; outer < 3 * MAX_COLS; outer++) {
    /* the signed column most along the residual joins: w = M^T (b - M u) */
    double best = 1e-12 * scale;
    int join = -1;
    for (int c = 0; c < cs->cols; c++) {
      if (passive[c])
        continue;
      double w = mtb[c];
      for (int d = 0; d < cs->cols; d++)
        w -= gram[c][d] * u[d];
      if (w > best) {
        best = w;
        join = c;
      }
    }
    if (join < 0)
      return 0;
    passive[join] = 1;
    for (int inner = 0; inner <= MAX_COLS; inner++) {
      if (solve_on(cs, gram, mtb, passive, z) != 0)
        return -1;
      double alpha = 1.0;
      int blocked = -1;
      for (int c = 0; c < cs->cols; c++)
        if (passive[c] && signed_kind(cs->kind[c]) && z[c] <= 0.0 && u[c] - z[c] > 0.0 &&
            u[c] / (u[c] - z[c]) < alpha) {
          alpha = u[c] / (u[c] - z[c]);
          blocked = c;
        }
      for (int c = 0; c < cs->cols; c++)
        u[c] += alpha * (z[c] - u[c]);
      if (blocked < 0 && (join < 0 || z[join] > 0.0))
        break;
      if (blocked < 0) {   /* the column that joined gives nothing: it leaves again */
        passive[join] = 0;
        u[join] = 0.0;
        return 0;
      }
      for (int c = 0; c < cs->cols; c++)
        if (passive[c] && signed_kind(cs->kind[c]) && u[c] <= 0.0) {
          passive[c] = 0;
          u[c] = 0.0;
        }
      join = -1;
    }
  }
  return 0;
}

static int fail(fd_certificate *cert)
{
  for (int k = 0; k < FD_KKT_CONDITIONS; k++)
    cert->kkt[k] = 1.0;
  cert->ok = 0;
  return 0;
}

int CERT_Check(const cert_problem *pb, fd_certificate *cert)
{
  memset(cert, 0, sizeof *cert);
  cert->checked = 1;
  for (int k = 0; k < FD_KKT_CONDITIONS; k++)
    cert->tol[k] = CERT_TOL;
  if (pb->friction == CERT_CONE)   /* see CERT_CONE_TURN */
    cert->tol[FD_KKT_DUAL] =
      pb->mu * (1.0 - FC_FINE_COS + 0.5 * CERT_CONE_TURN * CERT_CONE_TURN * sqrt(1.0 + CERT_CONE_TURN * CERT_CONE_TURN)) +
      CERT_TOL;
  if (!finite_problem(pb))
    return fail(cert);
  const int n = 3 * pb->legs;
  double fs = 0.0;
  for (int a = 0; a < pb->legs; a++)
    for (int r = 0; r < 3; r++)
      fs = max2(fs, fabs(pb->f[a][r]));
  fs += 1.0;
  columns cs;
  foot_friction ff[HF_LEGS];
  pyramid py;
  pyramid_of(pb, &py);
  const double primal = primal_and_columns(pb, &py, fs, &cs, ff);
  double grad[MAX_ROWS] = {0}, u[MAX_COLS];
  for (int a = 0; a < pb->legs; a++)
    for (int r = 0; r < 3; r++)   /* the objective's gradient Q f + p, to be met by -(the rest) */
      grad[3 * a + r] = dot3(pb->q[a][r], pb->f[a]) + pb->p[a][r];
  double rhs[MAX_ROWS] = {0};
  for (int j = 0; j < n; j++)
    rhs[j] = -grad[j];
  if (primal < 0.0)
    return fail(cert);
  double gram[MAX_COLS][MAX_COLS], mtb[MAX_COLS];
  unsigned char all[MAX_COLS];
  normal_equations(&cs, rhs, gram, mtb);
  memset(all, 1, sizeof all);
  if (solve_on(&cs, gram, mtb, all, u) != 0)
    return fail(cert);
  int negative = 0;
  for (int c = 0; c < cs.cols; c++)
    negative |= signed_kind(cs.kind[c]) && u[c] < 0.0;
  if (negative && nonnegative_multipliers(&cs, gram, mtb, u) != 0)
    return fail(cert);
  /* g: the largest term of the stationarity rows, their scale */
  double g = 0.0, stat = 0.0;
  for (int j = 0; j < n; j++) {
    double row = grad[j];
    g = max2(g, fabs(grad[j]));
    for (int c = 0; c < cs.cols; c++) {
      row += cs.m[c][j] * u[c];
      g = max2(g, fabs(cs.m[c][j] * u[c]));
    }
    stat = max2(stat, fabs(row));
  }
  g += 1.0;
  double dual, comp;
  judge_multipliers(pb, &py, &cs, u, g, &dual, &comp);
  cert->kkt[FD_KKT_PRIMAL] = primal;
  cert->kkt[FD_KKT_DUAL] = dual / g;
  cert->kkt[FD_KKT_COMPLEMENTARITY] = comp / (g * fs);
  cert->kkt[FD_KKT_STATIONARITY] = stat / g;
  cert->active = cs.cols - pb->meq;
  cert->ok = 1;
  for (int k = 0; k < FD_KKT_CONDITIONS; k++)
    cert->ok &= cert->kkt[k] <= cert->tol[k];
  return cert->ok;
}
