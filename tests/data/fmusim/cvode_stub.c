/* fmusim built without SUNDIALS: its CVode solver serves Model Exchange only, which the
   pneumaroll FMUs (Co-Simulation) do not offer. `--solver cvode` fails with this reason. */
#include "FMICVode.h"

FMISolver* FMICVodeCreate(const FMISolverParameters* parameters) {
    if (parameters && parameters->logError) {
        parameters->logError("CVode is not built into this fmusim (Co-Simulation only)");
    }
    return NULL;
}

void FMICVodeFree(FMISolver* solver) { (void)solver; }

FMISolverStatus FMICVodeStep(FMISolver* solver, double nextTime, double* timeReached,
                             bool* stateEvent) {
    (void)solver; (void)nextTime; (void)timeReached; (void)stateEvent;
    return FMISolverError;
}

FMISolverStatus FMICVodeReset(FMISolver* solver, double time) {
    (void)solver; (void)time;
    return FMISolverError;
}
