/* A small exact QP solver: minimise 1/2 |x|^2 - d^T x subject to C^T x = b (the first meq columns) and
 * C^T x >= b (the rest), for the statics of spidersym (the contact-force distribution of a stance).
 *
 * This file is a template of `spidersym codegen`, copied into every generated bundle as it stands (a prefix
 * renames the spidersym_ / SPIDERSYM_ identifiers). No allocation: the caller passes the work memory
 * (spidersym_qp_identity_work gives its size).
 *
 * The method is the dual active-set method of Goldfarb and Idnani (1983) for the identity Hessian: from the
 * unconstrained minimum d (or from a guessed active set's optimum that is dual feasible and holds every equality: a
 * warm start's dual start, see qp_guess) it adds violated constraints one at a time (equalities first), dropping an active
 * inequality where its multiplier would turn negative, and keeps the active normals in a QR factorisation (J
 * orthogonal, R upper triangular) updated by Givens rotations. It is exact in finitely many steps and reports
 * infeasibility. The equality rows are finally met to rounding by a least-norm correction.
 */
#include <math.h>
#include <stddef.h>

#include "spidersym.h"

#define QP_INF HUGE_VAL

/* Work memory of the solver for nv variables and nc constraints [doubles]: J, R, four vectors, two per-constraint
 * arrays. */
static long qp_work_size(int nv, int nc) { return 2L * nv * nv + 4L * nv + 2L * nc; }

static void givens(double a, double b, double *c, double *s) {
  double h = hypot(a, b);
  if (h == 0.0) {
    *c = 1.0;
    *s = 0.0;
  } else {
    *c = a / h;
    *s = b / h;
  }
}

/* Rotate columns i and j of the n x n column-major J by (c, s): J[:, i] = c J[:, i] + s J[:, j], J[:, j] = -s J[:, i] + c J[:, j]. */
static void rotate_cols(double *J, int n, int i, int j, double c, double s) {
  int r;
  for (r = 0; r < n; ++r) {
    double a = J[r + n * i], b = J[r + n * j];
    J[r + n * i] = c * a + s * b;
    J[r + n * j] = -s * a + c * b;
  }
}

static double dot_col(const double *C, int nv, int j, const double *x) {
  double s = 0.0;
  int i;
  for (i = 0; i < nv; ++i) s += C[i + (long)nv * j] * x[i];
  return s;
}

/* Drop the active constraint at position k of q: shift R's columns left, restore its triangle by Givens rotations
 * of rows (j, j + 1), applied to J's columns alike (J R stays the active normals). */
static void drop_active(double *J, double *R, double *u, int *active, int nv, int q, int k) {
  int i, j, jj;
  for (j = k; j < q - 1; ++j) {
    active[j] = active[j + 1];
    u[j] = u[j + 1];
    for (i = 0; i < nv; ++i) R[i + nv * j] = R[i + nv * (j + 1)];
  }
  for (j = k; j < q - 1; ++j) {
    double c, s;
    givens(R[j + nv * j], R[j + 1 + nv * j], &c, &s);
    for (jj = j; jj < q - 1; ++jj) {
      double a = R[j + nv * jj], b = R[j + 1 + nv * jj];
      R[j + nv * jj] = c * a + s * b;
      R[j + 1 + nv * jj] = -s * a + c * b;
    }
    rotate_cols(J, nv, j, j + 1, c, s);
  }
}

/* The most violated inequality not done (its slack below worst, the most negative): its index and slack, or -1. */
static int most_violated(int nv, int nc, int meq, const double *C, const double *b, const double *x, const double *done,
                         double worst, double *slack) {
  int j, p = -1;
  for (j = meq; j < nc; ++j) {
    double s;
    if (done[j] != 0.0) continue;
    s = dot_col(C, nv, j, x) - b[j];
    if (s < worst) {
      worst = s;
      p = j;
    }
  }
  *slack = worst;
  return p;
}

/* For the constraint normal n_p (times sign): dv = J^T n_p, the primal direction z (n_p projected onto the active
 * normals' null space) and the dual direction r = R^-1 dv[:q]; returns z . n_p = |J2^T n_p|^2. */
static double directions(int nv, int q, const double *J, const double *R, const double *np, double sign, double *dv,
                         double *z, double *r) {
  double zn = 0.0;
  int i, k;
  for (i = 0; i < nv; ++i) {
    double s = 0.0;
    for (k = 0; k < nv; ++k) s += J[k + nv * i] * np[k];
    dv[i] = sign * s;
  }
  for (i = 0; i < nv; ++i) {
    double s = 0.0;
    for (k = q; k < nv; ++k) s += J[i + nv * k] * dv[k];
    z[i] = s;
  }
  for (k = q; k < nv; ++k) zn += dv[k] * dv[k];
  for (i = q - 1; i >= 0; --i) {
    double s = dv[i];
    for (k = i + 1; k < q; ++k) s -= R[i + nv * k] * r[k];
    r[i] = s / R[i + nv * i];
  }
  return zn;
}

/* The constraint of dv = J^T n_p joins the q active ones: Givens rotations zero dv below row q (applied to J's
 * columns alike), and dv[:q + 1] becomes R's column q. */
static void add_active(double *J, double *R, double *dv, int nv, int q) {
  double c, s;
  int i;
  for (i = nv - 1; i > q; --i) {
    givens(dv[i - 1], dv[i], &c, &s);
    dv[i - 1] = c * dv[i - 1] + s * dv[i];
    dv[i] = 0.0;
    rotate_cols(J, nv, i - 1, i, c, s);
  }
  for (i = 0; i < nv; ++i) R[i + nv * q] = i <= q ? dv[i] : 0.0;
}

/* The dual active-set QP: minimise 1/2 |x|^2 - d^T x subject to C[:, j]^T x = b_j (j < meq) and >= b_j (the rest),
 * C column-major nv x nc with unit columns. From the unconstrained minimum (start NULL), or from the dual start of
 * qp_guess (its value 2): x its optimum with the rows start[0..n_start) held, their multipliers at work + 2 nv^2.
 * Returns OK with x, or SPIDERSYM_EINFEASIBLE. */
static int qp_identity(int nv, int nc, int meq, const double *C, const double *b, const double *d, double *x,
                       double *work, int *active, int *n_active, const int *start, int n_start) {
  double *J = work, *R = J + (long)nv * nv, *dv = R + (long)nv * nv, *z = dv + nv, *r = z + nv, *u = r + nv;
  double *sgn = u + nv, *done = sgn + nc;
  int q = 0, next_eq = 0, i, j, it, max_it = 10 * (nc + nv) + 100;
  const double tol = 1e-11;
  for (i = 0; i < n_start; ++i) u[i] = dv[i]; /* (a dual start's multipliers, left by qp_guess where dv is) */
  for (i = 0; i < nv; ++i) {
    if (!start) x[i] = d[i];
    for (j = 0; j < nv; ++j) J[i + nv * j] = i == j ? 1.0 : 0.0;
  }
  for (j = 0; j < nc; ++j) {
    sgn[j] = 1.0;
    done[j] = 0.0; /* 1 for active constraints and for equalities met without being independent */
  }
  if (start) { /* a dual start: x the optimum with the rows start[0..n) held, their multipliers u (qp_guess) */
    for (i = 0; i < n_start; ++i) {
      int k;
      for (k = 0; k < nv; ++k) dv[k] = dot_col(J, nv, k, C + (long)nv * start[i]);
      add_active(J, R, dv, nv, q);
      active[q++] = start[i];
      done[start[i]] = 1.0;
    }
    for (j = 0; j < meq; ++j) done[j] = 1.0; /* (the equalities not held are met: qp_guess checked them) */
    next_eq = meq;
  }
  for (it = 0; it < max_it; ++it) {
    int p = -1;
    double sp = 0.0, xnorm = 0.0, uplus = 0.0;
    for (i = 0; i < nv; ++i) xnorm = fmax(xnorm, fabs(x[i]));
    if (next_eq < meq) { /* the next equality, signed so that it is a violated inequality */
      p = next_eq++;
      sp = dot_col(C, nv, p, x) - b[p];
      sgn[p] = sp > 0.0 ? -1.0 : 1.0;
      sp *= sgn[p];
    } else if ((p = most_violated(nv, nc, meq, C, b, x, done, -tol * fmax(1.0, xnorm), &sp)) < 0) {
      *n_active = q;
      return SPIDERSYM_OK;
    }
    for (;;) { /* add p, dropping constraints on the way where a multiplier would turn negative */
      double t1 = QP_INF, t2 = QP_INF, t, zn = 0.0;
      int drop = -1;
      zn = directions(nv, q, J, R, C + (long)nv * p, sgn[p], dv, z, r);
      for (i = 0; i < q; ++i)
        if (active[i] >= meq && r[i] > 0.0 && u[i] / r[i] < t1) {
          t1 = u[i] / r[i];
          drop = i;
        }
      if (zn > 1e-24) t2 = -sp / zn;
      if (t2 == QP_INF && p < meq && fabs(sp) <= tol * fmax(1.0, xnorm)) {
        done[p] = 1.0; /* an equality dependent on the active ones and already met */
        break;
      }
      t = fmin(t1, t2);
      if (t == QP_INF) return SPIDERSYM_EINFEASIBLE;
      for (i = 0; i < q; ++i) u[i] -= t * r[i];
      uplus += t;
      if (t2 != QP_INF) {
        for (i = 0; i < nv; ++i) x[i] += t * z[i];
        sp += t * zn;
      }
      if (t == t2) { /* full step: p joins the active set */
        add_active(J, R, dv, nv, q);
        active[q] = p;
        u[q] = uplus;
        done[p] = 1.0;
        ++q;
        break;
      }
      done[active[drop]] = 0.0; /* partial step: the constraint whose multiplier reached zero leaves */
      drop_active(J, R, u, active, nv, q, drop);
      --q;
    }
  }
  return SPIDERSYM_EINTERNAL; /* (the iteration bound: not reached by a finite QP) */
}

long spidersym_qp_identity_work(int nv, int nc) {
  if (nv < 1 || nc < 0) return 0;
  return qp_work_size(nv, nc) + nv + 42L * nv + 36 + 6; /* + active indices, the polish's 6 x nv matrix and scratch */
}

/* Least-norm correction of x so that the first m <= 6 rows of C (unit columns) hold to rounding. */
static void polish(int nv, int m, const double *C, const double *b, double *x, double *A) {
  double res[6], y[6], M[36];
  int i, j, k;
  for (i = 0; i < m; ++i) {
    res[i] = b[i] - dot_col(C, nv, i, x);
    for (k = 0; k < nv; ++k) A[i + 6L * k] = C[k + (long)nv * i];
  }
  for (i = 0; i < m; ++i)
    for (j = 0; j < m; ++j) {
      double s = 0.0;
      for (k = 0; k < nv; ++k) s += A[i + 6L * k] * A[j + 6L * k];
      M[i + 6 * j] = s;
    }
  for (j = 0; j < m; ++j) { /* Cholesky of A A^T, then y = (A A^T)^-1 res */
    double s = M[j + 6 * j];
    for (k = 0; k < j; ++k) s -= M[j + 6 * k] * M[j + 6 * k];
    if (s <= 1e-14) return; /* (dependent rows: they are met as far as they can be) */
    M[j + 6 * j] = sqrt(s);
    for (i = j + 1; i < m; ++i) {
      double t = M[i + 6 * j];
      for (k = 0; k < j; ++k) t -= M[i + 6 * k] * M[j + 6 * k];
      M[i + 6 * j] = t / M[j + 6 * j];
    }
  }
  for (i = 0; i < m; ++i) {
    double t = res[i];
    for (k = 0; k < i; ++k) t -= M[i + 6 * k] * y[k];
    y[i] = t / M[i + 6 * i];
  }
  for (i = m - 1; i >= 0; --i) {
    double t = y[i];
    for (k = i + 1; k < m; ++k) t -= M[k + 6 * i] * y[k];
    y[i] = t / M[i + 6 * i];
  }
  for (k = 0; k < nv; ++k)
    for (i = 0; i < m; ++i) x[k] += A[i + 6L * k] * y[i];
}

/* The warm start: x, the optimum of the QP with the guessed active set guess[0..q) held as equalities, and its
 * multipliers (at work + 2 nv^2). Returns 1 where it is the QP's optimum -- every constraint met and every held row
 * active to the dual method's tolerance, every multiplier of a held inequality >= 0 -- and so the point the dual
 * method reaches from any start (the QP is strictly convex); 2 where it is a start of the dual method (held rows
 * active, multipliers >= 0, every equality among the held rows) that some inequality violates; else 0 (x then
 * unspecified). The normal equations of the held rows by Cholesky, then one step of refinement. */
static int qp_guess(int nv, int nc, int meq, const double *C, const double *b, const double *d, const int *guess, int q,
                    double *x, double *work) {
  double *M = work, *lam = work + 2L * nv * nv, *res = lam + nv, *del = res + nv, xnorm = 0.0;
  const double tol = 1e-11;
  int i, j, k, pass, violated = 0, held_eq = 0;
  if (q < 1 || q > nv) return 0;
  for (i = 0; i < q; ++i) {
    if (guess[i] < 0 || guess[i] >= nc) return 0;
    held_eq += guess[i] < meq;
  }
  for (j = 0; j < q; ++j) { /* M = L L^T (lower, in place) of the held rows' Gram matrix */
    for (i = j; i < q; ++i) {
      double s = dot_col(C, nv, guess[i], C + (long)nv * guess[j]);
      for (k = 0; k < j; ++k) s -= M[i + q * k] * M[j + q * k];
      if (i == j) {
        if (!(s > 1e-10)) return 0; /* (held rows dependent or nearly so: the dual method decides) */
        M[j + q * j] = sqrt(s);
      } else {
        M[i + q * j] = s / M[j + q * j];
      }
    }
  }
  for (i = 0; i < nv; ++i) x[i] = d[i];
  for (pass = 0; pass < 2; ++pass) { /* x = d + A^T lam with A x = b on the held rows; the second pass refines */
    for (i = 0; i < q; ++i) {
      double s = b[guess[i]] - dot_col(C, nv, guess[i], x);
      for (k = 0; k < i; ++k) s -= M[i + q * k] * del[k];
      del[i] = s / M[i + q * i];
    }
    for (i = q - 1; i >= 0; --i) {
      double s = del[i];
      for (k = i + 1; k < q; ++k) s -= M[k + q * i] * del[k];
      del[i] = s / M[i + q * i];
    }
    for (i = 0; i < q; ++i) {
      lam[i] = pass ? lam[i] + del[i] : del[i];
      for (k = 0; k < nv; ++k) x[k] += C[k + (long)nv * guess[i]] * del[i];
    }
  }
  for (i = 0; i < q; ++i)
    if (guess[i] >= meq && !(lam[i] >= 0.0)) return 0;
  for (k = 0; k < nv; ++k) xnorm = fmax(xnorm, fabs(x[k]));
  for (i = 0; i < q; ++i) { /* the held rows active to the tolerance (the solve's rounding is bounded, not assumed) */
    double s = dot_col(C, nv, guess[i], x) - b[guess[i]];
    if (!(fabs(s) <= tol * fmax(1.0, xnorm))) return 0;
  }
  for (j = 0; j < nc; ++j) {
    double s = dot_col(C, nv, j, x) - b[j];
    if (!((j < meq ? fabs(s) : -s) <= tol * fmax(1.0, xnorm))) {
      if (j < meq || !(s == s)) return 0; /* (an equality not met, or NaN) */
      violated = 1;
    }
  }
  if (violated && held_eq < meq) return 0; /* (an equality met here but not held may fail once the method moves x) */
  return violated ? 2 : 1;
}

static int qp_check(int nv, int nc, int meq, const double *C, const double *b, const double *d, const double *work,
                    long n_work, const double *x) {
  long j;
  if (nv < 1 || nc < 0 || meq < 0 || meq > 6 || meq > nc || !C || !b || !d || !work || !x) return SPIDERSYM_EBADARG;
  if (n_work < spidersym_qp_identity_work(nv, nc)) return SPIDERSYM_EBADARG;
  for (j = 0; j < (long)nv * nc; ++j)
    if (!isfinite(C[j])) return SPIDERSYM_EINPUT;
  for (j = 0; j < nc; ++j) {
    if (!isfinite(b[j])) return SPIDERSYM_EINPUT;
    if (fabs(sqrt(dot_col(C, nv, (int)j, C + (long)nv * j)) - 1.0) > 1e-9) return SPIDERSYM_EINPUT;
  }
  for (j = 0; j < nv; ++j)
    if (!isfinite(d[j])) return SPIDERSYM_EINPUT;
  return SPIDERSYM_OK;
}

/* The checked inputs' solution: the guess of active (active[0] indices at active + 2; 0: none) where it is the optimum,
 * else the dual method from the start; the optimum's active set written back (active[1] = 1 where the guess was it). */
static int qp_solve(int nv, int nc, int meq, const double *C, const double *b, const double *d, double *work, double *x,
                    int *active) {
  double *A = work + qp_work_size(nv, nc) + nv;
  int *set = (int *)(work + qp_work_size(nv, nc)), rc, q = 0, i;
  int guess = active ? qp_guess(nv, nc, meq, C, b, d, active + 2, active[0], x, work) : 0;
  if (guess == 1) {
    active[1] = 1;
  } else { /* the dual method, from the guess where it is a dual start (2), else from the unconstrained minimum */
    rc = qp_identity(nv, nc, meq, C, b, d, x, work, set, &q, guess == 2 ? active + 2 : NULL, guess == 2 ? active[0] : 0);
    if (active) {
      active[0] = rc == SPIDERSYM_OK ? q : 0;
      active[1] = 0;
      for (i = 0; i < active[0]; ++i) active[2 + i] = set[i];
    }
    if (rc != SPIDERSYM_OK) return rc;
  }
  polish(nv, meq, C, b, x, A);
  return SPIDERSYM_OK;
}

int spidersym_qp_identity(int nv, int nc, int meq, const double *C, const double *b, const double *d, double *work,
                          long n_work, double *x) {
  int rc = qp_check(nv, nc, meq, C, b, d, work, n_work, x);
  return rc == SPIDERSYM_OK ? qp_solve(nv, nc, meq, C, b, d, work, x, NULL) : rc;
}

int spidersym_qp_identity_warm(int nv, int nc, int meq, const double *C, const double *b, const double *d, double *work,
                               long n_work, double *x, int *active) {
  int rc = qp_check(nv, nc, meq, C, b, d, work, n_work, x);
  if (rc != SPIDERSYM_OK) return rc;
  if (!active || active[0] < 0 || active[0] > nv) return SPIDERSYM_EBADARG;
  return qp_solve(nv, nc, meq, C, b, d, work, x, active);
}
