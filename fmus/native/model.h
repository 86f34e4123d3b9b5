/* What a native model gives the FMI layer (fmi2_model.c, fmi3_model.c over model_instance.c),
 * after Reference-FMUs' model.h, as plain data: no Python, no FMI header, no globals written.
 *
 * A model file (the generated model_<digest>.c, or tests/native/model_test.c) defines
 * `const Model MODEL`.  The layer owns every instance's memory: `values[]` (one double per
 * variable, indexed by the FMI 2.0 value reference), the input derivatives and
 * `instance_size` bytes of the model's own data, zeroed at instantiation and reset.  The model
 * keeps nothing anywhere else, so instances share nothing and may run in parallel threads. */
#ifndef PNEUMAROLL_MODEL_H
#define PNEUMAROLL_MODEL_H
#include <stddef.h>

enum { MODEL_OK, MODEL_WARNING, MODEL_DISCARD, MODEL_ERROR };   /* = the FMI status numbers */
enum { VAR_PARAMETER, VAR_INPUT, VAR_OUTPUT };

typedef struct {
    const char *name;      /* the FMI 2.0 scalar name ("F_ml"), as in the modelDescription */
    int causality;         /* VAR_PARAMETER (fixed: set before exit initialisation), VAR_INPUT, VAR_OUTPUT */
    double start;
    double min, max;       /* a parameter's or an input's accepted closed range, checked on set
                            * (a value outside it, or not finite, is refused; -HUGE_VAL, HUGE_VAL:
                            * any value, NaN too: the model checks its values itself) */
    int derivative_order;  /* an input's highest time derivative the model uses (0: held) */
    int boolean;           /* a Boolean (FMI get/set Boolean; 0 or 1 in values[]), else a Real */
} ModelVariable;
/* values[] of an instance is indexed by the FMI 2.0 value reference (0..n-1, the order of the
 * Python slave's registration, which the modelDescription generator also writes). */

/* One FMI 3.0 variable: a scalar (one element) or an array whose elements are entries of
 * values[] (in the order of the array's values in fmi3GetFloat64 / fmi3SetFloat64).  Every FMI
 * 3.0 variable but `time` has a row; all elements of a row share one causality. */
typedef struct {
    const char *name;             /* the FMI 3.0 name ("x" for x_ml, x_mr, x_rl, x_rr) */
    unsigned value_reference;     /* the FMI 3.0 value reference */
    size_t n_elements;
    const size_t *elements;       /* indices into values[] */
} ModelArray;

typedef struct {
    void *env;
    void (*log)(void *env, int status, const char *text);   /* one message to the host */
} ModelContext;

typedef struct {
    const char *instantiation_token;         /* the GUID / instantiationToken */
    size_t n_variables; const ModelVariable *variables;
    size_t n_arrays; const ModelArray *arrays; /* the FMI 3.0 variables (0, NULL: the FMI 2.0
                                                * scalars, each its own value reference) */
    unsigned time_reference;                  /* FMI 3.0 value reference of `time` */
    size_t instance_size;                     /* bytes of the model's own instance data: plain
                                                * data (no pointers into itself), which the layer
                                                * zeroes, and copies to put back a refused state */
    size_t state_size;                        /* doubles in an FMU state */
    int max_output_derivative_order;          /* 0: output_derivative may be NULL */
    /* From the parameters in values[]: the model's constants and its initial state; outputs
     * into values[].  MODEL_ERROR with the reason logged for a parameter set it refuses.
     * Called again on the same instance (a second initialisation, a state restored into an
     * instance of other parameters): it must not depend on what the instance data held. */
    int (*initialize)(void *model, double *values, const ModelContext *ctx);
    /* The outputs at the current state for the inputs now in values[] (direct feedthrough). */
    int (*outputs)(void *model, double *values, const ModelContext *ctx);
    /* One step of h from t with the inputs in values[] and their derivatives (NULL: none set,
     * the inputs held; else derivatives[vr * max_order + order - 1], max_order the largest
     * derivative_order of the variables, zero where the host set none); writes the outputs.
     * MODEL_DISCARD leaves the state as it was (the layer restores values[] itself). */
    int (*step)(void *model, double *values, const double *derivatives, double t, double h,
                const ModelContext *ctx);
    /* d^order/dt^order of output `vr` (order 1..max) at the current point. */
    int (*output_derivative)(void *model, const double *values, const double *derivatives,
                             size_t vr, int order, double *value);
    /* The state as plain doubles, and back (checked: MODEL_ERROR with the reason logged). */
    void (*get_state)(const void *model, double *state);
    int (*set_state)(void *model, const double *state, const ModelContext *ctx);
    /* FMI 3.0 early return: the time from now to the model's next event within h (h or more:
     * none; NULL: the model has no events). */
    double (*next_event)(void *model, const double *values, double h);
    /* FMI 3.0 intermediate update (NULL: none offered): the number of pieces a step of h is
     * cut into, the host's callback called at the end of each but the last; and between two
     * pieces, the inputs moved on over a piece of h as the model's step assumes they move. */
    int (*intermediate_pieces)(const void *model, double h);
    void (*advance_inputs)(double *values, double h);
} Model;

extern const Model MODEL;   /* defined by the model file */
#endif
