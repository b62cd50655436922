"""The plain C API (``spidersym.h``, ``spidersym.c``) around the CasADi-generated functions.

Written from a template: the model's constants and the CasADi work-array sizes are filled in at
generation time, so every call uses fixed-size stack arrays (no allocation, no mutable globals).
"""

from __future__ import annotations

import casadi as ca

from ..model import SpiderModel

__all__ = ["api_header", "api_source"]


def _f(x: float) -> str:
    return f"{x:.17g}"


def api_header(model: SpiderModel, prefix: str, banner: str) -> str:
    """``spidersym.h``."""
    P = prefix
    U = prefix.upper()
    guard = f"{U}SPIDERSYM_H"
    limits = "\n".join(
        f"#define {U}SPIDERSYM_THETA{j + 1}_MIN {_f(lo)}\n#define {U}SPIDERSYM_THETA{j + 1}_MAX {_f(hi)}"
        for j, (lo, hi) in enumerate(model.joint_limits)
    )
    names = ", ".join(f'"{n}"' for n in model.leg_names)
    return f"""{banner}
/*
 * Plain C API of the spidersym kinematics for one robot model.
 *
 * Frames (standard Denavit-Hartenberg, docs/conventions.md of spidersym):
 *   body frame B: origin at the centre of the body plate, z_B dorsal, x_B forward;
 *   frame 4: the foot tip, x4 = approach vector along the metatarsus;
 *   world frame W: z opposite to gravity; contact frame 7: z7 = substrate outward normal,
 *   x7 = normalize(y_W x n) (the "uphill" direction of an incline).
 * Units: metres and radians. Legs: index 0..7 = {model.leg_names[0]}..{model.leg_names[-1]} at theta0 = 22.5 deg + 45 deg * k
 * (this model: see {P}spidersym_mount_angle()). Joints q = (theta1, theta2, theta3, theta4).
 *
 * Array layout: every matrix argument of this API is ROW-MAJOR, T[4 * i + j] = T(i, j).
 * (The CasADi functions in {P}spidersym_kinematics.h are column-major.)
 *
 * Return codes: {U}SPIDERSYM_OK (0) on success; {U}SPIDERSYM_EUNREACHABLE (1) when an IK target is
 * out of reach (the outputs then hold the nearest stretched/folded configuration, never NaN);
 * negative values for bad arguments. Every function is reentrant: no allocation, no mutable state.
 */
#ifndef {guard}
#define {guard}

#ifdef __cplusplus
extern "C" {{
#endif

#define {U}SPIDERSYM_OK 0
#define {U}SPIDERSYM_EUNREACHABLE 1
#define {U}SPIDERSYM_EBADLEG (-1)
#define {U}SPIDERSYM_EBADARG (-2)
#define {U}SPIDERSYM_EINTERNAL (-3)

#define {U}SPIDERSYM_N_LEGS 8
#define {U}SPIDERSYM_N_JOINTS 4
/* Model constants [m, rad, kg] */
#define {U}SPIDERSYM_LEN_HIP {_f(model.len_hip)}
#define {U}SPIDERSYM_LEN_F {_f(model.len_f)}
#define {U}SPIDERSYM_LEN_T {_f(model.len_t)}
#define {U}SPIDERSYM_LEN_M {_f(model.len_m)}
#define {U}SPIDERSYM_MASS {_f(model.mass)}
{limits}
/* Leg names by index: {names} */

/* Mount angle theta0 of a leg [rad]; NaN-free: returns 0 for a bad index. */
double {P}spidersym_mount_angle(int leg);

/* Forward kinematics: T (4x4, row-major) = frame 4 (foot tip) in the body frame. */
int {P}spidersym_leg_fk(int leg, const double q[4], double T[16]);

/* Foot-position Jacobian d p_body / d q, J (3x4, row-major) [m/rad]. */
int {P}spidersym_leg_jacobian(int leg, const double q[4], double J[12]);

/* Free-flight IK for a foot target p (body frame) and metatarsus pitch phi (measured in the leg
 * plane facing the target). Writes all four branches: q[4 * j + i] = theta(i+1) of branch j,
 * j = 0 facing/knee up, 1 facing/knee down, 2 folded/knee up, 3 folded/knee down; valid[j] = 1
 * where branch j reaches the target (joint limits are not checked).
 * Returns the number of valid branches (0 or 4), or a negative error. */
int {P}spidersym_leg_ik(int leg, const double p[3], double phi, double q[16], int valid[4]);

/* Contact IK (branch 0): joints q and spherical angles (theta5, theta6, theta7; ZYZ of frame 7 in
 * frame 4) that put the foot on p_world (world frame) with approach angle beta [rad] on a substrate
 * of outward unit normal `normal` (world frame). T_world_body is 4x4 row-major.
 * Returns OK, or EUNREACHABLE with the nearest configuration written. */
int {P}spidersym_contact_ik(int leg, const double T_world_body[16], const double p_world[3], double beta,
                         const double normal[3], double q[4], double spherical[3]);

/* Every foot position in the body frame: Q[4 * k + i] = theta(i+1) of leg k, feet[3 * k + i]. */
int {P}spidersym_robot_fk(const double Q[32], double feet[24]);

/* Every leg at once: T[16 * k ..] = leg k's frame 4 in the body frame (row-major 4x4),
 * J[12 * k ..] = its foot-position Jacobian (row-major 3x4), for Q[4 * k + i] = theta(i+1) of leg k. */
int {P}spidersym_robot_kinematics(const double Q[32], double T[128], double J[96]);

/* Contact IK (branch 0) of n stance legs legs[0..n-1] of one body pose (T_world_body row-major 4x4)
 * on one substrate: p_world[3 * i ..], beta[i] -> q[4 * i ..], spherical[3 * i ..], valid[i]. */
int {P}spidersym_contact_ik_legs(int n, const int *legs, const double T_world_body[16], const double *p_world,
                              const double *beta, const double normal[3], double *q, double *spherical, int *valid);

/* The self-motion of a stance leg (foot and body fixed) per unit change of its approach angle beta:
 * tangent[4] = dq/dbeta [rad/rad] at joints q, for the substrate's outward unit normal in the BODY
 * frame; sin_beta = sin(beta); conditioning = |dbeta| / (|v| |grad beta|) along the null vector v of the
 * foot Jacobian (0: the self-motion leaves beta unchanged, tangent meaningless). */
int {P}spidersym_stance_tangent(int leg, const double q[4], const double normal_body[3], double tangent[4],
                             double *sin_beta, double *conditioning);

/* The same for n legs legs[0..n-1]: q[4 * i ..] -> tangent[4 * i ..], sin_beta[i], conditioning[i]. */
int {P}spidersym_stance_tangents(int n, const int *legs, const double *q, const double normal_body[3], double *tangent,
                              double *sin_beta, double *conditioning);

/* The metatarsus pitch phi [rad] (facing leg plane) that gives approach angle beta [rad] with the foot at
 * p (body frame) on a substrate of outward unit normal normal_body (BODY frame); the phi to pass to
 * spidersym_leg_ik. Returns OK, or EUNREACHABLE where no pitch in that plane gives beta (phi then meaningless). */
int {P}spidersym_pitch(int leg, const double p[3], double beta, const double normal_body[3], double *phi);

/* Stance legs of one body pose, for tracking (the body-pose solver's inner loop): contact IK (branch 0) of
 * legs[i] at p_world[3 * i ..], beta[i] -> q[4 * i ..]; tangent[4 * i ..], approach[i] (the approach angle of
 * q [rad]), conditioning[i]: the leg's self-motion at q (spidersym_stance_tangent) for the substrate of
 * outward unit normal `normal` (WORLD frame); [dbeta_lo[i], dbeta_hi[i]]: the changes of beta along that
 * tangent that keep every joint inside its limits tightened by `margin` (linearised), each joint moving at
 * most `trust` [rad]; always lo <= 0 <= hi (a joint already past a tightened limit may stay where it is),
 * +-HUGE_VAL where nothing bounds them. ok[i] = 1 where the foot is reached, every joint is inside its
 * limits, the conditioning exceeds min_conditioning and, when q_ref is not NULL, every joint is within
 * max_jump [rad] of q_ref[4 * i ..] (angles wrapped). Returns the number of legs with ok = 1, or a
 * negative error code. */
int {P}spidersym_stance_legs(int n, const int *legs, const double T_world_body[16], const double *p_world,
                          const double *beta, const double normal[3], const double *q_ref, double max_jump,
                          double margin, double trust, double min_conditioning, double *q, int *ok,
                          double *tangent, double *approach, double *conditioning, double *dbeta_lo,
                          double *dbeta_hi);

/* Batched forms, n items laid out one after the other (same per-item layout as above). */
int {P}spidersym_leg_fk_batch(int leg, long n, const double *q, double *T);
int {P}spidersym_leg_jacobian_batch(int leg, long n, const double *q, double *J);
int {P}spidersym_leg_ik_batch(int leg, long n, const double *p, const double *phi, double *q, int *valid);
int {P}spidersym_contact_ik_batch(int leg, long n, const double *T_world_body, const double *p_world,
                               const double *beta, const double *normal, double *q, double *spherical,
                               int *valid);
int {P}spidersym_robot_fk_batch(long n, const double *Q, double *feet);
int {P}spidersym_pitch_batch(int leg, long n, const double *p, const double *beta, const double *normal_body, double *phi,
                          int *valid);

#ifdef __cplusplus
}}
#endif

#endif /* {guard} */
"""


def api_source(model: SpiderModel, prefix: str, banner: str, functions: dict[str, ca.Function]) -> str:
    """``spidersym.c``."""
    P = prefix
    U = prefix.upper()
    sz_arg = max(f.sz_arg() for f in functions.values())
    sz_res = max(f.sz_res() for f in functions.values())
    sz_iw = max(1, max(f.sz_iw() for f in functions.values()))
    sz_w = max(1, max(f.sz_w() for f in functions.values()))
    mounts = ", ".join(_f(a) for a in model.mount_angles)
    return f"""{banner}
#include <math.h>

#include "{P}spidersym.h"
#include "{P}spidersym_kinematics.h"

/* Work-array sizes of the CasADi functions (the largest over all of them). */
#define SZ_ARG {sz_arg}
#define SZ_RES {sz_res}
#define SZ_IW {sz_iw}
#define SZ_W {sz_w}

static const double mount_angle[8] = {{{mounts}}};

#define WORK \\
  const casadi_real *arg[SZ_ARG]; \\
  casadi_real *res[SZ_RES]; \\
  casadi_int iw[SZ_IW]; \\
  casadi_real w[SZ_W]

/* column-major (CasADi) <-> row-major (this API) */
static void col_to_row(const double *c, double *r, int rows, int cols) {{
  int i, j;
  for (i = 0; i < rows; ++i)
    for (j = 0; j < cols; ++j) r[cols * i + j] = c[rows * j + i];
}}

static void row_to_col(const double *r, double *c, int rows, int cols) {{
  int i, j;
  for (i = 0; i < rows; ++i)
    for (j = 0; j < cols; ++j) c[rows * j + i] = r[cols * i + j];
}}

double {P}spidersym_mount_angle(int leg) {{
  return (leg < 0 || leg >= 8) ? 0.0 : mount_angle[leg];
}}

int {P}spidersym_leg_fk(int leg, const double q[4], double T[16]) {{
  double Tc[16];
  WORK;
  if (leg < 0 || leg >= 8) return {U}SPIDERSYM_EBADLEG;
  if (!q || !T) return {U}SPIDERSYM_EBADARG;
  arg[0] = &mount_angle[leg];
  arg[1] = q;
  res[0] = Tc;
  if ({P}leg_fk(arg, res, iw, w, 0)) return {U}SPIDERSYM_EINTERNAL;
  col_to_row(Tc, T, 4, 4);
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_leg_jacobian(int leg, const double q[4], double J[12]) {{
  double Jc[12];
  WORK;
  if (leg < 0 || leg >= 8) return {U}SPIDERSYM_EBADLEG;
  if (!q || !J) return {U}SPIDERSYM_EBADARG;
  arg[0] = &mount_angle[leg];
  arg[1] = q;
  res[0] = Jc;
  if ({P}leg_jacobian(arg, res, iw, w, 0)) return {U}SPIDERSYM_EINTERNAL;
  col_to_row(Jc, J, 3, 4);
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_leg_ik(int leg, const double p[3], double phi, double q[16], int valid[4]) {{
  double v[4];
  int j, n = 0;
  WORK;
  if (leg < 0 || leg >= 8) return {U}SPIDERSYM_EBADLEG;
  if (!p || !q || !valid) return {U}SPIDERSYM_EBADARG;
  arg[0] = &mount_angle[leg];
  arg[1] = p;
  arg[2] = &phi;
  res[0] = q; /* column j of the 4x4 CasADi output = branch j = q[4j .. 4j+3] */
  res[1] = v;
  if ({P}leg_ik(arg, res, iw, w, 0)) return {U}SPIDERSYM_EINTERNAL;
  for (j = 0; j < 4; ++j) {{
    valid[j] = v[j] > 0.5;
    n += valid[j];
  }}
  return n;
}}

int {P}spidersym_contact_ik(int leg, const double T_world_body[16], const double p_world[3], double beta,
                         const double normal[3], double q[4], double spherical[3]) {{
  double Tc[16], v;
  WORK;
  if (leg < 0 || leg >= 8) return {U}SPIDERSYM_EBADLEG;
  if (!T_world_body || !p_world || !normal || !q || !spherical) return {U}SPIDERSYM_EBADARG;
  row_to_col(T_world_body, Tc, 4, 4);
  arg[0] = Tc;
  arg[1] = &mount_angle[leg];
  arg[2] = p_world;
  arg[3] = &beta;
  arg[4] = normal;
  res[0] = q;
  res[1] = spherical;
  res[2] = &v;
  if ({P}contact_ik(arg, res, iw, w, 0)) return {U}SPIDERSYM_EINTERNAL;
  return v > 0.5 ? {U}SPIDERSYM_OK : {U}SPIDERSYM_EUNREACHABLE;
}}

int {P}spidersym_robot_fk(const double Q[32], double feet[24]) {{
  WORK;
  if (!Q || !feet) return {U}SPIDERSYM_EBADARG;
  arg[0] = Q; /* row k of the 8x4 row-major Q = column k of CasADi's 4x8 */
  res[0] = feet;
  if ({P}robot_fk(arg, res, iw, w, 0)) return {U}SPIDERSYM_EINTERNAL;
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_robot_kinematics(const double Q[32], double T[128], double J[96]) {{
  int k, rc;
  if (!Q || !T || !J) return {U}SPIDERSYM_EBADARG;
  for (k = 0; k < 8; ++k) {{
    if ((rc = {P}spidersym_leg_fk(k, Q + 4 * k, T + 16 * k)) != {U}SPIDERSYM_OK) return rc;
    if ((rc = {P}spidersym_leg_jacobian(k, Q + 4 * k, J + 12 * k)) != {U}SPIDERSYM_OK) return rc;
  }}
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_contact_ik_legs(int n, const int *legs, const double T_world_body[16], const double *p_world,
                              const double *beta, const double normal[3], double *q, double *spherical, int *valid) {{
  int i, rc;
  if (n < 0 || !legs || !valid) return {U}SPIDERSYM_EBADARG;
  for (i = 0; i < n; ++i) {{
    rc = {P}spidersym_contact_ik(legs[i], T_world_body, p_world + 3 * i, beta[i], normal, q + 4 * i, spherical + 3 * i);
    if (rc < 0) return rc;
    valid[i] = rc == {U}SPIDERSYM_OK;
  }}
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_stance_tangent(int leg, const double q[4], const double normal_body[3], double tangent[4],
                             double *sin_beta, double *conditioning) {{
  WORK;
  if (leg < 0 || leg >= 8) return {U}SPIDERSYM_EBADLEG;
  if (!q || !normal_body || !tangent || !sin_beta || !conditioning) return {U}SPIDERSYM_EBADARG;
  arg[0] = &mount_angle[leg];
  arg[1] = q;
  arg[2] = normal_body;
  res[0] = tangent;
  res[1] = sin_beta;
  res[2] = conditioning;
  if ({P}stance_tangent(arg, res, iw, w, 0)) return {U}SPIDERSYM_EINTERNAL;
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_stance_tangents(int n, const int *legs, const double *q, const double normal_body[3], double *tangent,
                              double *sin_beta, double *conditioning) {{
  int i, rc;
  if (n < 0 || !legs || !q || !tangent || !sin_beta || !conditioning) return {U}SPIDERSYM_EBADARG;
  for (i = 0; i < n; ++i)
    if ((rc = {P}spidersym_stance_tangent(legs[i], q + 4 * i, normal_body, tangent + 4 * i, sin_beta + i,
                                       conditioning + i)) != {U}SPIDERSYM_OK)
      return rc;
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_pitch(int leg, const double p[3], double beta, const double normal_body[3], double *phi) {{
  double v;
  WORK;
  if (leg < 0 || leg >= 8) return {U}SPIDERSYM_EBADLEG;
  if (!p || !normal_body || !phi) return {U}SPIDERSYM_EBADARG;
  arg[0] = &mount_angle[leg];
  arg[1] = p;
  arg[2] = &beta;
  arg[3] = normal_body;
  res[0] = phi;
  res[1] = &v;
  if ({P}pitch(arg, res, iw, w, 0)) return {U}SPIDERSYM_EINTERNAL;
  return v > 0.5 ? {U}SPIDERSYM_OK : {U}SPIDERSYM_EUNREACHABLE;
}}

int {P}spidersym_stance_legs(int n, const int *legs, const double T_world_body[16], const double *p_world,
                          const double *beta, const double normal[3], const double *q_ref, double max_jump,
                          double margin, double trust, double min_conditioning, double *q, int *ok,
                          double *tangent, double *approach, double *conditioning, double *dbeta_lo,
                          double *dbeta_hi) {{
  static const double lower[4] = {{{U}SPIDERSYM_THETA1_MIN, {U}SPIDERSYM_THETA2_MIN, {U}SPIDERSYM_THETA3_MIN,
                                  {U}SPIDERSYM_THETA4_MIN}};
  static const double upper[4] = {{{U}SPIDERSYM_THETA1_MAX, {U}SPIDERSYM_THETA2_MAX, {U}SPIDERSYM_THETA3_MAX,
                                  {U}SPIDERSYM_THETA4_MAX}};
  const double *R = T_world_body;
  double nb[3], sph[3], *qi, *gi, lo, hi, room_lo, room_hi, sb;
  int i, j, rc, count = 0;
  if (n < 0 || !legs || !T_world_body || !p_world || !beta || !normal || !q || !ok || !tangent || !approach ||
      !conditioning || !dbeta_lo || !dbeta_hi)
    return {U}SPIDERSYM_EBADARG;
  for (j = 0; j < 3; ++j) nb[j] = R[j] * normal[0] + R[4 + j] * normal[1] + R[8 + j] * normal[2]; /* R^T n */
  for (i = 0; i < n; ++i) {{
    qi = q + 4 * i;
    rc = {P}spidersym_contact_ik(legs[i], T_world_body, p_world + 3 * i, beta[i], normal, qi, sph);
    if (rc < 0) return rc;
    ok[i] = rc == {U}SPIDERSYM_OK;
    for (j = 0; j < 4; ++j) {{
      if (!(qi[j] >= lower[j] && qi[j] <= upper[j])) ok[i] = 0;
      if (q_ref && !(fabs(remainder(qi[j] - q_ref[4 * i + j], 2.0 * 3.14159265358979323846)) < max_jump)) ok[i] = 0;
    }}
    gi = tangent + 4 * i;
    rc = {P}spidersym_stance_tangent(legs[i], qi, nb, gi, &sb, conditioning + i);
    if (rc < 0) return rc;
    approach[i] = asin(fmin(fmax(sb, -1.0), 1.0));
    if (!(conditioning[i] > min_conditioning)) ok[i] = 0;
    for (j = 0; j < 4; ++j)
      if (!isfinite(gi[j])) ok[i] = 0;
    count += ok[i];
    room_lo = -HUGE_VAL;
    room_hi = HUGE_VAL;
    for (j = 0; j < 4; ++j) {{
      lo = fmin(fmax(lower[j] + margin - qi[j], -trust), 0.0); /* lo <= g_j dbeta <= hi */
      hi = fmax(fmin(upper[j] - margin - qi[j], trust), 0.0);
      if (gi[j] > 0.0) {{
        room_lo = fmax(room_lo, lo / gi[j]);
        room_hi = fmin(room_hi, hi / gi[j]);
      }} else if (gi[j] < 0.0) {{
        room_lo = fmax(room_lo, hi / gi[j]);
        room_hi = fmin(room_hi, lo / gi[j]);
      }}
    }}
    dbeta_lo[i] = room_lo;
    dbeta_hi[i] = room_hi;
  }}
  return count;
}}

int {P}spidersym_leg_fk_batch(int leg, long n, const double *q, double *T) {{
  long k;
  int rc;
  if (n < 0) return {U}SPIDERSYM_EBADARG;
  for (k = 0; k < n; ++k)
    if ((rc = {P}spidersym_leg_fk(leg, q + 4 * k, T + 16 * k)) != {U}SPIDERSYM_OK) return rc;
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_leg_jacobian_batch(int leg, long n, const double *q, double *J) {{
  long k;
  int rc;
  if (n < 0) return {U}SPIDERSYM_EBADARG;
  for (k = 0; k < n; ++k)
    if ((rc = {P}spidersym_leg_jacobian(leg, q + 4 * k, J + 12 * k)) != {U}SPIDERSYM_OK) return rc;
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_leg_ik_batch(int leg, long n, const double *p, const double *phi, double *q, int *valid) {{
  long k;
  int rc;
  if (n < 0) return {U}SPIDERSYM_EBADARG;
  for (k = 0; k < n; ++k)
    if ((rc = {P}spidersym_leg_ik(leg, p + 3 * k, phi[k], q + 16 * k, valid + 4 * k)) < 0) return rc;
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_contact_ik_batch(int leg, long n, const double *T_world_body, const double *p_world,
                               const double *beta, const double *normal, double *q, double *spherical,
                               int *valid) {{
  long k;
  int rc;
  if (n < 0) return {U}SPIDERSYM_EBADARG;
  for (k = 0; k < n; ++k) {{
    rc = {P}spidersym_contact_ik(leg, T_world_body + 16 * k, p_world + 3 * k, beta[k], normal + 3 * k, q + 4 * k,
                             spherical + 3 * k);
    if (rc < 0) return rc;
    valid[k] = rc == {U}SPIDERSYM_OK;
  }}
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_robot_fk_batch(long n, const double *Q, double *feet) {{
  long k;
  int rc;
  if (n < 0) return {U}SPIDERSYM_EBADARG;
  for (k = 0; k < n; ++k)
    if ((rc = {P}spidersym_robot_fk(Q + 32 * k, feet + 24 * k)) != {U}SPIDERSYM_OK) return rc;
  return {U}SPIDERSYM_OK;
}}

int {P}spidersym_pitch_batch(int leg, long n, const double *p, const double *beta, const double *normal_body, double *phi,
                          int *valid) {{
  long k;
  int rc;
  if (n < 0) return {U}SPIDERSYM_EBADARG;
  for (k = 0; k < n; ++k) {{
    rc = {P}spidersym_pitch(leg, p + 3 * k, beta[k], normal_body + 3 * k, phi + k);
    if (rc < 0) return rc;
    valid[k] = rc == {U}SPIDERSYM_OK;
  }}
  return {U}SPIDERSYM_OK;
}}
"""
