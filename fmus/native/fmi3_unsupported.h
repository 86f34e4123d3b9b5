/* The FMI 3.0 functions the project's FMUs refuse (fmi3_unsupported.c). */
#ifndef PNEUMAROLL_FMI3_UNSUPPORTED_H
#define PNEUMAROLL_FMI3_UNSUPPORTED_H

#include "fmi3Functions.h"

/* A get or set of a type this FMU has no variable of: any value reference is a call error. */
fmi3Status no_such_type(fmi3Instance instance, const char *function, int setting, size_t n,
                        const fmi3ValueReference vr[]);

#endif
