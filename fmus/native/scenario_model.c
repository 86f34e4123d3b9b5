/* The native model (model.h) of the scenario player: the signals of model_generated.h, which
 * fmus/builder/native_scenario.py writes from the scenario the FMU carries (each signal a
 * node: a shape whose formula is a law of pneumaroll.signals translated to C, a constant, a
 * table, a sum), evaluated at the FMU's time.
 *
 * values[] holds the outputs only (no parameters, no inputs).  The time runs on the grid the
 * Python slave keeps (PneumarollSlave.do_step): a step ends at origin + (k + 1) H, the origin
 * moved only when the step size changes or the host's time leaves the FMU's, so the outputs
 * are those of the Python-runtime FMU at the same instants, bit for bit. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "model_messages.h"
#include "model_generated.h"

typedef struct {
    double t;                    /* the time of the current outputs */
    double origin, h, k;         /* the grid: the last step ended at origin + k h */
} Data;

/* numpy.interp of one point (numpy's arithmetic: the last time not above t, the slope of its
 * interval, held at the ends, a time equal to a table time its value). */
static double interpolate(const double *time, const double *value, int n, double t)
{
    if (n == 1 || isnan(t)) return n == 1 ? value[0] : t;
    if (t > time[n - 1]) return value[n - 1];
    if (t < time[0]) return value[0];
    int low = 0, high = n;
    while (low < high) {
        int mid = low + ((high - low) >> 1);
        if (t >= time[mid]) low = mid + 1; else high = mid;
    }
    int j = low - 1;
    if (j == n - 1 || time[j] == t) return value[j];
    double slope = (value[j + 1] - value[j]) / (time[j + 1] - time[j]);
    double result = slope * (t - time[j]) + value[j];
    if (isnan(result)) {
        result = slope * (t - time[j + 1]) + value[j + 1];
        if (isnan(result) && value[j] == value[j + 1]) result = value[j];
    }
    return result;
}

static double signal_value(int node, double t)
{
    const SignalNode *s = &GEN_SIGNALS[node];
    switch (s->kind) {
    case SIGNAL_CONSTANT: return s->a[0];
    case SIGNAL_TABLE:
        return interpolate(GEN_TABLE_DATA + s->first, GEN_TABLE_DATA + s->first + s->count,
                           s->count, t);
    case SIGNAL_SUM: {
        double total = 0.0;
        for (int i = 0; i < s->count; i++) total += signal_value(GEN_SUM_TERMS[s->first + i], t);
        return total;
    }
    case SIGNAL_TILT: return signal_tilt_lateral(signal_value(GEN_SUM_TERMS[s->first], t), s->a[0]);
    default: return gen_shape(s->kind, s->a, t);
    }
}

static int model_outputs(void *model, double *values, const ModelContext *ctx)
{
    const Data *d = model;
    (void)ctx;
    for (int k = 0; k < GEN_N_VARIABLES; k++) values[k] = signal_value(GEN_OUTPUT_SIGNAL[k], d->t);
    return MODEL_OK;
}

static int initialize(void *model, double *values, const ModelContext *ctx)
{
    Data *d = model;
    double start = ctx && ctx->time ? *ctx->time : 0.0;
    *d = (Data){start, start, 0.0, 0.0};
    return model_outputs(model, values, ctx);
}

static int step(void *model, double *values, const double *derivatives, double t, double h,
                const ModelContext *ctx)
{
    Data *d = model;
    (void)derivatives;
    if (t != d->t && fabs(t - d->t) > 1e-9 * fmax(1.0, fabs(d->t))) {
        char text[256];
        snprintf(text, sizeof text, "doStep at t = %.17g but the FMU is at t = %.17g; "
                 "continuing from the host's time", t, d->t);
        say(ctx, MODEL_WARNING, text);
        *d = (Data){t, t, 0.0, 0.0};
    }
    if (h != d->h) *d = (Data){d->t, d->t, h, 0.0};
    d->k += 1.0;
    d->t = d->origin + d->k * d->h;
    return model_outputs(model, values, ctx);
}

static void get_state(const void *model, double *state)
{
    const Data *d = model;
    state[0] = d->t;
    state[1] = d->origin;
    state[2] = d->h;
    state[3] = d->k;
}

static int set_state(void *model, const double *state, const ModelContext *ctx)
{
    for (int i = 0; i < 4; i++)
        if (!isfinite(state[i])) {
            say(ctx, MODEL_ERROR, "FMU state: its time is not finite");
            return MODEL_ERROR;
        }
    if (!(state[2] >= 0.0 && state[3] >= 0.0 && state[3] == floor(state[3]))) {
        say(ctx, MODEL_ERROR, "FMU state: its time grid is not a step size and a step count");
        return MODEL_ERROR;
    }
    *(Data *)model = (Data){state[0], state[1], state[2], state[3]};
    return MODEL_OK;
}

const Model MODEL = {
    GEN_TOKEN, GEN_N_VARIABLES, GEN_VARIABLES, GEN_N_ARRAYS, GEN_ARRAYS, GEN_TIME_VR,
    sizeof(Data), 4, 0,
    initialize, model_outputs, step, NULL, get_state, set_state, NULL,
    NULL, NULL, /* no intermediate update */
};
