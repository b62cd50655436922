/* One tick of spidersym.statics, fused: the robot's kinematics and gravity, the contact-force QP of a stance (its
 * equilibrium rows, each foot's pyramid of shear and friction, its pull-off limit, the load factor), solved by the
 * exact QP solver of spidersym_qp.c (warm-started from the previous tick's active set where given), each foot's
 * gauges and the joint torques; and a batch of such ticks for one set of stance legs.
 *
 * This file is a template of `spidersym codegen`, copied into every generated bundle as it stands (a prefix
 * renames the spidersym_ / SPIDERSYM_ identifiers). No allocation: the caller passes the work memory
 * (spidersym_statics_work gives its size).
 */
#include <math.h>
#include <stddef.h>

#include "spidersym.h"
#include "spidersym_internal.h"

#define STATICS_INF HUGE_VAL
/* Utilisations within this (relative) of the largest tie: spidersym.defaults.TIE (a test keeps the two equal). */
#define STATICS_TIE 1e-9

#define STATICS_PI 3.14159265358979323846

long spidersym_statics_work(int g, int facets) {
  long nv = 3L * g + 1, nc = 6 + (long)g * (facets + 1) + 1;
  if (g < 1 || facets < 3) return 0;
  return nv * nc + nc + 2 * nv + spidersym_qp_identity_work((int)nv, (int)nc) + 44L * SPIDERSYM_MAX_LEGS + 2L * facets;
}

/* The pyramid's facet directions u[2 k ..] = (cos, sin)(2 pi k / K). */
static void facet_directions(int K, double *u) {
  int k;
  for (k = 0; k < K; ++k) {
    double a = 2.0 * STATICS_PI * k / K;
    u[2 * k] = cos(a);
    u[2 * k + 1] = sin(a);
  }
}

/* The contact-force QP of spidersym.statics.qp (C column-major nv x nc, unit columns; b) for g feet at points (g x 3)
 * with contact frames (g rows of R_world_contact, row-major 3x3: columns t1, t2, n), caps (g x 3: pull-off, shear [N],
 * friction), the weight (3) [N] of norm W at com (3) [m], K facets of directions u. */
static void contact_rows(int g, int K, const double *u, const double *points, const double *frames, const double *caps,
                         const double *com, const double *weight, double W, double *C, double *b) {
  int nv = 3 * g + 1, nc = 6 + g * (K + 1) + 1, i, j, k, c;
  double L = 0.0, cK = cos(STATICS_PI / K), r[3 * SPIDERSYM_MAX_LEGS];
  for (i = 0; i < g; ++i) {
    double s = 0.0;
    for (j = 0; j < 3; ++j) s += (points[3 * i + j] - com[j]) * (points[3 * i + j] - com[j]);
    L = fmax(L, s);
  }
  L = fmax(sqrt(L), 1e-12);
  for (i = 0; i < 3 * g; ++i) r[i] = (points[i] - com[i % 3]) / L;
  for (c = 0; c < nv; ++c) { /* every entry written once (no zero fill: that would be a call of memset) */
    const double *ri = r + 3 * (c / 3);
    int a = c % 3, foot = c < nv - 1;
    for (j = 0; j < 3; ++j) C[c + nv * j] = foot && a == j ? 1.0 : 0.0;
    /* (r x phi)_x = r_y phi_z - r_z phi_y, and cyclically */
    C[c + nv * 3] = !foot ? 0.0 : a == 1 ? -ri[2] : a == 2 ? ri[1] : 0.0;
    C[c + nv * 4] = !foot ? 0.0 : a == 0 ? ri[2] : a == 2 ? -ri[0] : 0.0;
    C[c + nv * 5] = !foot ? 0.0 : a == 0 ? -ri[1] : a == 1 ? ri[0] : 0.0;
    C[c + (long)nv * (nc - 1)] = foot ? 0.0 : 1.0; /* s >= 0 */
  }
  for (i = 0; i < g; ++i) {
    const double *F = frames + 9 * i, *cap = caps + 3 * i;
    int row = 6 + i * (K + 1);
    for (k = 0; k <= K; ++k) {
      double u0 = k ? u[2 * k - 2] : 0.0, u1 = k ? u[2 * k - 1] : 0.0;
      double *Ck = C + (long)nv * (row + k);
      for (c = 0; c < nv - 1; ++c) {
        j = c - 3 * i;
        Ck[c] = j < 0 || j > 2 ? 0.0 : k ? cK * cap[2] * F[3 * j + 2] - u0 * F[3 * j] - u1 * F[3 * j + 1] : F[3 * j + 2];
      }
      Ck[nv - 1] = k ? cK * cap[1] / W : cap[0] / W;
    }
  }
  for (j = 0; j < nc; ++j) { /* unit columns */
    double norm = 0.0;
    for (i = 0; i < nv; ++i) norm += C[i + (long)nv * j] * C[i + (long)nv * j];
    norm = sqrt(norm);
    if (norm == 0.0) norm = 1.0;
    for (i = 0; i < nv; ++i) C[i + (long)nv * j] /= norm;
    b[j] = (j < 3 ? -weight[j] / W : 0.0) / norm;
  }
}

/* Each stance foot's pyramid gauge (spidersym.statics.qp.pyramid_gauge) and the tick's load factor and binding foot,
 * from its forces f (g x 3, world) [N]; zero capacities exceeded by no more than tol [N] are met. */
static void feet_gauges(int g, int K, const double *u, const double *f, const double *frames, const double *caps,
                        double tol, int balanced, double *normal, double *shear, double *util, double *load,
                        double *binding) {
  double cK = cos(STATICS_PI / K), largest = 0.0;
  int i, j, k, best = 0;
  for (i = 0; i < g; ++i) {
    const double *F = frames + 9 * i, *fi = f + 3 * i, *cap = caps + 3 * i;
    double N = 0.0, T1 = 0.0, T2 = 0.0, sh = 0.0, top = -STATICS_INF, excess, a = 0.0, c = 0.0;
    for (j = 0; j < 3; ++j) {
      N += fi[j] * F[3 * j + 2];
      T1 += fi[j] * F[3 * j];
      T2 += fi[j] * F[3 * j + 1];
    }
    for (j = 0; j < 3; ++j) sh += (fi[j] - N * F[3 * j + 2]) * (fi[j] - N * F[3 * j + 2]);
    for (k = 0; k < K; ++k) top = fmax(top, T1 * u[2 * k] + T2 * u[2 * k + 1]);
    excess = top - cK * cap[2] * N;
    if (N < 0.0) a = cap[0] > 0.0 ? -N / cap[0] : (N < -tol ? STATICS_INF : 0.0);
    if (excess > 0.0) c = cap[1] > 0.0 ? excess / (cK * cap[1]) : (excess > tol ? STATICS_INF : 0.0);
    normal[i] = N;
    shear[i] = sqrt(sh);
    util[i] = balanced ? fmax(a, c) : STATICS_INF;
    if (i == 0 || util[i] > largest) largest = util[i];
  }
  for (i = 0; i < g; ++i) /* feet tied to rounding: the first names it */
    if (util[i] >= largest * (1.0 - STATICS_TIE)) {
      best = i;
      break;
    }
  *load = !balanced ? 0.0 : (largest <= 1e-12 ? STATICS_INF : 1.0 / largest);
  *binding = balanced && largest > 1e-12 ? best : -1;
}

/* One tick, inputs checked by the caller (see spidersym_statics). */
static int statics_tick(PARAMS_ARG const double *T, const double *Q, int g, const int *legs, const double *points,
                        const double *frames, const double *caps, const double *gravity, double mass, int facets,
                        double eps, double *work, int *active, double *out) {
  int n = P->n_legs, nv = 3 * g + 1, nc = 6 + g * (facets + 1) + 1, i, j, k, rc;
  double *C = work, *b = C + (long)nv * nc, *d = b + nc, *x = d + nv, *kin = x + nv, *Tk = kin, *Jk = Tk + 16 * n;
  double *Jak = Jk + 12 * n, *tau = Jak + 12 * n, *u = kin + 44L * SPIDERSYM_MAX_LEGS, *qpw = u + 2L * facets;
  double gb[3], comb[3], weight[3], W = 0.0;
  double *com = out + 3, *force = out + 6, *normal = force + 3 * n, *shear = normal + n, *util = shear + n;
  double *contact = util + n, *torque = contact + 4 * n, f[3 * SPIDERSYM_MAX_LEGS], fmax_abs = 0.0;
  double sn[SPIDERSYM_MAX_LEGS], ss[SPIDERSYM_MAX_LEGS], su[SPIDERSYM_MAX_LEGS];
  for (i = 0; i < 3; ++i) gb[i] = T[i] * gravity[0] + T[4 + i] * gravity[1] + T[8 + i] * gravity[2]; /* R^T g */
  if ((rc = spidersym_robot_kinematics(PARAMS_PASS Q, Tk, Jk, Jak)) != SPIDERSYM_OK) return rc;
  if ((rc = spidersym_robot_gravity(PARAMS_PASS Q, gb, tau, comb)) != SPIDERSYM_OK) return rc;
  for (i = 0; i < 3; ++i) {
    com[i] = T[4 * i] * comb[0] + T[4 * i + 1] * comb[1] + T[4 * i + 2] * comb[2] + T[4 * i + 3];
    weight[i] = mass * gravity[i];
    W += weight[i] * weight[i];
  }
  W = sqrt(W);
  facet_directions(facets, u);
  contact_rows(g, facets, u, points, frames, caps, com, weight, W, C, b);
  for (i = 0; i < nv; ++i) d[i] = i == nv - 1 ? -1.0 / eps : 0.0;
  rc = active ? spidersym_qp_identity_warm(nv, nc, 6, C, b, d, qpw, spidersym_qp_identity_work(nv, nc), x, active)
              : spidersym_qp_identity(nv, nc, 6, C, b, d, qpw, spidersym_qp_identity_work(nv, nc), x);
  if (rc != SPIDERSYM_OK && rc != SPIDERSYM_EINFEASIBLE) return rc;
  for (i = 0; i < 3 * g; ++i) {
    f[i] = rc == SPIDERSYM_OK ? W * x[i] : 0.0;
    fmax_abs = fmax(fmax_abs, fabs(f[i]));
  }
  out[2] = 1e-9 * fmax(W, fmax_abs);
  feet_gauges(g, facets, u, f, frames, caps, out[2], rc == SPIDERSYM_OK, sn, ss, su, out, out + 1);
  for (k = 0; k < n; ++k) { /* stance rows from the feet, zero rows elsewhere (written once each: no memset) */
    int at = -1;
    for (i = 0; i < g; ++i)
      if (legs[i] == k) at = i;
    for (j = 0; j < 3; ++j) force[3 * k + j] = at < 0 ? 0.0 : f[3 * at + j];
    normal[k] = at < 0 ? 0.0 : sn[at];
    shear[k] = at < 0 ? 0.0 : ss[at];
    util[k] = at < 0 ? 0.0 : su[at];
  }
  for (k = 0; k < n; ++k) { /* J_world^T f = J_body^T R^T f; the motors' torques -(J^T f + tau_gravity) */
    double fb[3];
    for (i = 0; i < 3; ++i) fb[i] = T[i] * force[3 * k] + T[4 + i] * force[3 * k + 1] + T[8 + i] * force[3 * k + 2];
    for (j = 0; j < 4; ++j) {
      contact[4 * k + j] = Jk[12 * k + j] * fb[0] + Jk[12 * k + 4 + j] * fb[1] + Jk[12 * k + 8 + j] * fb[2];
      torque[4 * k + j] = -(contact[4 * k + j] + tau[4 * k + j]);
    }
  }
  return rc;
}

static int statics_args(PARAMS_ARG int g, const int *legs, const double gravity[3], double mass, int facets, double eps,
                        long n_work) {
  int i, j;
  CHECK_P;
  if (g < 1 || g > P->n_legs || !legs || !gravity || facets < 3 || !(eps > 0.0) || !(mass > 0.0) || !isfinite(mass) ||
      n_work < spidersym_statics_work(g, facets))
    return SPIDERSYM_EBADARG;
  for (i = 0; i < 3; ++i)
    if (!isfinite(gravity[i])) return SPIDERSYM_EBADARG;
  if (gravity[0] == 0.0 && gravity[1] == 0.0 && gravity[2] == 0.0) return SPIDERSYM_EBADARG;
  for (i = 0; i < g; ++i) {
    if (legs[i] < 0 || legs[i] >= P->n_legs) return SPIDERSYM_EBADLEG;
    for (j = 0; j < i; ++j)
      if (legs[j] == legs[i]) return SPIDERSYM_EBADARG;
  }
  return SPIDERSYM_OK;
}

int spidersym_statics(PARAMS_ARG const double T_world_body[16], const double *Q, int g, const int *legs, const double *points,
                      const double *frames, const double *caps, const double gravity[3], double mass, int facets,
                      double eps, double *work, long n_work, int *active, double *out) {
  int rc = statics_args(PARAMS_PASS g, legs, gravity, mass, facets, eps, n_work);
  if (rc != SPIDERSYM_OK) return rc;
  if (!T_world_body || !Q || !points || !frames || !caps || !work || !out) return SPIDERSYM_EBADARG;
  if (active && (active[0] < 0 || active[0] > 3 * g + 1)) return SPIDERSYM_EBADARG;
  return statics_tick(PARAMS_PASS T_world_body, Q, g, legs, points, frames, caps, gravity, mass, facets, eps, work, active,
                      out);
}

long spidersym_statics_batch(PARAMS_ARG long m, const double *T_world_body, const double *Q, int g, const int *legs,
                             const double *points, const double *frames, const double *caps, const double gravity[3],
                             double mass, int facets, double eps, double *work, long n_work, int *active, double *out,
                             int *status) {
  long t, solved = 0;
  int rc = statics_args(PARAMS_PASS g, legs, gravity, mass, facets, eps, n_work), n;
  if (rc != SPIDERSYM_OK) return rc;
  if (m < 0 || !work || !status || (m > 0 && (!T_world_body || !Q || !points || !frames || !caps || !out)))
    return SPIDERSYM_EBADARG;
  if (active && (active[0] < 0 || active[0] > 3 * g + 1)) return SPIDERSYM_EBADARG;
  n = P->n_legs;
  for (t = 0; t < m; ++t) {
    rc = statics_tick(PARAMS_PASS T_world_body + 16 * t, Q + 4L * n * t, g, legs, points + 3L * g * t, frames + 9L * g * t,
                      caps + 3L * g * t, gravity, mass, facets, eps, work, active, out + (6 + 14L * n) * t);
    if (rc < 0) return rc;
    status[t] = rc;
    if (rc == SPIDERSYM_OK) ++solved;
  }
  return solved;
}
