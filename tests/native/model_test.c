/* The test model of the native FMI layer (tests/test_native_fmi_layer.py): a damped oscillator
 * x'' = u - 2 zeta omega x' - omega^2 x, stepped exactly for an input u that is held or moves
 * on at the rate the host gives (a ramp), written by hand against fmus/native/model.h.
 *
 * It has what the generated models have: parameters with ranges and a combination refused at
 * initialisation (x0 beyond x_limit), an input with a derivative, direct feedthrough (a), output
 * derivatives, a discarded step (one that would end beyond x_limit), an event for an early
 * return (x crossing zero upwards) and a checked state.  SI units: m, m/s, m/s^2, rad/s. */
#include <math.h>
#include <stdio.h>

#include "model.h"

enum { OMEGA, ZETA, X0, X_LIMIT, U, X, V, A, E, N_VARIABLES };

static const ModelVariable VARIABLES[N_VARIABLES] = {
    [OMEGA] = {"omega", VAR_PARAMETER, 2.0, 0.1, 1000.0, 0, 0},
    [ZETA] = {"zeta", VAR_PARAMETER, 0.1, 0.0, 0.99, 0, 0},
    [X0] = {"x0", VAR_PARAMETER, 0.0, -10.0, 10.0, 0, 0},
    [X_LIMIT] = {"x_limit", VAR_PARAMETER, 1.0, 1e-6, 10.0, 0, 0},
    [U] = {"u", VAR_INPUT, 0.0, -HUGE_VAL, HUGE_VAL, 1, 0},
    [X] = {"x", VAR_OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0, 0},
    [V] = {"v", VAR_OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0, 0},
    [A] = {"a", VAR_OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0, 0},
    [E] = {"E", VAR_OUTPUT, 0.0, -HUGE_VAL, HUGE_VAL, 0, 0},
};

/* FMI 3.0: the parameters and the input as scalars, the outputs as one array y = [x, v, a, E]. */
static const size_t ELEMENTS[] = {OMEGA, ZETA, X0, X_LIMIT, U, X, V, A, E};
static const ModelArray ARRAYS[] = {
    {"omega", 0, 1, ELEMENTS + 0}, {"zeta", 1, 1, ELEMENTS + 1}, {"x0", 2, 1, ELEMENTS + 2},
    {"x_limit", 3, 1, ELEMENTS + 3}, {"u", 4, 1, ELEMENTS + 4}, {"y", 5, 4, ELEMENTS + 5},
};

typedef struct {
    double omega, zeta, x_limit; /* from the parameters */
    double x, v;                 /* the state */
} Oscillator;

static void say(const ModelContext *ctx, int status, const char *text) { ctx->log(ctx->env, status, text); }

/* The outputs at the state for input u (a: direct feedthrough). */
static int outputs(void *model, double *values, const ModelContext *ctx)
{
    (void)ctx;
    const Oscillator *o = model;
    double w2 = o->omega * o->omega;
    values[X] = o->x;
    values[V] = o->v;
    values[A] = values[U] - 2.0 * o->zeta * o->omega * o->v - w2 * o->x;
    values[E] = 0.5 * o->v * o->v + 0.5 * w2 * o->x * o->x;
    return MODEL_OK;
}

static int initialize(void *model, double *values, const ModelContext *ctx)
{
    Oscillator *o = model;
    if (fabs(values[X0]) > values[X_LIMIT]) {
        char text[200];
        snprintf(text, sizeof text, "x0 = %g m is beyond x_limit = %g m", values[X0], values[X_LIMIT]);
        say(ctx, MODEL_ERROR, text);
        return MODEL_ERROR;
    }
    *o = (Oscillator){values[OMEGA], values[ZETA], values[X_LIMIT], values[X0], 0.0};
    return outputs(model, values, ctx);
}

/* The exact state after s from (x, v) under u0 + u1 t: a particular solution x_p = p + q t and
 * the underdamped homogeneous motion of the rest. */
static void advance(const Oscillator *o, double u0, double u1, double s, double *x, double *v)
{
    double w2 = o->omega * o->omega, sigma = o->zeta * o->omega;
    double wd = o->omega * sqrt(1.0 - o->zeta * o->zeta);
    double q = u1 / w2, p = (u0 - 2.0 * sigma * q) / w2;
    double e = o->x - p, de = o->v - q;
    double decay = exp(-sigma * s), c = cos(wd * s), sn = sin(wd * s);
    *x = p + q * s + decay * (e * c + (de + sigma * e) / wd * sn);
    *v = q + decay * (de * c - (sigma * de + w2 * e) / wd * sn);
}

static int step(void *model, double *values, const double *derivatives, double t, double h,
                const ModelContext *ctx)
{
    (void)t;
    Oscillator *o = model;
    double u1 = derivatives ? derivatives[U] : 0.0, x, v; /* max derivative order 1: [vr * 1 + 0] */
    advance(o, values[U], u1, h, &x, &v);
    if (!(fabs(x) <= o->x_limit)) {
        char text[200];
        snprintf(text, sizeof text, "the step of %g s would end at x = %g m, beyond x_limit = %g m", h, x, o->x_limit);
        say(ctx, MODEL_DISCARD, text);
        return MODEL_DISCARD;
    }
    o->x = x;
    o->v = v;
    values[U] += u1 * h; /* the input moved on as the host said it would */
    return outputs(model, values, ctx);
}

static int output_derivative(void *model, const double *values, const double *derivatives, size_t vr,
                             int order, double *value)
{
    (void)order; /* max_output_derivative_order is 1 */
    const Oscillator *o = model;
    double du = derivatives ? derivatives[U] : 0.0;
    double damping = 2.0 * o->zeta * o->omega, w2 = o->omega * o->omega;
    switch (vr) {
    case X: *value = values[V]; break;
    case V: *value = values[A]; break;
    case A: *value = du - damping * values[A] - w2 * values[V]; break;
    default: *value = values[V] * (values[U] - damping * values[V]); break; /* E */
    }
    return MODEL_OK;
}

static void get_state(const void *model, double *state)
{
    const Oscillator *o = model;
    state[0] = o->x;
    state[1] = o->v;
}

static int set_state(void *model, const double *state, const ModelContext *ctx)
{
    Oscillator *o = model;
    if (!(isfinite(state[1]) && fabs(state[0]) <= o->x_limit)) {
        say(ctx, MODEL_ERROR, "the state's x is beyond x_limit or its v is not finite");
        return MODEL_ERROR;
    }
    o->x = state[0];
    o->v = state[1];
    return MODEL_OK;
}

/* The first upward zero crossing of x within h, the input held: the first sample of x (eight a
 * period) at or above zero after one below it, then bisection, ending on the far side so that
 * the next step does not find it again; h: none. */
static double next_event(void *model, const double *values, double h)
{
    const Oscillator *o = model;
    double period = 2.0 * 3.14159265358979323846 / (o->omega * sqrt(1.0 - o->zeta * o->zeta));
    double n = ceil(h / (period / 8.0)), lo = 0.0, hi = -1.0, x, v, before = o->x;
    if (n > 1e4) n = 1e4;
    for (double k = 1; k <= n && hi < 0.0; k++) {
        advance(o, values[U], 0.0, h * k / n, &x, &v);
        if (before < 0.0 && x >= 0.0) hi = h * k / n; else lo = h * k / n;
        before = x;
    }
    if (hi < 0.0) return h;
    for (int i = 0; i < 200 && hi - lo > 1e-15 * h; i++) {
        double mid = 0.5 * (lo + hi);
        advance(o, values[U], 0.0, mid, &x, &v);
        if (x >= 0.0) hi = mid; else lo = mid;
    }
    return hi;
}

const Model MODEL = {
    .instantiation_token = "{8c4e2a4e-7a35-4f3e-9d7c-2b1f0c4d5e6f}",
    .n_variables = N_VARIABLES, .variables = VARIABLES,
    .n_arrays = sizeof ARRAYS / sizeof ARRAYS[0], .arrays = ARRAYS,
    .time_reference = 6,
    .instance_size = sizeof(Oscillator),
    .state_size = 2,
    .max_output_derivative_order = 1,
    .initialize = initialize, .outputs = outputs, .step = step,
    .output_derivative = output_derivative,
    .get_state = get_state, .set_state = set_state,
    .next_event = next_event,
};
