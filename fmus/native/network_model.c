/* The native model (model.h) of a pneumatic network: the compiled kernel (pr_step, pr_outputs,
 * pr_derivatives, translated from the generated Python kernel by pneumaroll.kernel_c) and the
 * sub-step runtime (substep.c) over the numbers of model_generated.h, which
 * fmus/builder/native_network.py writes (pneumaroll.network_c: the kernel's constants, the
 * static state and the parameter checks, traced from the Python network).
 *
 * It steps as pneumaroll.stepper.PneumaticStepper does: the inputs checked against each
 * airspring's stroke; with fixed sub-steps n = ceil(H / max_substep) RK4 sub-steps in one
 * pr_step, max_substep capped by the network's fastest time constant, or, where the plan has
 * delayed hoses, sub-step by sub-step with the packets of air in transit (transit.c) on the
 * FMU's time grid; with substep_tolerance > 0 error-controlled sub-steps (controlled.c); the
 * state checked after the step (a discard keeps the state before it), a warning once per
 * airspring and end for a compression past its stroke.
 *
 * values[] holds the FMU's variables in value-reference order: parameters, x and v of the four
 * airsprings (ml, mr, rl, rr), then the outputs in the interface table's order. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "model_messages.h"
#include "substep.h"
#include "controlled.h"
#include "transit.h"
#include "model_generated.h"

/* The FMU's time grid, as the Python slave keeps it (do_step): t = origin + k H while H stays. */
enum { CLOCK_STARTED, CLOCK_T, CLOCK_ORIGIN, CLOCK_H, CLOCK_K, CLOCK_SIZE };

typedef struct {
    int variant; /* index into GEN_VARIANTS, chosen at initialisation */
    double numbers[GEN_MAX_NUMBERS];
    double y[GEN_N_STATE];
    double pj[GEN_N_JUNCTIONS + 1], dpj[GEN_N_JUNCTIONS + 1]; /* junction guesses (state) */
    double h_next; /* the first sub-step the error control tries next (state) */
    double max_substep;
    unsigned stroke_logged; /* bit 2 i + end: airspring i past its jounce (0) or rebound (1) */
#if GEN_N_DELAYED > 0
    double clock[CLOCK_SIZE];                    /* state */
    PrTransitQueue transit[GEN_N_DELAYED];       /* state: the packets in transit */
    PrTransitQueue transit_saved[GEN_N_DELAYED]; /* what a discarded step puts back */
    double masses[GEN_N_DELAYED * PR_TRANSIT_CAPACITY], partials[GEN_N_DELAYED * PR_TRANSIT_CAPACITY];
#endif
} Data;

#define TRANSIT_STATE_SIZE (GEN_N_DELAYED > 0 ? CLOCK_SIZE + GEN_N_DELAYED * PR_TRANSIT_STATE_SIZE : 0)
#define STATE_SIZE (GEN_N_STATE + 2 * GEN_N_JUNCTIONS + 1 + TRANSIT_STATE_SIZE)
#define VARIANT(d) (&GEN_VARIANTS[(d)->variant])

/* ----------------------------------------------------------------------- inputs */

/* Whether airspring i's area and volume are positive at compression x (its laws). */
static int stroke_ok(const Data *d, int i, double x, double *area, double *volume)
{
    const double *s = d->numbers + VARIANT(d)->springs + 4 * i; /* V_design, A0, half_k, k */
    *area = airspring_area(x, s[1], s[3]);
    *volume = airspring_volume(x, s[0], s[1], s[2]);
    return *area > 0.0 && *volume > 0.0;
}

/* The first compression or rate that is not finite or outside its airspring's stroke, in the
 * Python stepper's words; 0 when all are fine. */
static int input_problem(const Data *d, const double *x, const double *v, char *why, size_t size)
{
    for (int i = 0; i < 4; i++) {
        if (!isfinite(x[i])) { snprintf(why, size, "x_%s is not finite (%.17g)", GEN_CORNERS[i], x[i]); return 1; }
        if (!isfinite(v[i])) { snprintf(why, size, "v_%s is not finite (%.17g)", GEN_CORNERS[i], v[i]); return 1; }
    }
    for (int i = 0; i < 4; i++) {
        double area, volume;
        if (!stroke_ok(d, i, x[i], &area, &volume)) {
            snprintf(why, size, "x_%s = %.17g m is outside the airspring's stroke (area %.4g m2, "
                     "volume %.4g m3)", GEN_CORNERS[i], x[i], area, volume);
            return 1;
        }
    }
    return 0;
}

/* The path's slopes and accelerations (PneumaticStepper._path): x' where the host gave one,
 * else the rate v; x'' where given, else v', else 0. */
static void path(const double *values, const double *derivatives, double *slope, double *acc)
{
    const int order = GEN_MAX_DERIVATIVE_ORDER;
    for (int i = 0; i < 4; i++) {
        slope[i] = values[GEN_V + i];
        acc[i] = 0.0;
        if (!derivatives) continue;
        double dx = derivatives[(GEN_X + i) * order], dv = derivatives[(GEN_V + i) * order];
        double ddx = order >= 2 ? derivatives[(GEN_X + i) * order + 1] : 0.0;
        if (dx != 0.0) slope[i] = dx;
        acc[i] = ddx != 0.0 ? ddx : dv;
    }
}

/* Each input moved along its own derivatives to the step's end (PneumaticStepper.inputs_after:
 * u + u' H, then + u'' H^2 / 2): what the host reads, and the outputs see, until it sets them. */
static void move_inputs(double *values, const double *derivatives, double h)
{
    const int order = GEN_MAX_DERIVATIVE_ORDER;
    for (int k = GEN_X; k < GEN_V + 4; k++)
        for (int o = 1; o <= order; o++) {
            double value = derivatives[k * order + o - 1];
            if (value != 0.0) values[k] += value * (o == 1 ? h : 0.5 * h * h);
        }
}

/* The inputs along the path: checked at both ends and at a turning point inside the step. */
static int path_problem(const Data *d, const double *x, const double *slope, const double *acc,
                        double H, char *why, size_t size)
{
    double end[4], rate[4];
    if (input_problem(d, x, slope, why, size)) return 1;
    for (int i = 0; i < 4; i++) {
        end[i] = x[i] + slope[i] * H + 0.5 * acc[i] * H * H;
        rate[i] = slope[i] + acc[i] * H;
    }
    if (input_problem(d, end, rate, why, size)) return 1;
    for (int i = 0; i < 4; i++) {
        double s = acc[i] != 0.0 ? -slope[i] / acc[i] : -1.0;
        if (!(s > 0.0 && s < H)) continue;
        double turning[4];
        memcpy(turning, x, sizeof turning);
        turning[i] = x[i] + slope[i] * s + 0.5 * acc[i] * s * s;
        if (input_problem(d, turning, slope, why, size)) return 1;
    }
    return 0;
}

/* ------------------------------------------------------------------------ model */

/* The air in transit [kg] (PneumaticStepper.mass_in_transit: math.fsum of each packet's). */
static double mass_in_transit(Data *d)
{
#if GEN_N_DELAYED > 0
    const int n = pr_transit_masses(d->transit, VARIANT(d)->n_delayed, d->masses);
    return trace_fsum(d->masses, n, d->partials);
#else
    (void)d;
    return 0.0;
#endif
}

static int model_outputs(void *model, double *values, const ModelContext *ctx)
{
    Data *d = model;
    double guess[GEN_N_JUNCTIONS + 1];
    const double *x = values + GEN_X, *v = values + GEN_V;
    char why[512];
    if (input_problem(d, x, v, why, sizeof why)) {
        char text[600];
        snprintf(text, sizeof text, "outputs undefined: %s", why);
        say(ctx, MODEL_ERROR, text);
        for (int k = 0; k < GEN_N_OUTPUTS; k++) values[GEN_FIRST_OUTPUT + k] = NAN;
        return MODEL_ERROR;
    }
    int warm = GEN_N_JUNCTIONS > 0;
    for (int j = 0; j < GEN_N_JUNCTIONS; j++) {
        warm = warm && d->pj[j] > 0.0;
        guess[j] = d->pj[j] + d->dpj[j];
    }
    VARIANT(d)->outputs(d->numbers + VARIANT(d)->k_out, d->y, x, v, warm ? guess : NULL,
                        mass_in_transit(d), values + GEN_FIRST_OUTPUT);
    return MODEL_OK;
}

static int refuse(const ModelContext *ctx, const char *why)
{
    char text[600];
    snprintf(text, sizeof text, "parameters refused: %s", why);
    say(ctx, MODEL_ERROR, text);
    return MODEL_ERROR;
}

/* The first variant whose plan the parameters P choose (its lump_hose_volume as set), or -1. */
static int chosen_variant(const double *P, const double *values)
{
    int lump = values[GEN_LUMP_HOSE_VOLUME] != 0.0, delay = values[GEN_TRANSPORT_DELAY] != 0.0;
    for (int k = 0; k < GEN_N_VARIANTS; k++) {
        const GenVariant *v = &GEN_VARIANTS[k];
        if ((v->lump_hose_volume < 0 || v->lump_hose_volume == lump)
                && (v->transport_delay < 0 || v->transport_delay == delay) && v->choice(P, NULL) == 0)
            return k;
    }
    return -1;
}

static int initialize(void *model, double *values, const ModelContext *ctx)
{
    Data *d = model;
    double P[GEN_N_PARAMETERS > 0 ? GEN_N_PARAMETERS : 1];
    for (int k = 0; k < GEN_N_PARAMETERS; k++) P[k] = values[GEN_TRACED[k]];
    /* The numbers are traced with fixed sub-steps and depend on no tolerance (the build checks
     * it); a positive one passes the checks of its own trace instead (v->controlled). */
    const double tolerance = values[GEN_SUBSTEP_TOLERANCE];
    P[GEN_P_SUBSTEP_TOLERANCE] = 0.0;
    int guard = parameter_checks(P, NULL);
    if (guard) return refuse(ctx, parameter_checks_text[guard - 1]);
    int chosen = chosen_variant(P, values);
    if (chosen < 0)
        return refuse(ctx, "the parameters select a network plan (pneumaroll.network.plan_choices) "
                           "that none of this native FMU's variants carries; build it with "
                           "--runtime python");
    const GenVariant *v = &GEN_VARIANTS[chosen];
    if (v->refused) return refuse(ctx, v->refused);
    d->variant = chosen;
    guard = v->numbers(P, d->numbers);
    if (guard) return refuse(ctx, v->guard_text[guard - 1]);
    if (tolerance != 0.0) {
        P[GEN_P_SUBSTEP_TOLERANCE] = tolerance;
        const char *why = v->controlled(P);
        if (why) return refuse(ctx, why);
    }
    memset(d->y, 0, sizeof d->y);
    memcpy(d->y, d->numbers + v->y0, v->n_state * sizeof(double));
    memset(d->pj, 0, sizeof d->pj);
    memset(d->dpj, 0, sizeof d->dpj);
    d->h_next = 0.0;
    d->stroke_logged = 0;
#if GEN_N_DELAYED > 0
    memset(d->clock, 0, sizeof d->clock);
    for (int k = 0; k < GEN_N_DELAYED; k++) d->transit[k].head = d->transit[k].count = 0;
#endif
    double work[PR_TIME_CONSTANT_WORK(GEN_N_STATE)], tau;
    int status = pr_fastest_time_constant(v->derivatives, d->numbers + v->k_der, d->numbers + v->y0,
                                          v->n_state, v->jacobian, v->n_jacobian, work, &tau);
    if (status != PR_SUBSTEP_OK) return refuse(ctx, pr_substep_status_message(status));
    d->max_substep = pr_capped_max_substep(values[GEN_MAX_SUBSTEP], pr_stable_substep(tau),
                                           values[GEN_SUBSTEP_TOLERANCE]);
    return model_outputs(model, values, ctx);
}

/* The state after a step is in the model's domain (PneumaticStepper.check_state, in its words
 * after the compiled kernel); 0 when it is. */
static int state_problem(const Data *d, double substep, char *why, size_t size)
{
    const char *lead = "a sub-step of %.3g s drove an air mass or volume negative (the polytropic "
                       "pressure became complex or undefined): the state left the model's domain "
                       "within the step (a network too stiff for the sub-step, or a spring at the "
                       "end of its volume); check the parameters or lower pneumatics.max_substep";
    char head[512];
    snprintf(head, sizeof head, lead, substep);
    for (int k = 0; k < VARIANT(d)->n_state; k++)
        if (!isfinite(d->y[k])) {
            snprintf(why, size, "%s (state %s is not finite (%.17g))", head,
                     VARIANT(d)->state_names[k], d->y[k]);
            return 1;
        }
    for (int k = 0; k < GEN_N_CAP; k++)
        if (!(d->y[k] > 0.0)) {
            snprintf(why, size, "%s (air mass %s = %.17g kg: pressure not positive)", head,
                     VARIANT(d)->state_names[k], d->y[k]);
            return 1;
        }
    return 0;
}

/* A warning, once per airspring and end, for a compression past its stroke (the end stop takes
 * the load, with its assumed force law). */
static void stroke_warnings(Data *d, const double *values, double t, const ModelContext *ctx)
{
    const double limits[2] = {values[GEN_STROKE_JOUNCE], values[GEN_STROKE_REBOUND]};
    static const char *const ends[2] = {"jounce", "rebound"};
    for (int i = 0; i < 4; i++) {
        double x = values[GEN_X + i];
        int end = x > limits[0] ? 0 : x < -limits[1] ? 1 : -1;
        if (end < 0 || (d->stroke_logged >> (2 * i + end) & 1u)) continue;
        d->stroke_logged |= 1u << (2 * i + end);
        char text[400];
        snprintf(text, sizeof text, "x_%s = %.4g m at t = %.6g s is beyond the airspring's %s "
                 "stroke of %.4g m (stroke_%s): the %s stop acts, with its assumed force law; "
                 "logged once", GEN_CORNERS[i], x, t, ends[end], limits[end], ends[end], ends[end]);
        say(ctx, MODEL_WARNING, text);
    }
}

#if GEN_N_DELAYED > 0
/* The step's start on the FMU's time grid, as the Python slave's do_step takes it: the host's
 * time where it is more than a rounding away from the FMU's (logged; kept even if the step is
 * discarded), and the grid (origin, H, k) the step would leave, into grid[]. */
static double clock_start(Data *d, double t, double h, double *grid, const ModelContext *ctx)
{
    double *c = d->clock;
    if (c[CLOCK_STARTED] == 0.0) {
        c[CLOCK_STARTED] = 1.0;
        c[CLOCK_T] = c[CLOCK_ORIGIN] = t;
        c[CLOCK_H] = c[CLOCK_K] = 0.0;
    }
    if (t != c[CLOCK_T] && fabs(t - c[CLOCK_T]) > 1e-9 * fmax(1.0, fabs(c[CLOCK_T]))) {
        char text[200];
        snprintf(text, sizeof text, "doStep at t = %.17g but the FMU is at t = %.17g; continuing "
                 "from the host's time", t, c[CLOCK_T]);
        say(ctx, MODEL_WARNING, text);
        c[CLOCK_T] = c[CLOCK_ORIGIN] = t;
        c[CLOCK_H] = c[CLOCK_K] = 0.0;
    }
    grid[0] = c[CLOCK_ORIGIN], grid[1] = c[CLOCK_H], grid[2] = c[CLOCK_K];
    if (h != grid[1]) grid[0] = c[CLOCK_T], grid[1] = h, grid[2] = 0.0;
    return c[CLOCK_T];
}

/* The grid after the step: t = origin + (k + 1) H. */
static void clock_advance(Data *d, const double *grid)
{
    d->clock[CLOCK_T] = grid[0] + (grid[2] + 1.0) * grid[1];
    d->clock[CLOCK_ORIGIN] = grid[0], d->clock[CLOCK_H] = grid[1], d->clock[CLOCK_K] = grid[2] + 1.0;
}
#endif

/* The sub-steps of one step of h from t0 (PneumaticStepper.step): error-controlled with a
 * tolerance, else fixed, with the packets in transit where the plan has delayed hoses, else in
 * one pr_step.  0, or 1 with the reason in why (the state partly advanced: the caller
 * restores it). */
static int advance(Data *d, const double *values, const double *slope, const double *acc,
                   double t0, double h, int n, char *why, size_t size)
{
    const GenVariant *v = VARIANT(d);
    const double *x = values + GEN_X, tolerance = values[GEN_SUBSTEP_TOLERANCE];
    if (tolerance != 0.0) {
        const PrControlledNetwork net = {v->substep, d->numbers, v->n_state, GEN_N_JUNCTIONS,
                                         d->numbers + v->inv_scales};
        double work[PR_CONTROLLED_WORK(GEN_N_STATE, GEN_N_JUNCTIONS)], failed = 0.0;
        long trials = 0;
        if (pr_controlled_step(&net, d->y, d->pj, d->dpj, x, slope, acc, h, tolerance,
                               d->max_substep, &d->h_next, work, &trials, &failed) == PR_CONTROLLED_OK)
            return 0;
        snprintf(why, size, "the sub-step of %.3g s gave a non-finite state", failed);
        return 1;
    }
#if GEN_N_DELAYED > 0
    if (v->n_delayed > 0) {
        const PrTransitNetwork net = {v->substep, d->numbers, v->n_state, GEN_N_CAP,
                                      v->n_delayed, v->delayed_ends, d->numbers + v->delays};
        double work[PR_TRANSIT_WORK(GEN_N_STATE, GEN_N_CAP, GEN_N_DELAYED)];
        int full = 0;
        if (pr_transit_step(&net, d->transit, d->y, d->pj, d->dpj, x, slope, acc, t0, h, n,
                            work, &full) == PR_TRANSIT_OK)
            return 0;
        snprintf(why, size, "hose %s would hold more than %d packets of air in transit (its delay "
                 "of %.3g s in sub-steps of %.3g s): take longer steps, or build the FMU with "
                 "--runtime python", v->delayed_names[full], PR_TRANSIT_CAPACITY,
                 d->numbers[v->delays + full], h / n);
        return 1;
    }
#endif
    (void)t0;
    v->step(d->numbers, d->y, x, slope, acc, h, n, d->pj, d->dpj);
    return 0;
}

static int step(void *model, double *values, const double *derivatives, double t, double h,
                const ModelContext *ctx)
{
    Data *d = model;
    double slope[4], acc[4], y[GEN_N_STATE], pj[GEN_N_JUNCTIONS + 1], dpj[GEN_N_JUNCTIONS + 1];
    char why[1000];
    path(values, derivatives, slope, acc);
    if (path_problem(d, values + GEN_X, slope, acc, h, why, sizeof why)) return discard(ctx, t, h, why);
    int n;
    if (pr_substep_count(h, d->max_substep, &n) != PR_SUBSTEP_OK)
        return discard(ctx, t, h, "the step needs more sub-steps than an int holds");
    memcpy(y, d->y, sizeof y);
    memcpy(pj, d->pj, sizeof pj);
    memcpy(dpj, d->dpj, sizeof dpj);
    const double h_next = d->h_next;
    double t0 = t;
#if GEN_N_DELAYED > 0
    double grid[3];
    if (VARIANT(d)->n_delayed > 0) t0 = clock_start(d, t, h, grid, ctx);
    pr_transit_save(d->transit, d->transit_saved, VARIANT(d)->n_delayed);
#endif
    if (advance(d, values, slope, acc, t0, h, n, why, sizeof why)
            || state_problem(d, h / n, why, sizeof why)) {
        memcpy(d->y, y, sizeof y);
        memcpy(d->pj, pj, sizeof pj);
        memcpy(d->dpj, dpj, sizeof dpj);
        d->h_next = h_next;
#if GEN_N_DELAYED > 0
        pr_transit_restore(d->transit, d->transit_saved, VARIANT(d)->n_delayed);
#endif
        return discard(ctx, t, h, why);
    }
#if GEN_N_DELAYED > 0
    if (VARIANT(d)->n_delayed > 0) clock_advance(d, grid);
#endif
    stroke_warnings(d, values, t + h, ctx);
    if (derivatives) move_inputs(values, derivatives, h);
    return model_outputs(model, values, ctx);
}

/* The FMU state: the network's state, the junction guesses, h_next, and with delayed hoses the
 * time grid and each hose's packets (transit.h). */
static void get_state(const void *model, double *state)
{
    const Data *d = model;
    memcpy(state, d->y, sizeof d->y);
    memcpy(state + GEN_N_STATE, d->pj, GEN_N_JUNCTIONS * sizeof(double));
    memcpy(state + GEN_N_STATE + GEN_N_JUNCTIONS, d->dpj, GEN_N_JUNCTIONS * sizeof(double));
    state += GEN_N_STATE + 2 * GEN_N_JUNCTIONS;
    state[0] = d->h_next;
#if GEN_N_DELAYED > 0
    memcpy(state + 1, d->clock, sizeof d->clock);
    for (int k = 0; k < GEN_N_DELAYED; k++)
        pr_transit_pack(&d->transit[k], state + 1 + CLOCK_SIZE + k * PR_TRANSIT_STATE_SIZE);
#endif
}

static int state_refused(const ModelContext *ctx, const char *text)
{
    say(ctx, MODEL_ERROR, text);
    return MODEL_ERROR;
}

/* PneumaticStepper.check_restorable: every number finite, each air mass in (0, ratio x its
 * static mass], junction pressures not negative; a packet count a whole number the queue
 * holds. */
static int set_state(void *model, const double *state, const ModelContext *ctx)
{
    Data *d = model;
    char text[400];
    for (int k = 0; k < GEN_N_STATE + 2 * GEN_N_JUNCTIONS + 1; k++)
        if (!isfinite(state[k])) {
            snprintf(text, sizeof text, "FMU state: value %d is not a finite number (%.17g)", k, state[k]);
            return state_refused(ctx, text);
        }
    for (int k = 0; k < GEN_N_CAP; k++) {
        double most = GEN_MAX_MASS_RATIO * d->numbers[VARIANT(d)->y0 + k];
        if (!(state[k] > 0.0 && state[k] <= most)) {
            snprintf(text, sizeof text, "FMU state: air mass %s = %.17g kg is not in (0, %.3g] kg "
                     "(at most %g times its static mass)", VARIANT(d)->state_names[k], state[k],
                     most, GEN_MAX_MASS_RATIO);
            return state_refused(ctx, text);
        }
    }
    for (int j = 0; j < GEN_N_JUNCTIONS; j++)
        if (state[GEN_N_STATE + j] < 0.0)
            return state_refused(ctx, "FMU state: a junction pressure is negative");
    const double *rest = state + GEN_N_STATE + 2 * GEN_N_JUNCTIONS;
#if GEN_N_DELAYED > 0
    PrTransitQueue *unpacked = d->transit_saved; /* scratch: checked whole before anything changes */
    for (int k = 0; k < CLOCK_SIZE; k++)
        if (!isfinite(rest[1 + k]))
            return state_refused(ctx, "FMU state: the time grid is not finite");
    for (int k = 0; k < GEN_N_DELAYED; k++)
        if (pr_transit_unpack(&unpacked[k], rest + 1 + CLOCK_SIZE + k * PR_TRANSIT_STATE_SIZE)) {
            snprintf(text, sizeof text, "FMU state: the packets in transit of delayed hose %d "
                     "are not a count of at most %d and finite numbers", k, PR_TRANSIT_CAPACITY);
            return state_refused(ctx, text);
        }
    memcpy(d->transit, unpacked, sizeof d->transit);
    memcpy(d->clock, rest + 1, sizeof d->clock);
#endif
    memcpy(d->y, state, sizeof d->y);
    memcpy(d->pj, state + GEN_N_STATE, GEN_N_JUNCTIONS * sizeof(double));
    memcpy(d->dpj, state + GEN_N_STATE + GEN_N_JUNCTIONS, GEN_N_JUNCTIONS * sizeof(double));
    d->h_next = rest[0];
    return MODEL_OK;
}

/* What a valve's arm senses of the four values: its airspring's, or the mean of a pair's. */
static double sensed(const int *sensors, const double *values)
{
    return sensors[1] < 0 ? values[sensors[0]] : 0.5 * (values[sensors[0]] + values[sensors[1]]);
}

/* FMI 3.0 early return: the first valve opening or closing within h along the straight path
 * (PneumaticNetwork.valve_crossing, each valve's own dead band); none with a valve lag (the
 * spool follows through a state of its own). */
static double next_event(void *model, const double *values, double h)
{
    const Data *d = model;
    double first = h;
    if (VARIANT(d)->has_lag) return h;
    for (int i = 0; i < GEN_N_VALVES; i++) {
        double xs = sensed(GEN_SENSORS[i], values + GEN_X), vs = sensed(GEN_SENSORS[i], values + GEN_V);
        if (!(isfinite(xs) && isfinite(vs))) continue;
        double s = valve_crossing(xs, vs, d->numbers[VARIANT(d)->dead_bands + i], h);
        if (s > 0.0 && s < first) first = s;
    }
    return first;
}

/* FMI 3.0 intermediate update: a step cut into its RK4 sub-steps, as the Python binary cuts it
 * (fmus/native/fmi3_bridge.py intermediate_pieces; fmi3_cs.c takes 1 outside [1, 1e6)). */
static int intermediate_pieces(const void *model, double h)
{
    const Data *d = model;
    double pieces = ceil(h / d->max_substep - 1e-9);
    if (pieces < 1.0) pieces = 1.0;
    return pieces < 1e6 ? (int)pieces : 1;
}

/* Between two pieces: each compression moved on by its rate (fmi3_bridge.py advance_inputs). */
static void advance_inputs(double *values, double h)
{
    for (int i = 0; i < 4; i++) values[GEN_X + i] = values[GEN_X + i] + values[GEN_V + i] * h;
}

const Model MODEL = {
    GEN_TOKEN, GEN_N_VARIABLES, GEN_VARIABLES, GEN_N_ARRAYS, GEN_ARRAYS, GEN_TIME_VR,
    sizeof(Data), STATE_SIZE, 0,
    initialize, model_outputs, step, NULL, get_state, set_state,
    GEN_N_VALVES > 0 ? next_event : NULL,
    GEN_N_VALVES > 0 ? intermediate_pieces : NULL, advance_inputs,
};
