/* The native model (model.h) of the yaw plane: the matrix exponential of expm.c over the
 * numbers of model_generated.h, which fmus/builder/native_yaw.py writes from the Python yaw
 * plane (pneumaroll.yaw_c: the matrices, the slip rows and the motion outputs as functions of
 * the parameters, the speed, the held stiffnesses and the state, traced; the held cornering
 * stiffness, a law translated; the parameter checks; the variables, from the FMU's
 * modelDescription).
 *
 * A step is YawPlaneStepper.advance's: the stiffnesses from the loads and the slips at the
 * step's start, then the exact zero-order hold [x; delta] <- expm([[A, B], [0, 0]] H) [x; delta]
 * with the forces exponentiated in units of GEN_FORCE_SCALE, cached while H, the speed and the
 * stiffnesses stay the same.  values[] holds the parameters, the inputs (steer, speed, the ten
 * tire loads), the outputs (the seven motion outputs, then per axle its slip, force and
 * stiffness, 0 for an axle the variant has not). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "expm.h"
#include "model.h"
#include "model_messages.h"
#include "model_generated.h"

#define AUGMENTED (YAW_MAX_STATE + 1)
#define WORK_DOUBLES (8 * AUGMENTED * AUGMENTED)
#define N_MOTION_OUTPUTS 7

typedef struct {
    int variant;
    double P[YAW_ARGUMENTS];          /* parameters, speed, stiffnesses, state: the generated
                                       * functions' arguments */
    double x[YAW_MAX_STATE];
    int cached;                       /* phi, gamma are the transition of key_* */
    double key_h, key_speed, key_C[YAW_MAX_AXLES];
    double phi[YAW_MAX_STATE * YAW_MAX_STATE], gamma[YAW_MAX_STATE];
    double M[AUGMENTED * AUGMENTED], E[AUGMENTED * AUGMENTED], work[WORK_DOUBLES];
    int pivots[AUGMENTED];
} Data;

static const YawVariant *variant_of(const Data *d) { return &YAW_VARIANTS[d->variant]; }

/* The axles' slip angles alpha = S x - delta e_front (YawPlaneStepper._slips). */
static void slips(Data *d, const double *u, double *alpha)
{
    const YawVariant *v = variant_of(d);
    double S[YAW_MAX_AXLES * YAW_MAX_STATE];
    d->P[YAW_PARAMETERS] = u[1];
    v->slips(d->P, S);
    for (int i = 0; i < v->n_axles; i++) {
        double sum = 0.0;
        for (int j = 0; j < v->n; j++) sum += S[i * v->n + j] * d->x[j];
        alpha[i] = sum;
    }
    alpha[0] -= u[0];
}

/* The stiffnesses held over a step (YawPlaneModel.stiffness): the law per axle. */
static void stiffness(const Data *d, const double *u, const double *alpha, double *C)
{
    const YawVariant *v = variant_of(d);
    const double *P = d->P;
    for (int i = 0; i < v->n_axles; i++) {
        int k = v->axle[i];
        C[i] = held_cornering_stiffness(u[2 + 2 * k], u[3 + 2 * k], P[v->tires[i]],
                                        P[YAW_LAW_PARAMETERS[0]], P[YAW_LAW_PARAMETERS[1]],
                                        P[YAW_LAW_PARAMETERS[2]], alpha[i]);
    }
}

/* phi, gamma of the step of h at the speed and stiffnesses (YawPlaneStepper._transition). */
static int transition(Data *d, double h, double speed, const double *C)
{
    const YawVariant *v = variant_of(d);
    const int n = v->n, a = n + 1;
    int same = d->cached && d->key_h == h && d->key_speed == speed;
    for (int i = 0; same && i < v->n_axles; i++) same = d->key_C[i] == C[i];
    if (same) return EXPM_OK;
    double AB[YAW_MAX_STATE * YAW_MAX_STATE + YAW_MAX_STATE], scale[AUGMENTED];
    d->P[YAW_PARAMETERS] = speed;
    for (int i = 0; i < v->n_axles; i++) d->P[v->stiffness_at + i] = C[i];
    v->matrices(d->P, AB);
    for (int i = 0; i < a; i++) scale[i] = i >= v->n_motion && i < n ? GEN_FORCE_SCALE : 1.0;
    for (int i = 0; i < a; i++)
        for (int j = 0; j < a; j++) {
            double m = i == n ? 0.0 : j == n ? AB[n * n + i] : AB[i * n + j];
            d->M[i * a + j] = m * h * (1.0 / scale[i] * scale[j]);
        }
    int status = expm(a, d->M, d->E, d->work, d->pivots);
    d->cached = 0;
    if (status != EXPM_OK) return status;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) d->phi[i * n + j] = d->E[i * a + j] * (scale[i] * (1.0 / scale[j]));
        d->gamma[i] = d->E[i * a + n] * (scale[i] * (1.0 / scale[n]));
    }
    d->cached = 1;
    d->key_h = h;
    d->key_speed = speed;
    memcpy(d->key_C, C, (size_t)v->n_axles * sizeof *C);
    return EXPM_OK;
}

static void write_outputs(Data *d, const double *u, double *values)
{
    const YawVariant *v = variant_of(d);
    double *out = values + GEN_FIRST_OUTPUT, alpha[YAW_MAX_AXLES], C[YAW_MAX_AXLES];
    for (int j = 0; j < v->n; j++) d->P[v->state_at + j] = d->x[j];
    d->P[YAW_PARAMETERS] = u[1];
    v->motion(d->P, out);
    slips(d, u, alpha);
    stiffness(d, u, alpha, C);
    for (int k = 0; k < 3 * YAW_MAX_AXLES; k++) out[N_MOTION_OUTPUTS + k] = 0.0;
    for (int i = 0; i < v->n_axles; i++) {
        double *axle = out + N_MOTION_OUTPUTS + v->axle[i];
        axle[0] = alpha[i];
        axle[YAW_MAX_AXLES] = d->x[v->n_motion + i];
        axle[2 * YAW_MAX_AXLES] = C[i];
    }
}

static int model_outputs(void *model, double *values, const ModelContext *ctx)
{
    Data *d = model;
    const double *u = values + GEN_FIRST_INPUT;
    char why[256], text[300];
    if (gen_input_problem(u, why, sizeof why)) {
        /* As the Python slave: the outputs are undefined (NaN), said as an error. */
        snprintf(text, sizeof text, "outputs undefined: %s", why);
        say(ctx, MODEL_ERROR, text);
        for (int k = GEN_FIRST_OUTPUT; k < GEN_N_VARIABLES; k++) values[k] = NAN;
        return MODEL_OK;
    }
    write_outputs(d, u, values);
    return MODEL_OK;
}

static int initialize(void *model, double *values, const ModelContext *ctx)
{
    Data *d = model;
    if (sizeof d->work / sizeof(double) < expm_work_doubles(AUGMENTED)) {
        say(ctx, MODEL_ERROR, "the yaw plane's matrix exponential needs more work space");
        return MODEL_ERROR;
    }
    memset(d, 0, sizeof *d);
    memcpy(d->P, values, YAW_PARAMETERS * sizeof(double));
    d->variant = values[YAW_TRAILER] != 0.0;
    double none[1];
    int guard = variant_of(d)->guards(d->P, none);
    if (guard) return log_error(ctx, "parameters refused", variant_of(d)->reasons[guard - 1]);
    return model_outputs(model, values, ctx);
}

static int step(void *model, double *values, const double *derivatives, double t, double h,
                const ModelContext *ctx)
{
    Data *d = model;
    const YawVariant *v = variant_of(d);
    const double *u = values + GEN_FIRST_INPUT;
    double alpha[YAW_MAX_AXLES], C[YAW_MAX_AXLES], next[YAW_MAX_STATE];
    char why[256];
    (void)derivatives; /* every input is held (derivative order 0) */
    if (gen_input_problem(u, why, sizeof why)) return discard(ctx, t, h, why);
    slips(d, u, alpha);
    stiffness(d, u, alpha, C);
    if (transition(d, h, u[1], C) != EXPM_OK)
        return discard(ctx, t, h, "the step's matrix exponential is not finite");
    for (int i = 0; i < v->n; i++) {
        double sum = 0.0;
        for (int j = 0; j < v->n; j++) sum += d->phi[i * v->n + j] * d->x[j];
        next[i] = sum + d->gamma[i] * u[0];
        if (!isfinite(next[i])) return discard(ctx, t, h, "yaw-plane state is no longer finite");
    }
    memcpy(d->x, next, (size_t)v->n * sizeof *next);
    write_outputs(d, u, values);
    return MODEL_OK;
}

static void get_state(const void *model, double *state)
{
    const Data *d = model;
    for (int i = 0; i < YAW_MAX_STATE; i++) state[i] = i < variant_of(d)->n ? d->x[i] : 0.0;
}

static int set_state(void *model, const double *state, const ModelContext *ctx)
{
    Data *d = model;
    for (int i = 0; i < YAW_MAX_STATE; i++)
        if (!(isfinite(state[i]) && fabs(state[i]) <= GEN_MAX_STATE_MAGNITUDE)) {
            char text[256];
            snprintf(text, sizeof text, "FMU state: yaw-plane state value %d is %.17g: not finite "
                     "or beyond %g", i, state[i], GEN_MAX_STATE_MAGNITUDE);
            say(ctx, MODEL_ERROR, text);
            return MODEL_ERROR;
        }
    for (int i = 0; i < YAW_MAX_STATE; i++) d->x[i] = i < variant_of(d)->n ? state[i] : 0.0;
    return MODEL_OK;
}

const Model MODEL = {
    GEN_TOKEN, GEN_N_VARIABLES, GEN_VARIABLES, GEN_N_ARRAYS, GEN_ARRAYS, GEN_TIME_VR,
    sizeof(Data), YAW_MAX_STATE, 0,
    initialize, model_outputs, step, NULL, get_state, set_state, NULL,
    NULL, NULL, /* no intermediate update */
};
