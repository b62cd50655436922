/* The model parameter of the C API's units (spidersym.c, spidersym_robot.c, spidersym_statics.c): internal to
 * the bundle.
 *
 * This file is a template of `spidersym codegen`, copied into every generated bundle as it stands (a prefix
 * renames the spidersym_ / SPIDERSYM_ identifiers). A parametric build takes the model as
 * `const spidersym_params *P`; a specialised build (SPIDERSYM_SPECIALISED) has its parameters in a constant,
 * and its legs' mount directions (the kernels' input `mount`) in SPIDERSYM_MOUNT_DIRECTIONS.
 */
#ifndef SPIDERSYM_INTERNAL_H
#define SPIDERSYM_INTERNAL_H

#include "spidersym.h"

#ifdef SPIDERSYM_SPECIALISED
static const spidersym_params spidersym_model_params = SPIDERSYM_MODEL_PARAMS;
#define P (&spidersym_model_params)
#define PARAMS_ONLY void
#define PARAMS_ARG
#define PARAMS_PASS
#define CHECK_P
#else
#define PARAMS_ONLY const spidersym_params *P
#define PARAMS_ARG const spidersym_params *P,
#define PARAMS_PASS P,
#define CHECK_P \
  if (!P) return SPIDERSYM_EBADARG
#endif

/* @MOUNT_DIRECTIONS@ */

#define TWO_PI 6.28318530717958647692

#endif
