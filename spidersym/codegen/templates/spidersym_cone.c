/* The exact QP of spidersym_qp.c with two-dimensional second-order cones: a batch of QPs of one shape, each refined
 * by cuts until no cone is exceeded, each warm-started from the one before. The accelerated twin of
 * spidersym.backends.cone.cone_refined (the declared reference); it knows nothing of the statics: the program's rows and
 * cones come from spidersym.statics.program and pad_rows, written once in Python.
 *
 * A cone k of QP j is three rows (a1, a2, c) of nv numbers: the constraint |(a1 . x, a2 . x)| <= c . x. Its cut along
 * a unit direction (u1, u2) is the row c - u1 a1 - u2 a2 (normalised) >= 0, tangent to the cone along that direction.
 *
 * This file is a template of `spidersym codegen`, copied into every generated bundle as it stands (a prefix renames
 * the spidersym_ / SPIDERSYM_ identifiers). No allocation: the caller passes the work memory (spidersym_qp_cone_work
 * gives its size).
 */
#include <limits.h>
#include <math.h>
#include <stddef.h>

#include "spidersym.h"

long spidersym_qp_cone_work(int nv, int nc, int max_cuts) {
  long rows = (long)nc + max_cuts;
  if (nv < 1 || nc < 0 || max_cuts < 0 || rows > INT_MAX) return 0;
  return rows * nv + rows + nv + spidersym_qp_identity_work(nv, (int)rows);
}

static double cone_dot(const double *a, const double *b, int n) {
  double s = 0.0;
  int i;
  for (i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}

/* The cut of cone (a1, a2, c) along (u1, u2) into row (nv), normalised; its right-hand side is 0. */
static void cone_cut(const double *cone, int nv, double u1, double u2, double *row) {
  double s;
  int i;
  for (i = 0; i < nv; ++i) row[i] = cone[2 * nv + i] - u1 * cone[i] - u2 * cone[nv + i];
  s = sqrt(cone_dot(row, row, nv));
  if (s > 0.0)
    for (i = 0; i < nv; ++i) row[i] /= s;
}

/* Drop the guessed rows at or past rows (a cut the previous QP had and this one has not yet). */
static void cone_keep_guess(int *active, int rows) {
  int i, q = 0;
  for (i = 0; i < active[0]; ++i)
    if (active[2 + i] >= 0 && active[2 + i] < rows) active[2 + q++] = active[2 + i];
  active[0] = q;
}

/* One QP j: its rows and the carried cuts into A, b; solved and refined; status and rounds written. */
static int cone_one(int nv, int nc, int meq, const double *C, const double *b, const double *d, int ncones,
                    const double *cones, double tol, int max_rounds, int max_cuts, double *work, int *active,
                    double *dirs, double *x, int *status, int *rounds) {
  double *A = work, *bb = work + (long)(nc + max_cuts) * nv, *qpw = bb + nc + max_cuts;
  long n_qp = spidersym_qp_identity_work(nv, nc + max_cuts), i;
  int rows = nc, k, r, rc;
  for (i = 0; i < (long)nc * nv; ++i) A[i] = C[i];
  for (i = 0; i < nc; ++i) bb[i] = b[i];
  for (k = 0; k < ncones && rows < nc + max_cuts; ++k) /* the previous QP's last cut of each cone */
    if (dirs[2 * k] != 0.0 || dirs[2 * k + 1] != 0.0) {
      cone_cut(cones + 3L * k * nv, nv, dirs[2 * k], dirs[2 * k + 1], A + (long)rows * nv);
      bb[rows++] = 0.0;
    }
  for (r = 0; r < max_rounds; ++r) {
    int added = 0;
    cone_keep_guess(active, rows);
    rc = spidersym_qp_identity_warm(nv, rows, meq, A, bb, d, qpw, n_qp, x, active);
    *rounds = r + 1;
    if (rc == SPIDERSYM_EINFEASIBLE) {
      *status = rc;
      active[0] = 0;
      return SPIDERSYM_OK;
    }
    if (rc != SPIDERSYM_OK) return rc;
    for (k = 0; k < ncones; ++k) {
      const double *cone = cones + 3L * k * nv;
      double v1 = cone_dot(cone, x, nv), v2 = cone_dot(cone + nv, x, nv), t = hypot(v1, v2);
      if (t > 0.0 && t - cone_dot(cone + 2 * nv, x, nv) > tol * (t > 1.0 ? t : 1.0)) {
        if (rows >= nc + max_cuts) return SPIDERSYM_EINTERNAL; /* (more cuts than room: not converging) */
        dirs[2 * k] = v1 / t;
        dirs[2 * k + 1] = v2 / t;
        cone_cut(cone, nv, dirs[2 * k], dirs[2 * k + 1], A + (long)rows * nv);
        bb[rows++] = 0.0;
        added = 1;
      }
    }
    if (!added) {
      *status = SPIDERSYM_OK;
      return SPIDERSYM_OK;
    }
  }
  return SPIDERSYM_EINTERNAL; /* (no convergence in max_rounds) */
}

long spidersym_qp_cone_batch(long m, int nv, int nc, int meq, const double *C, const double *b, const double *d,
                             int ncones, const double *cones, double tol, int max_rounds, int max_cuts, double *work,
                             long n_work, int *active, double *dirs, double *x, int *status, int *rounds) {
  long j, solved = 0;
  if (m < 0 || nv < 1 || nc < meq || meq < 0 || ncones < 0 || max_rounds < 1 || max_cuts < 0 || !(tol > 0.0))
    return SPIDERSYM_EBADARG;
  if (!C || !b || !d || (ncones && !cones) || !work || !active || !dirs || !x || !status || !rounds)
    return SPIDERSYM_EBADARG;
  if (spidersym_qp_cone_work(nv, nc, max_cuts) == 0 || n_work < spidersym_qp_cone_work(nv, nc, max_cuts) || active[0] < 0 ||
      active[0] > nv)
    return SPIDERSYM_EBADARG;
  for (j = 0; j < m; ++j) {
    int rc = cone_one(nv, nc, meq, C + j * (long)nc * nv, b + j * (long)nc, d, ncones,
                      ncones ? cones + j * 3L * ncones * nv : NULL,
                      tol, max_rounds, max_cuts, work, active, dirs, x + j * (long)nv, status + j, rounds + j);
    if (rc != SPIDERSYM_OK) return rc;
    solved += status[j] == SPIDERSYM_OK;
  }
  return solved;
}
