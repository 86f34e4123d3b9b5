/* What the FMI 2.0 binaries share beyond fmi_core.c (fmi2_shared.c). */
#ifndef PNEUMAROLL_FMI2_SHARED_H
#define PNEUMAROLL_FMI2_SHARED_H

#include "fmi2Functions.h"

/* Hand one message to the host's logger (none given: nothing). */
void fmi2_log(const fmi2CallbackFunctions *callbacks, const char *name, int status, const char *category,
              const char *text);

#endif
