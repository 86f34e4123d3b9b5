/* The FMI 2.0 Co-Simulation state machine (FMI 2.0.4, section 4.2.4): which call is allowed in
 * which state.  A call refused here returns fmi2Error and changes nothing. */
#ifndef PNEUMAROLL_STATE_MACHINE_H
#define PNEUMAROLL_STATE_MACHINE_H

typedef enum {
    STATE_INSTANTIATED = 1 << 0,
    STATE_INITIALIZATION_MODE = 1 << 1,
    STATE_STEP_COMPLETE = 1 << 2,
    STATE_TERMINATED = 1 << 3,
    STATE_ERROR = 1 << 4,
    STATE_FATAL = 1 << 5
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

/* Non-zero when `call` is allowed in `state`. */
int state_allows(FmuState state, FmiCall call);

/* "instantiated", "initializationMode" ... */
const char *state_name(FmuState state);

/* The states a call is allowed in, as a readable list ("stepComplete"). */
const char *allowed_states(FmiCall call, char *buffer, unsigned size);

#endif
