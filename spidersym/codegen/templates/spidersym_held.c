/* The spidersym C API (spidersym.h), the body-pose tracker's held solve in one call (spidersym_held_solve): the
 * stance legs put at the target from their last approach angles, then the separable held QP's iterations, each QP
 * solved in closed form and its step made exact by the contact IK. It is the compiled twin of
 * spidersym.optimize.start.at_target (its first two stages) and spidersym.optimize.held.solve_held for a problem
 * whose held pieces are all of the separable vocabulary of spidersym.optimize.terms.separable; a case it leaves to
 * them (it returns 0) they solve as before.
 *
 * This file is a template of `spidersym codegen`, copied into every generated bundle as it stands (a prefix
 * renames the spidersym_ / SPIDERSYM_ identifiers). Fixed-size stack arrays only: no allocation, reentrant.
 */
#include <math.h>
#include <stddef.h>

#include "spidersym.h"
#include "spidersym_internal.h"

/* One spidersym_stance_legs answer for the g stance legs. */
typedef struct {
  double q[4 * SPIDERSYM_MAX_LEGS], tangent[4 * SPIDERSYM_MAX_LEGS], beta[SPIDERSYM_MAX_LEGS];
  double conditioning[SPIDERSYM_MAX_LEGS], lo[SPIDERSYM_MAX_LEGS], hi[SPIDERSYM_MAX_LEGS];
  int ok[SPIDERSYM_MAX_LEGS];
} held_legs;

/* The held[7] argument, by name (spidersym.optimize.terms.separable.Separable.packed). */
typedef struct {
  double beta_weight, beta_ref, joint_weight, joint_step, margin, low, high;
} held_terms;

/* beta clipped into the window (a NaN stays NaN, as in NumPy: the contact IK then reports the bad input). */
static double window_clip(const held_terms *h, double beta) {
  beta = beta < h->low ? h->low : beta;
  return beta > h->high ? h->high : beta;
}

/* spidersym_stance_legs of legs [from, from + n) of the stance into s at the same places. */
static int put_legs(PARAMS_ARG int from, int n, const int *legs, const int *candidates, const double *T,
                    const double *p_world, const double *beta, const double *normals, const double *q_ref,
                    double max_jump, double margin, double min_conditioning, held_legs *s) {
  int i = from;
  return spidersym_stance_legs(PARAMS_PASS n, legs + i, candidates + i, T, p_world + 3 * i, beta + i, normals + 3 * i,
                               q_ref ? q_ref + 4 * i : NULL, max_jump, margin, HUGE_VAL, min_conditioning, s->q + 4 * i,
                               s->ok + i, s->tangent + 4 * i, s->beta + i, s->conditioning + i, s->lo + i, s->hi + i);
}

/* The separable held QP of state s (trust scale trust) solved exactly: delta[i] = clip(-c_i / H_i, lb_i, ub_i) (a zero
 * curvature goes to the bound c points away from, or stays at 0). Returns 0 where some delta is not finite. */
static int held_step(const held_terms *h, int n, const held_legs *s, double trust, double *delta) {
  double H, c, lb, ub, d, t2, tmax, x;
  int i, j;
  for (i = 0; i < n; ++i) {
    const double *t = s->tangent + 4 * i;
    t2 = tmax = 0.0;
    for (j = 0; j < 4; ++j) {
      t2 += t[j] * t[j];
      tmax = fmax(tmax, fabs(t[j]));
    }
    H = 2.0 * h->joint_weight * t2 + 2.0 * h->beta_weight;
    c = (s->beta[i] - h->beta_ref) * (2.0 * h->beta_weight);
    lb = fmin(h->low - s->beta[i], 0.0);
    ub = fmax(h->high - s->beta[i], 0.0);
    if (h->joint_step < HUGE_VAL) {
      d = (h->joint_step * trust) / tmax;
      lb = fmax(lb, -d);
      ub = fmin(ub, d);
    }
    if (h->margin >= 0.0) {
      lb = fmax(lb, s->lo[i]);
      ub = fmin(ub, s->hi[i]);
    }
    x = H > 0.0 ? -c / H : (c > 0.0 ? -HUGE_VAL : (c < 0.0 ? HUGE_VAL : 0.0));
    if (x < lb) x = lb;
    if (x > ub) x = ub;
    if (!isfinite(x)) return 0;
    delta[i] = x;
  }
  return 1;
}

/* Whether the self-motions of s are regular: every conditioning above singular, every tangent and angle finite. */
static int regular(int n, const held_legs *s, double singular) {
  int i, j;
  for (i = 0; i < n; ++i) {
    if (!(s->conditioning[i] > singular) || !isfinite(s->beta[i])) return 0;
    for (j = 0; j < 4; ++j)
      if (!isfinite(s->tangent[4 * i + j])) return 0;
  }
  return 1;
}

/* The stance legs at the target from Q_last (within max_jump), at beta (beta_before: 2 beta - beta_before, each leg
 * that cannot take it falling back to beta), clipped into the window. Returns 1 (done), 0 (not possible) or an
 * error. */
static int held_start(PARAMS_ARG int n, const int *legs, const int *candidates, const double *T, const double *p_world,
                      const double *normals, const double *Q_last, const double *beta, const double *beta_before,
                      const held_terms *h, double max_jump, double singular, held_legs *s) {
  double guess[SPIDERSYM_MAX_LEGS], q_ref[4 * SPIDERSYM_MAX_LEGS], margin = h->margin >= 0.0 ? h->margin : 0.0;
  int i, j, rc;
  for (i = 0; i < n; ++i) {
    if (legs[i] < 0 || legs[i] >= P->n_legs) return SPIDERSYM_EBADLEG;
    for (j = 0; j < i; ++j)
      if (legs[j] == legs[i]) return SPIDERSYM_EBADARG; /* distinct stance legs */
    guess[i] = beta_before ? window_clip(h, 2.0 * beta[i] - beta_before[i]) : beta[i];
    for (j = 0; j < 4; ++j) q_ref[4 * i + j] = Q_last[4 * legs[i] + j];
  }
  rc = put_legs(PARAMS_PASS 0, n, legs, candidates, T, p_world, guess, normals, q_ref, max_jump, margin, singular, s);
  if (rc < 0 || rc == n) return rc < 0 ? rc : 1;
  if (!beta_before) return 0;
  for (i = 0; i < n; ++i) { /* a leg moving along a joint limit: back to its last angle */
    if (s->ok[i]) continue;
    guess[i] = window_clip(h, beta[i]);
    rc = put_legs(PARAMS_PASS i, 1, legs, candidates, T, p_world, guess, normals, q_ref, max_jump, margin, singular, s);
    if (rc < 0) return rc;
    if (rc != 1) return 0;
  }
  return 1;
}

int spidersym_held_solve(PARAMS_ARG int n, const int *legs, const int *candidates, const double T_world_body[16],
                         const double *p_world, const double *normals, const double *Q_last, const double *Q_rest,
                         const double *beta, const double *beta_before, const double held[7], double max_jump,
                         double singular, int halvings, int max_iter, double converged_step, double *Q,
                         double *approach) {
  held_legs a, b, *s = &a, *next = &b, *swap;
  held_terms h;
  double delta[SPIDERSYM_MAX_LEGS], nb[SPIDERSYM_MAX_LEGS], cur[SPIDERSYM_MAX_LEGS], trust = 1.0, step, error, x;
  int i, j, k, rc, it = 0, state, accepted, full;
  CHECK_P;
  if (n < 1 || n > SPIDERSYM_MAX_LEGS || !legs || !candidates || !T_world_body || !p_world || !normals || !Q_last ||
      !Q_rest || !beta || !held || !Q || !approach || halvings < 1 || max_iter < 1)
    return SPIDERSYM_EBADARG;
  h.beta_weight = held[0], h.beta_ref = held[1], h.joint_weight = held[2], h.joint_step = held[3];
  h.margin = held[4], h.low = held[5], h.high = held[6];
  rc = held_start(PARAMS_PASS n, legs, candidates, T_world_body, p_world, normals, Q_last, beta, beta_before, &h,
                  max_jump, singular, s);
  if (rc != 1) return rc;
  state = regular(n, s, singular);
  while (it < max_iter) {
    ++it;
    if (!state) return 0;
    for (i = 0; i < n; ++i) cur[i] = s->beta[i];
    if (!held_step(&h, n, s, trust, delta)) return 0;
    for (x = 0.0, i = 0; i < 4 * n; ++i) x = fmax(x, fabs(s->tangent[i] * delta[i / 4]));
    if (x < converged_step) break; /* the QP keeps this iterate: the optimum */
    for (accepted = full = 0, k = 0; k < halvings; ++k) {
      for (i = 0; i < n; ++i) nb[i] = window_clip(&h, cur[i] + delta[i]);
      rc = put_legs(PARAMS_PASS 0, n, legs, candidates, T_world_body, p_world, nb, normals, NULL, HUGE_VAL,
                    h.margin >= 0.0 ? h.margin : 0.0, -HUGE_VAL, next);
      if (rc < 0) return rc;
      if (rc == n) { /* reached and inside the limits (the conditioning is checked below) */
        accepted = 1, full = k == 0;
        break;
      }
      for (i = 0; i < n; ++i) delta[i] *= 0.5;
      trust *= 0.5;
    }
    if (!accepted) break;
    /* what the next QP would correct after a full step: the exact joints' distance from the linear prediction */
    for (step = 0.0, error = full ? 0.0 : HUGE_VAL, i = 0; i < n; ++i)
      for (j = 0; j < 4; ++j) {
        x = next->q[4 * i + j] - s->q[4 * i + j];
        step = fmax(step, fabs(x));
        if (full) error = fmax(error, fabs(x - s->tangent[4 * i + j] * (nb[i] - cur[i])));
      }
    swap = s, s = next, next = swap;
    for (i = 0; i < n; ++i) cur[i] = nb[i];
    if (step < converged_step || error < converged_step) break;
    state = regular(n, s, singular);
  }
  for (i = 0; i < 4 * P->n_legs; ++i) Q[i] = Q_rest[i];
  for (i = 0; i < P->n_legs; ++i) approach[i] = NAN;
  for (i = 0; i < n; ++i) {
    for (j = 0; j < 4; ++j) Q[4 * legs[i] + j] = s->q[4 * i + j];
    approach[legs[i]] = cur[i];
  }
  return it;
}
