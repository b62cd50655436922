/* C micro-benchmark of the generated kinematics, run by benchmarks/kinematics.py: the parametric build
 * (spidersym/backends/c/src, -DPARAMETRIC: every call takes the model's parameter block) and the specialised one
 * (generated/: the default model folded in).
 * Build: cc -O2 -std=c99 [-DPARAMETRIC] -I<dir> bench_c.c <dir>/spidersym_kinematics.c <dir>/spidersym.c
 *        <dir>/spidersym_statics.c -lm
 * Prints one line per function: "name ns_per_call". Inputs are seeded pseudo-random. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "spidersym.h"

#ifdef PARAMETRIC
static spidersym_params P;
#define ARGS(...) &P, __VA_ARGS__
#else
#define ARGS(...) __VA_ARGS__
#endif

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

static double q[N][4], p[N][3], phi[N], Tw[N][16], pw[N][3], beta[N], nrm[N][3], Q[N / 8][32];
static double ps[N][3], betas[N]; /* in-limit stance targets: their first candidate holds */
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
  int i, k, cand;
  double T[16], J[12], Ja[12], qs[16], sph[3], qo[4], feet[24];
  int valid[4];
#ifdef PARAMETRIC
  spidersym_default_params(&P);
#endif
  for (i = 0; i < N; ++i) {
    double T4[16];
    for (k = 0; k < 4; ++k) q[i][k] = uniform(-1.0, 1.0);
    q[i][2] = uniform(-2.5, -0.2);
    spidersym_leg_fk(ARGS(i % 8, q[i], T4));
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
  {
    spidersym_params D;
    double lo[4], hi[4], qs4[4], T4[16];
    spidersym_default_params(&D);
    for (k = 0; k < 4; ++k) { lo[k] = D.lower[k]; hi[k] = D.upper[k]; }
    for (i = 0; i < N; ++i) {
      for (k = 0; k < 4; ++k) qs4[k] = uniform(lo[k] + 0.05, hi[k] - 0.05);
      spidersym_leg_fk(ARGS(i % 8, qs4, T4));
      ps[i][0] = T4[3]; ps[i][1] = T4[7]; ps[i][2] = T4[11] + 0.04;
      betas[i] = asin(-T4[8]); /* the approach angle of qs4 to a level floor under the body */
    }
  }

  TIME("leg_fk", N, spidersym_leg_fk(ARGS(i % 8, q[i], T)); s += T[3]);
  TIME("leg_jacobian", N, spidersym_leg_jacobian(ARGS(i % 8, q[i], J, Ja)); s += J[0]);
  TIME("leg_ik", N, spidersym_leg_ik(ARGS(i % 8, p[i], phi[i], qs, valid)); s += qs[1]);
  TIME("contact_ik", N, spidersym_contact_ik(ARGS(i % 8, Tw[i], pw[i], beta[i], nrm[i], qo, sph, &cand)); s += qo[1]);
  TIME("contact_ik_stance", N, spidersym_contact_ik(ARGS(i % 8, Tw[i], ps[i], betas[i], nrm[i], qo, sph, &cand)); s += qo[1]);
  TIME("robot_fk", N / 8, spidersym_robot_fk(ARGS(Q[i], feet)); s += feet[0]);
  (void)sink;
  return 0;
}
