/* @BANNER@ */
/*
 * Plain C API of the spidersym kinematics.
 *
 * Frames (standard Denavit-Hartenberg, docs/conventions.md of spidersym):
 *   body frame B: origin at the centre of the body plate, z_B dorsal, x_B forward;
 *   frame 4: the foot tip, x4 = approach vector along the metatarsus;
 *   world frame W: z opposite to gravity; contact frame 7: z7 = substrate outward normal,
 *   x7 = normalize(y_W x n) (the "uphill" direction of an incline).
 * Units: metres, radians, kilograms, newtons. Legs: index 0..n_legs-1, mounted at theta0 = mount_angle[k]
 * (by default 180/n + 360 k/n deg). Joints q = (theta1, theta2, theta3, theta4).
 *
 * Array layout: every matrix argument of this API is ROW-MAJOR, T[4 * i + j] = T(i, j), and an output does not
 * overlap an input. (The kernels in spidersym_kinematics.h take and give these matrices so; their others are
 * column-major, as manifest.json says.)
 *
 * Return codes: SPIDERSYM_OK (0) on success, positive for an IK outcome, negative for bad arguments (the
 * list below). An unreachable target leaves the nearest stretched/folded configuration, never NaN. Every
 * function is reentrant: no allocation, no mutable state.
 */
#ifndef SPIDERSYM_H
#define SPIDERSYM_H

#ifdef __cplusplus
extern "C" {
#endif

/* @BUILD@ */

/* @ERRORS@ */

#define SPIDERSYM_N_JOINTS 4
/* contact-IK candidates of a stance leg: 4 * pitch + branch (pitch 0 out, 1 in; branch 0..3 as leg_ik) */
#define SPIDERSYM_N_CANDIDATES 8
/* @MAX_LEGS@ */

/* The model: every parametric function takes it first. */
typedef struct spidersym_params {
/* @PARAMS_FIELDS@ */
} spidersym_params;

/* @MODEL@ */

/* @PROTOTYPES@ */

#ifdef __cplusplus
}
#endif

#endif /* SPIDERSYM_H */
