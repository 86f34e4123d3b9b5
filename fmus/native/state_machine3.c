/* Allowed states per call: FMI 3.0.2, section 4.2.2 (Co-Simulation state machine), for an FMU
 * without event mode. */
#include "state_machine3.h"

#define S_LIVE (S_INSTANTIATED | S_INITIALIZATION | S_STEP | S_TERMINATED | S_ERROR)

const unsigned FMI3_ALLOWED[C_COUNT] = {
    [C_ENTER_INIT] = S_INSTANTIATED,
    [C_EXIT_INIT] = S_INITIALIZATION,
    [C_TERMINATE] = S_STEP,
    [C_RESET] = S_LIVE,
    [C_GET] = S_INITIALIZATION | S_STEP | S_TERMINATED | S_ERROR | S_INTERMEDIATE,
    [C_SET] = S_INSTANTIATED | S_INITIALIZATION | S_STEP | S_INTERMEDIATE,
    [C_DO_STEP] = S_STEP,
    [C_GET_STATE] = S_INSTANTIATED | S_INITIALIZATION | S_STEP | S_TERMINATED | S_ERROR,
    [C_SET_STATE] = S_LIVE,
    [C_FREE_STATE] = S_LIVE,
    [C_SERIALIZE] = S_LIVE,
    [C_DESERIALIZE] = S_LIVE,
    [C_DEBUG_LOGGING] = S_LIVE,
    [C_OUTPUT_DERIVATIVES] = S_STEP,
};

const FmuStateName FMI3_STATE_NAMES[] = {
    {S_INSTANTIATED, "Instantiated"}, {S_INITIALIZATION, "Initialization Mode"},
    {S_STEP, "Step Mode"}, {S_TERMINATED, "Terminated"}, {S_ERROR, "error"},
    {S_FATAL, "fatal"}, {S_INTERMEDIATE, "Intermediate Update Mode"}, {0, NULL},
};
