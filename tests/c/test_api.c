/* Exercises the plain C API of generated/ (built and run by tests/test_codegen.py).
 * Prints one line per check and exits non-zero on the first failure. Numbers checked here are
 * the conventions' nominal-posture figures and properties (round trips, consistency). */
#include <math.h>
#include <stdio.h>

#include "spidersym.h"

static int failures = 0, passes = 0;
#define CHECK(cond, what)                                 \
  do {                                                    \
    if (cond) { printf("ok   %s\n", what); ++passes; } \
    else { printf("FAIL %s\n", what); ++failures; }       \
  } while (0)

static const double PI = 3.14159265358979323846;

int main(void) {
  double q[4] = {0.0, 30.0 * PI / 180.0, -80.0 * PI / 180.0, 20.0 * PI / 180.0};
  double T[16], T2[16], J[12], qs[16], feet[24], Q[32], sph[3], qc[4], Tw[16], pw[3];
  double n[3] = {0.0, 0.0, 1.0};
  int valid[4], k, j, rc, count;
  double err;

  /* FK of the nominal posture: body height 0.04096 m, foot 0.18383 m from the centre. */
  CHECK(spidersym_leg_fk(0, q, T) == SPIDERSYM_OK, "leg_fk returns OK");
  CHECK(fabs(T[11] + 0.04096) < 5e-6, "nominal foot 0.04096 m below the body plane");
  CHECK(fabs(sqrt(T[3] * T[3] + T[7] * T[7]) - 0.18383) < 5e-6, "nominal foot 0.18383 m from the centre");
  CHECK(fabs(T[12]) + fabs(T[13]) + fabs(T[14]) + fabs(T[15] - 1.0) == 0.0, "last row is 0 0 0 1 (row-major)");
  CHECK(fabs(spidersym_mount_angle(7) - 337.5 * PI / 180.0) < 1e-15, "R1 mounted at 337.5 deg");

  /* IK round trip: branch 0 gives the nominal posture back. */
  {
    double p[3] = {T[3], T[7], T[11]};
    count = spidersym_leg_ik(0, p, -30.0 * PI / 180.0, qs, valid);
    CHECK(count == 4, "leg_ik: four valid branches");
    err = 0;
    for (j = 0; j < 4; ++j) err += fabs(qs[j] - q[j]);
    CHECK(err < 1e-12, "leg_ik branch 0 is the nominal posture");
    for (k = 0; k < 4; ++k) {
      spidersym_leg_fk(0, qs + 4 * k, T2);
      err = fabs(T2[3] - T[3]) + fabs(T2[7] - T[7]) + fabs(T2[11] - T[11]) + fabs(T2[0] - T[0]) + fabs(T2[4] - T[4]) +
            fabs(T2[8] - T[8]);
      CHECK(err < 1e-12, "every branch reaches the target with the same approach vector");
    }
    p[0] *= 10.0;
    count = spidersym_leg_ik(0, p, 0.0, qs, valid);
    CHECK(count == 0 && valid[0] == 0, "unreachable target: no valid branch");
    for (j = 0; j < 16; ++j) CHECK(isfinite(qs[j]), "unreachable target: finite joints");
  }

  /* Jacobian against central differences. */
  spidersym_leg_jacobian(3, q, J);
  err = 0;
  for (j = 0; j < 4; ++j) {
    double qp[4], qm[4], Tp[16], Tm[16];
    for (k = 0; k < 4; ++k) qp[k] = qm[k] = q[k];
    qp[j] += 1e-6;
    qm[j] -= 1e-6;
    spidersym_leg_fk(3, qp, Tp);
    spidersym_leg_fk(3, qm, Tm);
    err += fabs((Tp[3] - Tm[3]) / 2e-6 - J[j]) + fabs((Tp[7] - Tm[7]) / 2e-6 - J[4 + j]) +
           fabs((Tp[11] - Tm[11]) / 2e-6 - J[8 + j]);
  }
  CHECK(err < 1e-7, "leg_jacobian matches finite differences");

  /* Contact IK on the floor: the body at the nominal height over the nominal feet. */
  for (j = 0; j < 16; ++j) Tw[j] = (j % 5 == 0) ? 1.0 : 0.0;
  Tw[11] = 0.04096267;
  spidersym_leg_fk(5, q, T);
  pw[0] = T[3]; pw[1] = T[7]; pw[2] = T[11] + Tw[11];
  rc = spidersym_contact_ik(5, Tw, pw, 30.0 * PI / 180.0, n, qc, sph);
  CHECK(rc == SPIDERSYM_OK, "contact_ik returns OK");
  err = 0;
  for (j = 0; j < 4; ++j) err += fabs(qc[j] - q[j]);
  CHECK(err < 1e-7, "contact_ik at 30 deg gives the nominal posture");
  CHECK(fabs(sph[1] - PI / 2) < 1e-9, "level leg plane: theta6 = 90 deg");
  pw[0] += 1.0;
  rc = spidersym_contact_ik(5, Tw, pw, 0.5, n, qc, sph);
  CHECK(rc == SPIDERSYM_EUNREACHABLE, "contact_ik out of reach: EUNREACHABLE");

  /* The self-motion of the stance leg at the nominal posture: contact IK at beta +- h against the tangent;
   * the tracking call gives the same joints and tangent; pitch on the floor is -beta. */
  {
    double qp4[4], qm4[4], tangent[4], sb, cond, nb[3] = {0.0, 0.0, 1.0}, phi;
    double qt[4], tt[4], st, ct, lo, hi, h = 1e-6;
    double pb[3] = {T[3], T[7], T[11]}; /* the nominal foot, body frame */
    int legs[1] = {5}, ok;
    pw[0] -= 1.0; /* back on the nominal foot */
    spidersym_contact_ik(5, Tw, pw, 30.0 * PI / 180.0 + h, n, qp4, sph);
    spidersym_contact_ik(5, Tw, pw, 30.0 * PI / 180.0 - h, n, qm4, sph);
    rc = spidersym_stance_tangent(5, q, nb, tangent, &sb, &cond);
    CHECK(rc == SPIDERSYM_OK && fabs(sb - 0.5) < 1e-9 && cond > 0.0, "stance_tangent: sin(beta) = 0.5 at the nominal posture");
    err = 0;
    for (j = 0; j < 4; ++j) err += fabs((qp4[j] - qm4[j]) / (2 * h) - tangent[j]);
    CHECK(err < 1e-6, "stance_tangent matches finite differences of contact_ik");
    {
      double b30 = 30.0 * PI / 180.0;
      rc = spidersym_stance_legs(1, legs, Tw, pw, &b30, n, 0, 0.0, 1e-7, 0.3, 1e-9, qt, &ok, tt, &st, &ct, &lo, &hi);
    }
    err = 0;
    for (j = 0; j < 4; ++j) err += fabs(qt[j] - q[j]) + fabs(tt[j] - tangent[j]);
    CHECK(rc == 1 && ok == 1 && err < 1e-7 && fabs(st - 30.0 * PI / 180.0) < 1e-9 && lo <= 0.0 && hi >= 0.0,
          "stance_legs: joints, tangent, approach angle and room");
    rc = spidersym_pitch(5, pb, 0.4, nb, &phi);
    CHECK(rc == SPIDERSYM_OK && fabs(phi + 0.4) < 1e-12, "pitch on the floor is -beta");
  }

  /* robot_fk equals leg_fk for each leg; the batch forms equal the single calls. */
  for (k = 0; k < 8; ++k)
    for (j = 0; j < 4; ++j) Q[4 * k + j] = q[j] + 0.01 * k;
  spidersym_robot_fk(Q, feet);
  err = 0;
  for (k = 0; k < 8; ++k) {
    spidersym_leg_fk(k, Q + 4 * k, T);
    err += fabs(T[3] - feet[3 * k]) + fabs(T[7] - feet[3 * k + 1]) + fabs(T[11] - feet[3 * k + 2]);
  }
  CHECK(err == 0.0, "robot_fk equals leg_fk leg by leg");
  {
    double Tb[32];
    spidersym_leg_fk_batch(2, 2, Q, Tb);
    spidersym_leg_fk(2, Q + 4, T);
    err = 0;
    for (j = 0; j < 16; ++j) err += fabs(Tb[16 + j] - T[j]);
    CHECK(err == 0.0, "leg_fk_batch equals leg_fk");
  }

  /* Bad arguments. */
  CHECK(spidersym_leg_fk(8, q, T) == SPIDERSYM_EBADLEG, "leg 8: EBADLEG");
  CHECK(spidersym_leg_fk(-1, q, T) == SPIDERSYM_EBADLEG, "leg -1: EBADLEG");
  CHECK(spidersym_leg_fk(0, 0, T) == SPIDERSYM_EBADARG, "null pointer: EBADARG");
  CHECK(spidersym_leg_fk_batch(0, -1, q, T) == SPIDERSYM_EBADARG, "negative count: EBADARG");

  printf("C API checks: %d ok, %d failed\n", passes, failures);
  return failures ? 1 : 0;
}
