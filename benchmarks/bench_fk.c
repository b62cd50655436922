/* The generated C leg_fk against a hand-written closed-form FK of the same chain, compiled beside it with the
 * same flags; run by benchmarks/fk_hand.py.
 * Build: cc -O2 -std=c99 -ffp-contract=off [-DPARAMETRIC] -I<dir> bench_fk.c <dir>/spidersym.c
 *        <dir>/spidersym_kinematics.c -lm
 * PARAMETRIC: the package's build (spidersym/backends/c/src: the model a run-time parameter block, which the
 * hand-written FK reads too); otherwise the specialised one (generated/: the default model folded in, whose
 * constants the hand-written FK reads from the same initializer).
 * The hand-written FK is the one this comparison used before (five sincos pairs: the yaw, the three pitch sums
 * and the mount angle); it makes no input checks, the C API does. Both write the row-major T of the API.
 * Prints "check <max |T_api - T_hand|>" then "hand <ns> api <ns>", each the best of ROUNDS interleaved rounds
 * of N seeded inputs x REPS: a loaded machine slows both alike (-DROUNDS=1 for a count of instructions). */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <time.h>

#include "spidersym.h"

#ifdef PARAMETRIC
static spidersym_params P;
#define MODEL (&P)
#define ARGS(...) &P, __VA_ARGS__
#else
static const spidersym_params M = SPIDERSYM_MODEL_PARAMS;
#define MODEL (&M)
#define ARGS(...) __VA_ARGS__
#endif

#define N 4096
#define REPS 40
#ifndef ROUNDS
#define ROUNDS 31
#endif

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

/* Row-major T of leg `leg` (a call of its own, as the API's is). */
__attribute__((noinline)) static int hand_fk(const spidersym_params *m, int leg, const double q[4], double T[16]) {
  const double lh = m->lengths[0], lf = m->lengths[1], lt = m->lengths[2], lm = m->lengths[3];
  double theta0 = m->mount_angle[leg];
  double y = theta0 + q[0], a2 = q[1], a23 = a2 + q[2], a234 = a23 + q[3];
  double cy = cos(y), sy = sin(y), c2 = cos(a2), s2 = sin(a2), c23 = cos(a23), s23 = sin(a23);
  double c234 = cos(a234), s234 = sin(a234);
  double r = lf * c2 + lt * c23 + lm * c234;
  T[0] = cy * c234; T[1] = -cy * s234; T[2] = sy; T[3] = lh * cos(theta0) + r * cy;
  T[4] = sy * c234; T[5] = -sy * s234; T[6] = -cy; T[7] = lh * sin(theta0) + r * sy;
  T[8] = s234; T[9] = c234; T[10] = 0.0; T[11] = lf * s2 + lt * s23 + lm * s234;
  T[12] = 0.0; T[13] = 0.0; T[14] = 0.0; T[15] = 1.0;
  return 0;
}

static double q[N][4];
static volatile double sink;

#define TIME(out, body)                                      \
  do {                                                       \
    double t0 = now(), s = 0;                                \
    int r, i;                                                \
    for (r = 0; r < REPS; ++r)                               \
      for (i = 0; i < N; ++i) { body; }                      \
    sink = s;                                                \
    out = 1e9 * (now() - t0) / ((double)REPS * N);           \
  } while (0)

int main(void) {
  int i, k, round;
  double T[16], Th[16], err = 0.0, hand = 1e30, api = 1e30, t;
#ifdef PARAMETRIC
  spidersym_default_params(&P);
#endif
  for (i = 0; i < N; ++i) {
    for (k = 0; k < 4; ++k) q[i][k] = uniform(-1.0, 1.0);
    q[i][2] = uniform(-2.5, -0.2);
  }
  for (i = 0; i < N; ++i) {
    if (spidersym_leg_fk(ARGS(i % 8, q[i], T)) != SPIDERSYM_OK) return 1;
    hand_fk(MODEL, i % 8, q[i], Th);
    for (k = 0; k < 16; ++k) err = fmax(err, fabs(T[k] - Th[k]));
  }
  printf("check %.3g\n", err);
  for (round = 0; round < ROUNDS; ++round) {
    TIME(t, hand_fk(MODEL, i % 8, q[i], T); s += T[3]);
    if (t < hand) hand = t;
    TIME(t, spidersym_leg_fk(ARGS(i % 8, q[i], T)); s += T[3]);
    if (t < api) api = t;
  }
  printf("hand %.2f api %.2f\n", hand, api);
  return 0;
}
