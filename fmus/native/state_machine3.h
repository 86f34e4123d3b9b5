/* The FMI 3.0 Co-Simulation state machine (FMI 3.0.2, section 4.2.2) of the project's FMUs: which
 * call is allowed in which state, shared by the Python binary (fmi3_cs.c) and the native one
 * (fmi3_model.c).  A call refused here returns fmi3Error and changes nothing (fmi_core.c's
 * checked() reads these tables through FMU_RULES). */
#ifndef PNEUMAROLL_STATE_MACHINE3_H
#define PNEUMAROLL_STATE_MACHINE3_H

#include "fmi_core.h"

/* The FMI 3.0 Co-Simulation states these FMUs go through (no event mode, no configuration
 * mode: hasEventMode is false and there are no structural parameters).  The bits are those of
 * the FMI 2.0 binaries' states (fmi_core.h), so a state serialised by either carries the same code. */
typedef enum {
    S_INSTANTIATED = FMU_INSTANTIATED, S_INITIALIZATION = FMU_INITIALIZATION, S_STEP = FMU_STEP,
    S_TERMINATED = FMU_TERMINATED, S_ERROR = FMU_BROKEN, S_FATAL = FMU_FATAL_STATE, S_INTERMEDIATE = 1 << 6
} State;

typedef enum {
    C_ENTER_INIT, C_EXIT_INIT, C_TERMINATE, C_RESET, C_GET, C_SET, C_DO_STEP, C_GET_STATE,
    C_SET_STATE, C_FREE_STATE, C_SERIALIZE, C_DESERIALIZE, C_DEBUG_LOGGING, C_OUTPUT_DERIVATIVES,
    C_COUNT
} Call;

/* Per call: the states it is allowed in. */
extern const unsigned FMI3_ALLOWED[C_COUNT];

/* "Instantiated", "Initialization Mode" ...; ends with {0, NULL}. */
extern const FmuStateName FMI3_STATE_NAMES[];

#endif
