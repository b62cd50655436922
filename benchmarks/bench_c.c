/* C micro-benchmark of the generated kinematics, run by benchmarks/run.py.
 * Build: cc -O2 -std=c99 -I<generated> bench_c.c <generated>/spidersym_kinematics.c <generated>/spidersym.c -lm
 * Prints one line per function: "name ns_per_call". Inputs are seeded pseudo-random. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "spidersym.h"
#include "spidersym_kinematics.h"

#define N 4096
#define REPS 200

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static unsigned long long state = 20081234567ULL;
static double uniform(double lo, double hi) {
  state = state * 6364136223846793005ULL + 1442695040888963407ULL;
  return lo + (hi - lo) * ((state >> 11) * (1.0 / 9007199254740992.0));
}

/* A hand-written closed-form FK of the same chain (row-major T), for comparison. */
static void hand_fk(double theta0, const double q[4], double T[16]) {
  const double lh = SPIDERSYM_LEN_HIP, lf = SPIDERSYM_LEN_F, lt = SPIDERSYM_LEN_T, lm = SPIDERSYM_LEN_M;
  double y = theta0 + q[0], a2 = q[1], a23 = a2 + q[2], a234 = a23 + q[3];
  double cy = cos(y), sy = sin(y), c2 = cos(a2), s2 = sin(a2), c23 = cos(a23), s23 = sin(a23);
  double c234 = cos(a234), s234 = sin(a234);
  double r = lf * c2 + lt * c23 + lm * c234;
  T[0] = cy * c234; T[1] = -cy * s234; T[2] = sy; T[3] = lh * cos(theta0) + r * cy;
  T[4] = sy * c234; T[5] = -sy * s234; T[6] = -cy; T[7] = lh * sin(theta0) + r * sy;
  T[8] = s234; T[9] = c234; T[10] = 0.0; T[11] = lf * s2 + lt * s23 + lm * s234;
  T[12] = 0.0; T[13] = 0.0; T[14] = 0.0; T[15] = 1.0;
}

static double q[N][4], p[N][3], phi[N], Tw[N][16], pw[N][3], beta[N], nrm[N][3], Q[N / 8][32];
static volatile double sink;

#define TIME(label, count, body)                                   \
  do {                                                             \
    double t0 = now(), s = 0;                                      \
    int r, i;                                                      \
    for (r = 0; r < REPS; ++r)                                     \
      for (i = 0; i < (count); ++i) { body; }                      \
    sink = s;                                                      \
    printf("%s %.2f\n", label, 1e9 * (now() - t0) / ((double)REPS * (count))); \
  } while (0)

int main(void) {
  int i, k;
  double T[16], J[12], qs[16], sph[3], qo[4], feet[24];
  int valid[4];
  for (i = 0; i < N; ++i) {
    double T4[16];
    for (k = 0; k < 4; ++k) q[i][k] = uniform(-1.0, 1.0);
    q[i][2] = uniform(-2.5, -0.2);
    spidersym_leg_fk(i % 8, q[i], T4);
    p[i][0] = T4[3]; p[i][1] = T4[7]; p[i][2] = T4[11];
    phi[i] = q[i][1] + q[i][2] + q[i][3];
    for (k = 0; k < 16; ++k) Tw[i][k] = (k % 5 == 0) ? 1.0 : 0.0;
    Tw[i][11] = 0.04;
    pw[i][0] = p[i][0]; pw[i][1] = p[i][1]; pw[i][2] = p[i][2] + 0.04;
    beta[i] = uniform(0.4, 0.6);
    nrm[i][0] = 0.0; nrm[i][1] = 0.0; nrm[i][2] = 1.0;
  }
  for (i = 0; i < N / 8; ++i)
    for (k = 0; k < 32; ++k) Q[i][k] = q[(8 * i + k / 4) % N][k % 4];

  TIME("hand_fk", N, hand_fk(spidersym_mount_angle(i % 8), q[i], T); s += T[3]);
  TIME("leg_fk", N, spidersym_leg_fk(i % 8, q[i], T); s += T[3]);
  {
    const casadi_real *arg[2];
    casadi_real *res[1], w[16];
    casadi_int iw[1];
    double th0;
    res[0] = T;
    TIME("casadi_leg_fk", N, th0 = spidersym_mount_angle(i % 8); arg[0] = &th0; arg[1] = q[i]; leg_fk(arg, res, iw, w, 0); s += T[12]);
  }
  TIME("leg_jacobian", N, spidersym_leg_jacobian(i % 8, q[i], J); s += J[0]);
  TIME("leg_ik", N, spidersym_leg_ik(i % 8, p[i], phi[i], qs, valid); s += qs[1]);
  TIME("contact_ik", N, spidersym_contact_ik(i % 8, Tw[i], pw[i], beta[i], nrm[i], qo, sph); s += qo[1]);
  TIME("robot_fk", N / 8, spidersym_robot_fk(Q[i], feet); s += feet[0]);
  (void)sink;
  return 0;
}
