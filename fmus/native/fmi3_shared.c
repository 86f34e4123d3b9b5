/* The FMI 3.0 calls both FMI 3.0 binaries answer alike: the version, debug logging, the checks of
 * an instantiation's requests, and the functions the project's FMUs export but do not offer
 * (their modelDescription says so: Co-Simulation only, no event mode, no clocks, no integer or
 * binary variables, no directional derivatives), each refused with fmi3Error and the reason
 * logged.  Shared by the Python binary (fmi3_cs.c) and the native one (fmi3_model.c);
 * Python-free. */
#include "fmi3Functions.h"
#include "fmi3_shared.h"
#include "state_machine3.h"

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String categories[])
{
    (void)n; (void)categories;
    return set_debug_logging(instance, "fmi3SetDebugLogging", C_DEBUG_LOGGING, on);
}

int refused_instantiation(Instance *inst, int event_mode_used, size_t n_required)
{
    if (event_mode_used)
        say(inst, fmi3Error, "fmi3InstantiateCoSimulation: eventModeUsed is true, but this FMU has no "
            "event mode (hasEventMode=\"false\")");
    else if (n_required > 0)
        say(inst, fmi3Error, "fmi3InstantiateCoSimulation: %zu intermediate variables required, but this "
            "FMU provides no intermediate update", n_required);
    return event_mode_used || n_required > 0;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resource_path,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger)
{
    (void)name; (void)token; (void)resource_path; (void)visible; (void)logging_on;
    if (logger) logger(environment, fmi3Error, "logStatusError",
                       "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resource_path,
                                               fmi3Boolean visible, fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment environment,
                                               fmi3LogMessageCallback logger, fmi3ClockUpdateCallback clock,
                                               fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock)
{
    (void)name; (void)token; (void)resource_path; (void)visible; (void)logging_on; (void)clock;
    (void)lock; (void)unlock;
    if (logger) logger(environment, fmi3Error, "logStatusError",
                       "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}


#define NO_EVENT_MODE "hasEventMode is false"
fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{ return refuse(instance, "fmi3EnterEventMode", NO_EVENT_MODE); }
fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{ return refuse(instance, "fmi3EnterStepMode", NO_EVENT_MODE); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{ return refuse(instance, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates is false"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c,
                                    fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f)
{ (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; return refuse(instance, "fmi3UpdateDiscreteStates", NO_EVENT_MODE); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{ return refuse(instance, "fmi3EnterConfigurationMode", "no structural parameters"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{ return refuse(instance, "fmi3ExitConfigurationMode", "no structural parameters"); }


/* A type this FMU has no variable of: any value reference is a call error. */
fmi3Status no_such_type(fmi3Instance instance, const char *function, int setting, size_t n,
                               const fmi3ValueReference vr[])
{
    Instance *inst = checked(instance, function, setting ? C_SET : C_GET);
    if (!inst) return fmi3Error;
    if (n == 0) return fmi3OK;
    say(inst, fmi3Error, "%s: this FMU has no variable of this type (value reference %u); nothing changed",
        function, vr ? vr[0] : 0u);
    return fmi3Error;
}

#define OTHER_TYPE(T) \
    fmi3Status fmi3Get##T(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3##T v[], size_t nv) \
    { (void)v; (void)nv; return no_such_type(c, "fmi3Get" #T, 0, n, vr); } \
    fmi3Status fmi3Set##T(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3##T v[], size_t nv) \
    { (void)v; (void)nv; return no_such_type(c, "fmi3Set" #T, 1, n, vr); }
OTHER_TYPE(Float32)
OTHER_TYPE(Int8)
OTHER_TYPE(UInt8)
OTHER_TYPE(Int16)
OTHER_TYPE(UInt16)
OTHER_TYPE(Int32)
OTHER_TYPE(UInt32)
OTHER_TYPE(Int64)
OTHER_TYPE(UInt64)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary v[], size_t nv)
{ (void)sizes; (void)v; (void)nv; return no_such_type(c, "fmi3GetBinary", 0, n, vr); }
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv)
{ (void)sizes; (void)v; (void)nv; return no_such_type(c, "fmi3SetBinary", 1, n, vr); }
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{ (void)v; return no_such_type(c, "fmi3GetClock", 0, n, vr); }
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[])
{ (void)v; return no_such_type(c, "fmi3SetClock", 1, n, vr); }

#define NO_CLOCKS "this FMU has no clocks"
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[],
                                  fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)a; (void)q; return refuse(c, "fmi3GetIntervalDecimal", NO_CLOCKS); }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[],
                                   fmi3UInt64 b[], fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)a; (void)b; (void)q; return refuse(c, "fmi3GetIntervalFraction", NO_CLOCKS); }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[])
{ (void)vr; (void)n; (void)a; return refuse(c, "fmi3GetShiftDecimal", NO_CLOCKS); }
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[],
                                fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; return refuse(c, "fmi3GetShiftFraction", NO_CLOCKS); }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[])
{ (void)vr; (void)n; (void)a; return refuse(c, "fmi3SetIntervalDecimal", NO_CLOCKS); }
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                   const fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; return refuse(c, "fmi3SetIntervalFraction", NO_CLOCKS); }
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[])
{ (void)vr; (void)n; (void)a; return refuse(c, "fmi3SetShiftDecimal", NO_CLOCKS); }
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                const fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; return refuse(c, "fmi3SetShiftFraction", NO_CLOCKS); }
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t)
{ (void)clock; (void)t; return refuse(c, "fmi3ActivateModelPartition", "Co-Simulation only"); }


fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n)
{ (void)vr; (void)n; return refuse(c, "fmi3GetNumberOfVariableDependencies", "the dependencies are in modelDescription.xml"); }
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t a[],
                                       fmi3ValueReference b[], size_t d[], fmi3DependencyKind k[], size_t n)
{ (void)dependent; (void)a; (void)b; (void)d; (void)k; (void)n;
  return refuse(c, "fmi3GetVariableDependencies", "the dependencies are in modelDescription.xml"); }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[],
                                        size_t ns, fmi3Float64 out[], size_t no)
{ (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)out; (void)no;
  return refuse(c, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives is false"); }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[],
                                    size_t ns, fmi3Float64 out[], size_t no)
{ (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)out; (void)no;
  return refuse(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false"); }


/* Model Exchange functions: exported so that every importer can bind the library; refused. */
#define ME_ONLY "Co-Simulation only"
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return refuse(c, "fmi3EnterContinuousTimeMode", ME_ONLY); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_set, fmi3Boolean *a, fmi3Boolean *b)
{ (void)no_set; (void)a; (void)b; return refuse(c, "fmi3CompletedIntegratorStep", ME_ONLY); }
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)t; return refuse(c, "fmi3SetTime", ME_ONLY); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n)
{ (void)x; (void)n; return refuse(c, "fmi3SetContinuousStates", ME_ONLY); }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; return refuse(c, "fmi3GetContinuousStateDerivatives", ME_ONLY); }
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; return refuse(c, "fmi3GetEventIndicators", ME_ONLY); }
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; return refuse(c, "fmi3GetContinuousStates", ME_ONLY); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; return refuse(c, "fmi3GetNominalsOfContinuousStates", ME_ONLY); }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n)
{ (void)n; return refuse(c, "fmi3GetNumberOfEventIndicators", ME_ONLY); }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n)
{ (void)n; return refuse(c, "fmi3GetNumberOfContinuousStates", ME_ONLY); }
