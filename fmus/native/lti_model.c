/* The native model (model.h) of a linear model with unilateral contacts: the runtime of lti.c
 * over the numbers and tables of model_generated.h, which fmus/builder/native_truck.py writes
 * from the Python truck and fmus/builder/native_semitrailer.py from the Python semitrailer
 * (pneumaroll.contact_c: the matrices, each contact's changes and the parameter checks,
 * traced; the variables, from the FMU's modelDescription).
 *
 * values[] holds the parameters, then the inputs (the airspring forces F, absolute, first),
 * then the outputs (the linear ones of the runtime, then the load transfer ratios).  The
 * runtime's inputs are the forces' deviations F - F0 (gen_force_offset); its rows past the
 * linear outputs are gaps that are no output (the semitrailer's lash). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "lti.h"
#include "model.h"
#include "model_messages.h"
#include "model_generated.h"

/* The runtime instance's memory, in doubles (lti_instance_size is checked against it). */
#define LTI_MEMORY_DOUBLES (1 << 16)
#define N_RATIOS GEN_N_RATIOS

typedef struct {
    double numbers[GEN_NUMBERS];
    LtiAssignment assignments[GEN_ASSIGNMENTS];
    LtiContact contacts[GEN_CONTACTS];
    LtiModel lti;
    LtiInstance *inst;
    double F0;
    double memory[LTI_MEMORY_DOUBLES];
} Data;

static void runtime_inputs(const Data *d, const double *values, double *u)
{
    for (int k = 0; k < GEN_M; k++) u[k] = values[GEN_FIRST_INPUT + k];
    for (int k = 0; k < GEN_N_FORCES; k++) u[k] -= d->F0;
}

/* [u', u''] in the runtime's input order from the layer's derivatives[vr * order + k]. */
static const double *runtime_derivatives(const double *derivatives, double *dd)
{
    if (!derivatives) return NULL;
    int any = 0;
    for (int k = 0; k < GEN_M; k++) {
        for (int order = 1; order <= 2; order++) {
            double v = order <= GEN_MAX_DERIVATIVE_ORDER
                ? derivatives[(GEN_FIRST_INPUT + k) * GEN_MAX_DERIVATIVE_ORDER + order - 1] : 0.0;
            dd[(order - 1) * GEN_M + k] = v;
            any |= v != 0.0;
        }
    }
    return any ? dd : NULL; /* all zero: held, bit for bit as without derivatives */
}

/* The side sums of the tire loads (gen_sides, generated): each ratio's left and right. */
static void sides(const double *g, double left[N_RATIOS], double right[N_RATIOS])
{
    gen_sides(g, left, right);
}

static void write_outputs(const double *lin, double *values)
{
    double *out = values + GEN_FIRST_OUTPUT, left[N_RATIOS], right[N_RATIOS];
    memcpy(out, lin, GEN_LINEAR_OUTPUTS * sizeof *out);
    sides(lin + GEN_TIRE_LOADS, left, right);
    for (int k = 0; k < N_RATIOS; k++)
        out[GEN_LINEAR_OUTPUTS + k] = load_transfer_ratio(left[k], right[k]);
}

static int fill_runtime(Data *d)
{
    const int offset = GEN_N * GEN_N + GEN_N * GEN_M + GEN_OUT * (GEN_N + GEN_M + 1);
    for (int a = 0; a < GEN_ASSIGNMENTS; a++)
        d->assignments[a] = (LtiAssignment){GEN_ASSIGNMENT[a][0], GEN_ASSIGNMENT[a][1],
                                            GEN_ASSIGNMENT[a][2], d->numbers[offset + a]};
    for (int k = 0; k < GEN_CONTACTS; k++)
        d->contacts[k] = (LtiContact){GEN_CONTACT_FIRST[k + 1] - GEN_CONTACT_FIRST[k],
                                      d->assignments + GEN_CONTACT_FIRST[k]};
    d->lti = (LtiModel){GEN_N, GEN_M, GEN_OUT, GEN_CONTACTS, d->numbers, d->numbers + GEN_N * GEN_N,
                        NULL, d->numbers + GEN_N * GEN_N + GEN_N * GEN_M, GEN_CONTACT_ROWS,
                        d->contacts, GEN_MAX_STATE};
    d->inst = lti_init(d->memory, sizeof d->memory, &d->lti);
    return d->inst != NULL;
}

static int model_outputs(void *model, double *values, const ModelContext *ctx)
{
    Data *d = model;
    double u[GEN_M], lin[GEN_OUT];
    (void)ctx;
    runtime_inputs(d, values, u);
    lti_outputs(d->inst, u, lin);
    write_outputs(lin, values);
    return MODEL_OK;
}

static int initialize(void *model, double *values, const ModelContext *ctx)
{
    Data *d = model;
    int guard = gen_numbers(values, d->numbers);
    if (guard) return log_error(ctx, "parameters refused", gen_guard_text(values, guard));
    if (!fill_runtime(d)) {
        const char *problem = lti_model_problem(&d->lti);
        return log_error(ctx, "the " GEN_LABEL "'s model is not well formed",
                         problem ? problem : "its runtime needs more memory than the instance holds");
    }
    d->F0 = gen_force_offset(values, d->numbers);
    return model_outputs(model, values, ctx);
}

static int step(void *model, double *values, const double *derivatives, double t, double h,
                const ModelContext *ctx)
{
    Data *d = model;
    double u[GEN_M], dd[2 * GEN_M], end[GEN_M], moved[GEN_M], lin[GEN_OUT];
    char why[512];
    runtime_inputs(d, values, u);
    const double *slopes = runtime_derivatives(derivatives, dd);
    if (gen_input_problem(u, d->F0, why, sizeof why)) return discard(ctx, t, h, why);
    if (slopes) {
        /* The inputs at the step's end along their polynomial (TruckStepper.inputs_after:
         * u + u' H + u'' H^2 / 2 on the absolute values), in the domain too. */
        const double hh = 0.5 * h * h;
        for (int k = 0; k < GEN_M; k++)
            moved[k] = values[GEN_FIRST_INPUT + k] + slopes[k] * h + slopes[GEN_M + k] * hh;
        memcpy(end, moved, sizeof end);
        for (int k = 0; k < GEN_N_FORCES; k++) end[k] -= d->F0;
        if (gen_input_problem(end, d->F0, why, sizeof why)) return discard(ctx, t, h, why);
    }
    int status = lti_step(d->inst, u, slopes, h);
    if (status != LTI_OK) return status == LTI_DISCARD ? discard(ctx, t, h, lti_reason(d->inst))
                                                       : (say(ctx, status, lti_reason(d->inst)), status);
    if (slopes) {
        /* What the host reads of the inputs, and the outputs see, until it sets them again. */
        memcpy(u, end, sizeof u);
        memcpy(values + GEN_FIRST_INPUT, moved, sizeof moved);
    }
    lti_outputs(d->inst, u, lin);
    write_outputs(lin, values);
    return MODEL_OK;
}

static int output_derivative(void *model, const double *values, const double *derivatives,
                             size_t vr, int order, double *value)
{
    Data *d = model;
    double u[GEN_M], dd[2 * GEN_M], lin[GEN_OUT], first[GEN_OUT], second[GEN_OUT];
    if (vr < GEN_FIRST_OUTPUT || vr >= GEN_N_VARIABLES || order < 1 || order > 2) return MODEL_ERROR;
    runtime_inputs(d, values, u);
    lti_output_derivatives(d->inst, u, runtime_derivatives(derivatives, dd), first, second);
    size_t k = vr - GEN_FIRST_OUTPUT;
    if (k < GEN_LINEAR_OUTPUTS) {
        *value = order == 1 ? first[k] : second[k];
        return MODEL_OK;
    }
    double l0[N_RATIOS], r0[N_RATIOS], l1[N_RATIOS], r1[N_RATIOS], l2[N_RATIOS], r2[N_RATIOS];
    double q1, q2;
    lti_outputs(d->inst, u, lin);
    sides(lin + GEN_TIRE_LOADS, l0, r0);
    sides(first + GEN_TIRE_LOADS, l1, r1);
    sides(second + GEN_TIRE_LOADS, l2, r2);
    k -= GEN_LINEAR_OUTPUTS;
    load_transfer_rates(l0[k], r0[k], l1[k], r1[k], l2[k], r2[k], &q1, &q2);
    *value = order == 1 ? q1 : q2;
    return MODEL_OK;
}

static void get_state(const void *model, double *state)
{
    const Data *d = model;
    lti_get_state(d->inst, state);
    state[GEN_N] = (double)lti_mode(d->inst); /* the contact mode goes along */
}

static int set_state(void *model, const double *state, const ModelContext *ctx)
{
    Data *d = model;
    double mode = state[GEN_N];
    if (!(mode >= 0.0 && mode < (double)(1u << GEN_CONTACTS) && mode == floor(mode))) {
        say(ctx, MODEL_ERROR, "FMU state: its contact mode is not one of the " GEN_CONTACT_MODES);
        return MODEL_ERROR;
    }
    int status = lti_restore(d->inst, state, (uint32_t)mode);
    if (status != LTI_OK) {
        char text[512];
        snprintf(text, sizeof text, "FMU state: %s", lti_reason(d->inst));
        say(ctx, MODEL_ERROR, text);
    }
    return status;
}

static double next_event(void *model, const double *values, double h)
{
    Data *d = model;
    double u[GEN_M];
    runtime_inputs(d, values, u);
    return lti_first_event(d->inst, u, h);
}

const Model MODEL = {
    GEN_TOKEN, GEN_N_VARIABLES, GEN_VARIABLES, GEN_N_ARRAYS, GEN_ARRAYS, GEN_TIME_VR,
    sizeof(Data), GEN_N + 1, 2,
    initialize, model_outputs, step, output_derivative, get_state, set_state, next_event,
    NULL, NULL, /* no intermediate update */
};
