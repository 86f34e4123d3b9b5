/* What both FMI 3.0 binaries share beyond fmi_core.c (fmi3_shared.c). */
#ifndef PNEUMAROLL_FMI3_SHARED_H
#define PNEUMAROLL_FMI3_SHARED_H

#include "fmi3Functions.h"
#include "fmi_core.h"

/* An instantiation asking for what these FMUs do not have (event mode, intermediate variables):
 * logged, 1; else 0. */
int refused_instantiation(Instance *inst, int event_mode_used, size_t n_required);

/* A get or set of a type this FMU has no variable of: any value reference is a call error. */
fmi3Status no_such_type(fmi3Instance instance, const char *function, int setting, size_t n,
                        const fmi3ValueReference vr[]);

#endif
