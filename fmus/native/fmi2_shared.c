/* What the FMI 2.0 binaries share beyond fmi_core.c: the host's logger, and the calls whose
 * answer needs nothing of the model: the platform and version, debug logging, the status
 * queries (the time of the last successful step, "not terminated"), and the calls these FMUs
 * refuse (asynchronous steps, directional derivatives).  Shared by the Python binary
 * (fmi2_cs.c) and the native one (fmi2_model.c); Python-free. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_shared.h"
#include "fmi_core.h"
#include "state_machine.h"

/* Hand one message to the host; '%' is doubled because the FMI logger takes a format. */
void fmi2_log(const fmi2CallbackFunctions *callbacks, const char *name, int status, const char *category,
              const char *text)
{
    if (!callbacks->logger) return;
    size_t n = strlen(text), percents = 0;
    for (size_t i = 0; i < n; i++) percents += text[i] == '%';
    char *escaped = malloc(n + percents + 1);
    if (!escaped) return;
    char *out = escaped;
    for (size_t i = 0; i < n; i++) {
        *out++ = text[i];
        if (text[i] == '%') *out++ = '%';
    }
    *out = 0;
    callbacks->logger(callbacks->componentEnvironment, name, (fmi2Status)status, category, escaped);
    free(escaped);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[])
{
    (void)n; (void)categories;
    return set_debug_logging(c, "fmi2SetDebugLogging", CALL_SET_DEBUG_LOGGING, on != fmi2False);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return checked(c, "fmi2CancelStep", CALL_CANCEL_STEP) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[], size_t n_unknown,
                                        const fmi2ValueReference known[], size_t n_known,
                                        const fmi2Real dv_known[], fmi2Real dv_unknown[])
{
    (void)unknown; (void)n_unknown; (void)known; (void)n_known; (void)dv_known; (void)dv_unknown;
    return refuse(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

/* ----------------------------------------------------------------------- status */

/* The instance for a status query of kind s, which must be `provided`; NULL for a refused
   query. *status says what to return: fmi2OK with an instance, else fmi2Error or fmi2Discard. */
static Instance *status_instance(fmi2Component c, const char *function, fmi2StatusKind s,
                                 fmi2StatusKind provided, const void *value, fmi2Status *status)
{
    Instance *inst = checked(c, function, CALL_GET_STATUS);
    *status = fmi2Error;
    if (inst && !value) {
        say(inst, fmi2Error, "%s: NULL value pointer", function);
        return NULL;
    }
    if (inst && s != provided) {
        say(inst, fmi2Discard, "%s: status kind %d is not provided", function, (int)s);
        *status = fmi2Discard;
        return NULL;
    }
    if (inst) *status = fmi2OK;
    return inst;
}

/* A status query of a type for which this FMU provides no kind: fmi2Discard, the reason logged. */
static fmi2Status status_not_provided(fmi2Component c, const char *function, fmi2StatusKind s,
                                      const char *why)
{
    Instance *inst = checked(c, function, CALL_GET_STATUS);
    if (!inst) return fmi2Error;
    say(inst, fmi2Discard, "%s: status kind %d is not provided%s", function, (int)s, why);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)value;
    return status_not_provided(c, "fmi2GetStatus", s, " (steps never run asynchronously)");
}

/* The two kinds provided: the time of the last successful step, and "terminated". */
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    fmi2Status status;
    Instance *inst = status_instance(c, "fmi2GetRealStatus", s, fmi2LastSuccessfulTime, value, &status);
    if (inst) *value = core_of(inst)->time;
    return status;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    fmi2Status status;
    Instance *inst = status_instance(c, "fmi2GetBooleanStatus", s, fmi2Terminated, value, &status);
    if (inst) *value = fmi2False; /* the slave never asks to end the simulation */
    return status;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)value;
    return status_not_provided(c, "fmi2GetIntegerStatus", s, "");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)value;
    return status_not_provided(c, "fmi2GetStringStatus", s, "");
}
