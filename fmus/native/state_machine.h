/* The FMI 2.0 Co-Simulation state machine (FMI 2.0.4, section 4.2.4): which call is allowed in
 * which state.  A call refused here returns fmi2Error and changes nothing (fmi_core.c's
 * checked() reads these tables through FMU_RULES). */
#ifndef PNEUMAROLL_STATE_MACHINE_H
#define PNEUMAROLL_STATE_MACHINE_H

#include "fmi_core.h"

typedef enum {
    STATE_INSTANTIATED = FMU_INSTANTIATED,
    STATE_INITIALIZATION_MODE = FMU_INITIALIZATION,
    STATE_STEP_COMPLETE = FMU_STEP,
    STATE_TERMINATED = FMU_TERMINATED,
    STATE_ERROR = FMU_BROKEN,
    STATE_FATAL = FMU_FATAL_STATE
} FmuState;

/* A discarded step leaves these FMUs where they were before it (the slave restores its state
 * itself), so fmi2Discard from fmi2DoStep keeps the instance in stepComplete: the master may
 * retry with other inputs or a shorter step, as after fmi2SetFMUstate to the step's start. */

typedef enum {
    CALL_SETUP_EXPERIMENT, CALL_ENTER_INITIALIZATION, CALL_EXIT_INITIALIZATION, CALL_TERMINATE,
    CALL_RESET, CALL_GET, CALL_SET, CALL_DO_STEP, CALL_CANCEL_STEP, CALL_GET_STATUS,
    CALL_GET_FMU_STATE, CALL_SET_FMU_STATE, CALL_FREE_FMU_STATE, CALL_SERIALIZE,
    CALL_DESERIALIZE, CALL_SET_DEBUG_LOGGING, CALL_SET_INPUT_DERIVATIVES,
    CALL_GET_OUTPUT_DERIVATIVES, CALL_COUNT
} FmiCall;

/* Per call: the states it is allowed in. */
extern const unsigned FMI2_ALLOWED[CALL_COUNT];

/* "instantiated", "initializationMode" ...; ends with {0, NULL}. */
extern const FmuStateName FMI2_STATE_NAMES[];

#endif
