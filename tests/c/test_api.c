/* Exercises the plain C API (built and run by tests/test_codegen.py against the parametric sources of the C
 * backend and against the specialised bundle of generated/). Prints one line per check and exits non-zero when
 * one fails. The numbers checked are the conventions' nominal-posture figures and properties (round trips,
 * finite differences, consistency between functions). */
#include <math.h>
#include <stdio.h>

#include "spidersym.h"

#ifdef SPIDERSYM_SPECIALISED
#define PP /* the model is folded in */
#else
static spidersym_params params;
#define PP &params,
#endif

static int failures = 0, passes = 0;
#define CHECK(cond, what)                 \
  do {                                    \
    if (cond) {                           \
      printf("ok   %s\n", what);          \
      ++passes;                           \
    } else {                              \
      printf("FAIL %s\n", what);          \
      ++failures;                         \
    }                                     \
  } while (0)

static const double PI = 3.14159265358979323846;

static void check_ik(void) {
  double q[4] = {0.0, 30.0 * PI / 180.0, -80.0 * PI / 180.0, 20.0 * PI / 180.0}, T[16], T2[16], qs[16], err;
  double p[3];
  int valid[4], j, k, count;
  CHECK(spidersym_leg_fk(PP 0, q, T) == SPIDERSYM_OK, "leg_fk returns OK");
  CHECK(fabs(T[11] + 0.04096) < 5e-6, "nominal foot 0.04096 m below the body plane");
  CHECK(fabs(sqrt(T[3] * T[3] + T[7] * T[7]) - 0.18383) < 5e-6, "nominal foot 0.18383 m from the centre");
  CHECK(fabs(T[12]) + fabs(T[13]) + fabs(T[14]) + fabs(T[15] - 1.0) == 0.0, "last row is 0 0 0 1 (row-major)");
  p[0] = T[3], p[1] = T[7], p[2] = T[11];
  count = spidersym_leg_ik(PP 0, p, -30.0 * PI / 180.0, qs, valid);
  CHECK(count == 4, "leg_ik: four valid branches");
  for (err = 0.0, j = 0; j < 4; ++j) err += fabs(qs[j] - q[j]);
  CHECK(err < 1e-12, "leg_ik branch 0 is the nominal posture");
  for (k = 0; k < 4; ++k) {
    spidersym_leg_fk(PP 0, qs + 4 * k, T2);
    err = fabs(T2[3] - T[3]) + fabs(T2[7] - T[7]) + fabs(T2[11] - T[11]) + fabs(T2[0] - T[0]) + fabs(T2[4] - T[4]) + fabs(T2[8] - T[8]);
    CHECK(err < 1e-12, "every branch reaches the target with the same approach vector");
  }
  p[0] *= 10.0;
  count = spidersym_leg_ik(PP 0, p, 0.0, qs, valid);
  CHECK(count == 0 && valid[0] == 0, "unreachable target: no valid branch");
  for (err = 0.0, j = 0; j < 16; ++j) err += isfinite(qs[j]) ? 0.0 : 1.0;
  CHECK(err == 0.0, "unreachable target: finite joints");
  q[1] = NAN;
  CHECK(spidersym_leg_fk(PP 0, q, T) == SPIDERSYM_EINPUT, "a NaN joint: EINPUT");
  CHECK(spidersym_leg_fk(PP 99, q, T) == SPIDERSYM_EBADLEG, "a leg out of range: EBADLEG");
}

static void check_jacobians(void) {
  double q[4] = {0.1, 0.4, -1.2, 0.3}, J[12], Ja[12], errJ = 0.0, errA = 0.0;
  int j, k;
  spidersym_leg_jacobian(PP 3, q, J, Ja);
  for (j = 0; j < 4; ++j) {
    double qp[4], qm[4], Tp[16], Tm[16];
    for (k = 0; k < 4; ++k) qp[k] = qm[k] = q[k];
    qp[j] += 1e-6;
    qm[j] -= 1e-6;
    spidersym_leg_fk(PP 3, qp, Tp);
    spidersym_leg_fk(PP 3, qm, Tm);
    for (k = 0; k < 3; ++k) {
      errJ += fabs((Tp[4 * k + 3] - Tm[4 * k + 3]) / 2e-6 - J[4 * k + j]);
      errA += fabs((Tp[4 * k] - Tm[4 * k]) / 2e-6 - Ja[4 * k + j]);
    }
  }
  CHECK(errJ < 1e-7, "leg_jacobian: the foot Jacobian matches finite differences");
  CHECK(errA < 1e-7, "leg_jacobian: the approach Jacobian matches finite differences");
}

static void check_contact(void) {
  double q[4] = {0.0, 30.0 * PI / 180.0, -80.0 * PI / 180.0, 20.0 * PI / 180.0}, T[16], Tw[16], pw[3], qc[4], sph[3];
  double qa[32], sa[24], n[3] = {0.0, 0.0, 1.0}, bad[3] = {0.0, 0.0, 2.0}, err, beta, grad_q[4], grad_w[3], tangent[4], cond;
  int j, cand, valid[8], inside[8], rc;
  for (j = 0; j < 16; ++j) Tw[j] = (j % 5 == 0) ? 1.0 : 0.0;
  Tw[11] = 0.04096267;
  spidersym_leg_fk(PP 5, q, T);
  pw[0] = T[3], pw[1] = T[7], pw[2] = T[11] + Tw[11];
  rc = spidersym_contact_ik(PP 5, Tw, pw, 30.0 * PI / 180.0, n, qc, sph, &cand);
  CHECK(rc == SPIDERSYM_OK && cand == 0, "contact_ik returns OK on candidate 0");
  for (err = 0.0, j = 0; j < 4; ++j) err += fabs(qc[j] - q[j]);
  CHECK(err < 1e-7, "contact_ik at 30 deg gives the nominal posture");
  CHECK(fabs(sph[1] - PI / 2) < 1e-9, "level leg plane: theta6 = 90 deg");
  spidersym_leg_approach(PP 5, qc, n, &beta, grad_q, grad_w);
  CHECK(fabs(beta - 30.0 * PI / 180.0) < 1e-9, "leg_approach gives the approach angle back");
  spidersym_stance_tangent(PP 5, qc, n, tangent, &beta, &cond);
  CHECK(cond > 0.1 && fabs(beta - 30.0 * PI / 180.0) < 1e-9, "stance_tangent: well conditioned, its beta");
  for (err = 0.0, j = 0; j < 4; ++j) err += grad_q[j] * tangent[j];
  CHECK(fabs(err - 1.0) < 1e-9, "the tangent changes beta at unit rate (grad_q . tangent = 1)");
  rc = spidersym_contact_ik_candidates(PP 5, Tw, pw, 30.0 * PI / 180.0, n, qa, sa, valid, inside);
  CHECK(rc >= 4 && valid[0] && inside[0], "contact_ik_candidates: the out pitch's branches reach");
  for (err = 0.0, j = 0; j < 4; ++j) err += fabs(qa[j] - qc[j]);
  CHECK(err < 1e-12, "candidate 0 of the candidates equals contact_ik's");
  rc = spidersym_contact_ik(PP 5, Tw, pw, -30.0 * PI / 180.0, n, qc, sph, &cand);
  CHECK(rc == SPIDERSYM_ELIMITS, "metatarsus 30 deg away from the floor: reached outside the limits (ELIMITS)");
  CHECK(spidersym_contact_ik(PP 5, Tw, pw, 0.5, bad, qc, sph, &cand) == SPIDERSYM_EINPUT, "a normal of length 2: EINPUT");
  pw[0] += 1.0;
  rc = spidersym_contact_ik(PP 5, Tw, pw, 0.5, n, qc, sph, &cand);
  CHECK(rc == SPIDERSYM_EUNREACHABLE, "contact_ik out of reach: EUNREACHABLE");
  for (err = 0.0, j = 0; j < 4; ++j) err += isfinite(qc[j]) ? 0.0 : 1.0;
  CHECK(err == 0.0, "contact_ik out of reach: finite joints");
}

static void check_robot(void) {
  double Q[4 * SPIDERSYM_MAX_LEGS], feet[3 * SPIDERSYM_MAX_LEGS], T[16], tau[4 * SPIDERSYM_MAX_LEGS], com[3];
  double g[3] = {0.0, 0.0, -9.81}, err = 0.0;
  int k, j, n;
#ifdef SPIDERSYM_SPECIALISED
  spidersym_params params;
  spidersym_default_params(&params);
#endif
  n = params.n_legs;
  for (k = 0; k < n; ++k)
    for (j = 0; j < 4; ++j) Q[4 * k + j] = 0.1 * (k + 1) - 0.05 * j;
  CHECK(spidersym_robot_fk(PP Q, feet) == SPIDERSYM_OK, "robot_fk returns OK");
  for (k = 0; k < n; ++k) {
    spidersym_leg_fk(PP k, Q + 4 * k, T);
    err += fabs(T[3] - feet[3 * k]) + fabs(T[7] - feet[3 * k + 1]) + fabs(T[11] - feet[3 * k + 2]);
  }
  CHECK(err < 1e-15, "robot_fk equals leg_fk leg by leg");
  CHECK(spidersym_robot_gravity(PP Q, g, tau, com) == SPIDERSYM_OK && isfinite(com[0]), "robot_gravity returns OK");
}

static void check_qp(void) {
  /* project d = (2, -1, 0.5) onto {x1 + x2 + x3 = 1, x >= 0}: the answer is (1, 0, 0) */
  double C[12] = {0.0}, b[4] = {1.0 / sqrt(3.0), 0.0, 0.0, 0.0}, d[3] = {2.0, -1.0, 0.5}, x[3], work[512];
  int j;
  for (j = 0; j < 3; ++j) {
    C[j] = 1.0 / sqrt(3.0);
    C[3 * (j + 1) + j] = 1.0;
  }
  CHECK(spidersym_qp_identity_work(3, 4) <= 512, "qp_identity's work fits");
  CHECK(spidersym_qp_identity(3, 4, 1, C, b, d, work, 512, x) == SPIDERSYM_OK, "qp_identity returns OK");
  CHECK(fabs(x[0] - 1.0) + fabs(x[1]) + fabs(x[2]) < 1e-12, "qp_identity projects onto the simplex");
  b[0] = -1.0; /* x1 + x2 + x3 = -sqrt(3) with x >= 0: no solution */
  CHECK(spidersym_qp_identity(3, 4, 1, C, b, d, work, 512, x) == SPIDERSYM_EINFEASIBLE, "an infeasible QP: EINFEASIBLE");
}

int main(void) {
#ifndef SPIDERSYM_SPECIALISED
  spidersym_default_params(&params);
  CHECK(spidersym_check_params(&params) == SPIDERSYM_OK, "the default parameters are valid");
  params.n_legs = 7;
  CHECK(spidersym_check_params(&params) == SPIDERSYM_EBADARG, "an odd number of legs is refused");
  spidersym_default_params(&params);
#endif
  check_ik();
  check_jacobians();
  check_contact();
  check_robot();
  check_qp();
  printf("%d passed, %d failed\n", passes, failures);
  return failures != 0;
}
