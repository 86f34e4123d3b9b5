/* The Python-free logic every FMU binary shares (see fmi_core.h): what differs between the
 * versions comes from FMU_RULES, defined by the version's file.  Nothing here is written after
 * an instance is made except that instance: instances share nothing. */
#include "fmi_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The core of an instance: its first member, or the first member of its first member (C11
 * 6.7.2.1: a pointer to a structure, converted, points to its first member). */
FmuCore *core_of(Instance *inst) { return (FmuCore *)(void *)inst; }

/* ------------------------------------------------------------------------ logging */

static const char *category_of(int status)
{
    static const char *const names[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                        "logStatusError", "logStatusFatal"};
    return status >= FMU_OK && status <= FMU_FATAL ? names[status] : "logAll";
}

void emit(Instance *inst, int status, const char *category, const char *text)
{
    if (status == FMU_OK && !core_of(inst)->logging_on) return;
    FMU_RULES.log(inst, status, category && category[0] ? category : category_of(status), text);
}

void say(Instance *inst, int status, const char *format, ...)
{
    char text[2048];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    emit(inst, status, NULL, text);
}

/* ---------------------------------------------------------------- the instance */

Instance *instance_of(void *handle)
{
    Instance *inst = handle;
    return inst && core_of(inst)->magic == FMU_RULES.instance_magic ? inst : NULL;
}

static const char *state_name(unsigned state)
{
    for (const FmuStateName *s = FMU_RULES.state_names; s->name; s++)
        if (s->state == state) return s->name;
    return "unknown";
}

/* The states a call is allowed in, as a readable list. */
static const char *allowed_states(unsigned call, char *buffer, size_t size)
{
    buffer[0] = 0;
    for (const FmuStateName *s = FMU_RULES.state_names; s->name; s++) {
        if (!(FMU_RULES.allowed[call] & s->state)) continue;
        size_t used = strlen(buffer);
        snprintf(buffer + used, size - used, "%s%s", used ? ", " : "", s->name);
    }
    if (!buffer[0]) snprintf(buffer, size, "none");
    return buffer;
}

Instance *checked(void *handle, const char *function, unsigned call)
{
    Instance *inst = instance_of(handle);
    if (!inst) return NULL;
    unsigned state = core_of(inst)->state;
    if (!(FMU_RULES.allowed[call] & state)) {
        char allowed[200];
        say(inst, FMU_ERROR, "%s: not allowed in state %s (allowed in: %s); nothing changed",
            function, state_name(state), allowed_states(call, allowed, sizeof allowed));
        return NULL;
    }
    return inst;
}

int refuse(void *handle, const char *function, const char *why)
{
    Instance *inst = instance_of(handle);
    if (inst) say(inst, FMU_ERROR, "%s: not supported (%s)", function, why);
    return FMU_ERROR;
}

Instance *new_core(size_t size, const char *name, int visible, int logging_on)
{
    Instance *inst = calloc(1, size);
    if (!inst) return NULL;
    FmuCore *core = core_of(inst);
    core->magic = FMU_RULES.instance_magic;
    /* A copy (no strdup: plain C11, so the sources compile with any C compiler). */
    size_t n = strlen(name ? name : "") + 1;
    if ((core->name = malloc(n))) memcpy(core->name, name ? name : "", n);
    core->visible = visible;
    core->logging_on = logging_on;
    core->state = FMU_INSTANTIATED;
    return inst;
}

void free_core(Instance *inst)
{
    FmuCore *core = core_of(inst);
    free(core->name);
    core->magic = 0;
    free(inst);
}

/* ---------------------------------------------------------------- common checks */

int set_debug_logging(void *handle, const char *function, unsigned call, int on)
{
    Instance *inst = checked(handle, function, call);
    if (!inst) return FMU_ERROR;
    core_of(inst)->logging_on = on;
    return FMU_OK;
}

int bad_experiment(Instance *inst, const char *function, double start, int stop_defined, double stop)
{
    if (isfinite(start) && (!stop_defined || (isfinite(stop) && stop >= start))) return 0;
    say(inst, FMU_ERROR, "%s: startTime %g and stopTime %g must be finite with stopTime >= startTime; "
        "nothing changed", function, start, stop_defined ? stop : start);
    return 1;
}

int bad_step(Instance *inst, const char *function, double t, double h)
{
    if (isfinite(t) && isfinite(h) && h > 0.0) return 0;
    say(inst, FMU_ERROR, "%s: currentCommunicationPoint (%g) must be finite and communicationStepSize "
        "(%g) finite and > 0; nothing changed", function, t, h);
    return 1;
}

/* Any other code (12345, or the intermediate update's, outside a step) would leave the
 * instance in a state no call leads out of. */
int saved_in(long machine)
{
    const long codes[] = {-1, FMU_INSTANTIATED, FMU_INITIALIZATION, FMU_STEP, FMU_TERMINATED,
                          FMU_BROKEN};
    for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
        if (machine == codes[i]) return 1;
    return 0;
}

int no_variable(Instance *inst, const char *function, unsigned vr)
{
    say(inst, FMU_ERROR, "%s: no variable has value reference %u; nothing changed", function, vr);
    return 1;
}

int not_settable(Instance *inst, const char *function, const char *name, unsigned vr, const char *what)
{
    say(inst, FMU_ERROR, "%s: variable %s (value reference %u) is %s; only inputs and parameters "
        "can be set; nothing changed", function, name, vr, what);
    return 1;
}

int fixed_parameter(Instance *inst, const char *function, const char *name, unsigned vr,
                    const char *exit_call)
{
    say(inst, FMU_ERROR, "%s: parameter %s (value reference %u) is fixed: it can only be set "
        "before %s; nothing changed", function, name, vr, exit_call);
    return 1;
}

int bad_order(Instance *inst, const char *function, const char *name, int order, long max_order)
{
    if (order >= 1 && (max_order <= 0 || order <= max_order)) return 0;
    if (max_order > 0)
        say(inst, FMU_ERROR, "%s: order %d of %s is outside 1 ... %ld (maxOutputDerivativeOrder); "
            "nothing changed", function, order, name, max_order);
    else
        say(inst, FMU_ERROR, "%s: order %d of %s must be 1 or more; nothing changed", function, order, name);
    return 1;
}
