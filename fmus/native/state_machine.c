/* Allowed states per call: the FMI 2.0.4 Co-Simulation state table, for an FMU that never
 * runs a step asynchronously (so stepInProgress and stepCanceled never occur). */
#include "state_machine.h"

#include <stdio.h>
#include <string.h>

#define ANY_LIVE (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | \
                  STATE_TERMINATED | STATE_ERROR)

static const unsigned ALLOWED[CALL_COUNT] = {
    [CALL_SETUP_EXPERIMENT] = STATE_INSTANTIATED,
    [CALL_ENTER_INITIALIZATION] = STATE_INSTANTIATED,
    [CALL_EXIT_INITIALIZATION] = STATE_INITIALIZATION_MODE,
    [CALL_TERMINATE] = STATE_STEP_COMPLETE,
    [CALL_RESET] = ANY_LIVE,
    [CALL_GET] = STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | STATE_TERMINATED | STATE_ERROR,
    [CALL_SET] = STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE,
    [CALL_DO_STEP] = STATE_STEP_COMPLETE,
    [CALL_CANCEL_STEP] = 0, /* no step is ever in progress */
    [CALL_GET_STATUS] = STATE_STEP_COMPLETE | STATE_TERMINATED,
    [CALL_GET_FMU_STATE] = STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE |
                           STATE_TERMINATED,
    [CALL_SET_FMU_STATE] = ANY_LIVE,
    [CALL_FREE_FMU_STATE] = ANY_LIVE,
    [CALL_SERIALIZE] = ANY_LIVE,
    [CALL_DESERIALIZE] = ANY_LIVE,
    [CALL_SET_DEBUG_LOGGING] = ANY_LIVE,
    [CALL_SET_INPUT_DERIVATIVES] = STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE,
    [CALL_GET_OUTPUT_DERIVATIVES] = STATE_STEP_COMPLETE | STATE_TERMINATED | STATE_ERROR,
};

static const struct { FmuState state; const char *name; } NAMES[] = {
    {STATE_INSTANTIATED, "instantiated"}, {STATE_INITIALIZATION_MODE, "initializationMode"},
    {STATE_STEP_COMPLETE, "stepComplete"}, {STATE_TERMINATED, "terminated"},
    {STATE_ERROR, "error"}, {STATE_FATAL, "fatal"},
};

int state_allows(FmuState state, FmiCall call) { return (ALLOWED[call] & (unsigned)state) != 0; }

const char *state_name(FmuState state)
{
    for (unsigned i = 0; i < sizeof NAMES / sizeof NAMES[0]; i++)
        if (NAMES[i].state == state) return NAMES[i].name;
    return "unknown";
}

const char *allowed_states(FmiCall call, char *buffer, unsigned size)
{
    buffer[0] = 0;
    for (unsigned i = 0; i < sizeof NAMES / sizeof NAMES[0]; i++) {
        if (!(ALLOWED[call] & (unsigned)NAMES[i].state)) continue;
        size_t used = strlen(buffer);
        snprintf(buffer + used, size - used, "%s%s", used ? ", " : "", NAMES[i].name);
    }
    if (!buffer[0]) snprintf(buffer, size, "none");
    return buffer;
}
