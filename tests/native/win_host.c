/* A small FMI 2.0 / 3.0 co-simulation host for a native FMU's binary, one source compiled for
 * win64 (run under Wine) and for linux64, so that the two platforms' results can be compared
 * to the bit (tests/test_wine.py, docs/native.md "Windows").
 *
 *   host 2|3 <binary> <resources> <token> <steps> <h> <inputs> <outputs>
 *
 * <inputs>  comma-separated vr=value (an FMI 3.0 array: vr=value:value:...), set before
 *           initialisation and held for the whole run; "-" for none (a scenario player);
 * <outputs> comma-separated vr, or vr*n for an FMI 3.0 array of n values.
 *
 * It prints the outputs after every step ("step k: ..."), each with %.17g. Half-way it takes
 * an FMU state and serialises it (printed in hex, so that the two platforms' blobs can be
 * compared too); after the last step it deserialises that blob, sets it and steps the second
 * half again ("replay k: ..."), which must print the same lines. Exit code 0 when every call
 * returned OK, 1 when one did not (the call is named), 2 on a bad command line. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "fmi3Functions.h"

#ifdef _WIN32
#include <windows.h>
static void *open_library(const char *path) { return (void *)LoadLibraryA(path); }
static void *find_symbol(void *library, const char *name)
{
    FARPROC f = GetProcAddress((HMODULE)library, name);
    void *p;
    memcpy(&p, &f, sizeof p); /* a function pointer as data, without a cast the compiler flags */
    return p;
}
#else
#include <dlfcn.h>
static void *open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *find_symbol(void *library, const char *name) { return dlsym(library, name); }
#endif

#define MAX_VALUES 64

typedef struct {
    unsigned vr[MAX_VALUES];
    size_t count[MAX_VALUES]; /* values behind each reference (1 but for FMI 3.0 arrays) */
    double value[MAX_VALUES];
    size_t n, n_values;
} Variables;

/* The operations the run needs, over one FMI version; each returns 0 when the FMU said OK. */
typedef struct {
    int (*instantiate)(void *lib, const char *token, const char *resources);
    int (*initialise)(const Variables *inputs);
    int (*step)(double t, double h);
    int (*get)(const Variables *outputs, double *values);
    int (*save)(unsigned char **blob, size_t *size);
    int (*restore)(const unsigned char *blob, size_t size);
    void (*free_instance)(void);
} Host;

static void *lib;
static int failed(const char *call) { printf("%s did not return OK\n", call); return 1; }
#define LOAD(f) f##TYPE *f = (f##TYPE *)find_symbol(lib, #f); if (!f) return failed(#f);

/* ---- FMI 2.0 ---- */
static fmi2Component c2;

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s,
                    fmi2String category, fmi2String message, ...)
{
    (void)env; (void)category;
    printf("[%s %d] %s\n", name, s, message);
}

static int instantiate2(void *library, const char *token, const char *resources)
{
    static fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};
    lib = library;
    LOAD(fmi2Instantiate)
    c2 = fmi2Instantiate("truck", fmi2CoSimulation, token, resources, &callbacks, fmi2False, fmi2False);
    return c2 ? 0 : failed("fmi2Instantiate");
}

static int initialise2(const Variables *in)
{
    LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode) LOAD(fmi2SetReal)
    LOAD(fmi2ExitInitializationMode)
    if (fmi2SetupExperiment(c2, fmi2False, 0.0, 0.0, fmi2False, 0.0)) return failed("fmi2SetupExperiment");
    if (fmi2EnterInitializationMode(c2)) return failed("fmi2EnterInitializationMode");
    if (in->n && fmi2SetReal(c2, in->vr, in->n, in->value)) return failed("fmi2SetReal");
    return fmi2ExitInitializationMode(c2) ? failed("fmi2ExitInitializationMode") : 0;
}

static int step2(double t, double h)
{
    LOAD(fmi2DoStep)
    return fmi2DoStep(c2, t, h, fmi2True) ? failed("fmi2DoStep") : 0;
}

static int get2(const Variables *out, double *values)
{
    LOAD(fmi2GetReal)
    return fmi2GetReal(c2, out->vr, out->n, values) ? failed("fmi2GetReal") : 0;
}

static int save2(unsigned char **blob, size_t *size)
{
    LOAD(fmi2GetFMUstate) LOAD(fmi2SerializedFMUstateSize) LOAD(fmi2SerializeFMUstate)
    LOAD(fmi2FreeFMUstate)
    fmi2FMUstate state = NULL;
    if (fmi2GetFMUstate(c2, &state)) return failed("fmi2GetFMUstate");
    if (fmi2SerializedFMUstateSize(c2, state, size)) return failed("fmi2SerializedFMUstateSize");
    *blob = malloc(*size);
    if (!*blob || fmi2SerializeFMUstate(c2, state, (fmi2Byte *)*blob, *size)) return failed("fmi2SerializeFMUstate");
    return fmi2FreeFMUstate(c2, &state) ? failed("fmi2FreeFMUstate") : 0;
}

static int restore2(const unsigned char *blob, size_t size)
{
    LOAD(fmi2DeSerializeFMUstate) LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate)
    fmi2FMUstate state = NULL;
    if (fmi2DeSerializeFMUstate(c2, (const fmi2Byte *)blob, size, &state)) return failed("fmi2DeSerializeFMUstate");
    if (fmi2SetFMUstate(c2, state)) return failed("fmi2SetFMUstate");
    return fmi2FreeFMUstate(c2, &state) ? failed("fmi2FreeFMUstate") : 0;
}

static void free2(void)
{
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)find_symbol(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)find_symbol(lib, "fmi2FreeInstance");
    if (terminate && terminate(c2)) failed("fmi2Terminate");
    if (free_instance) free_instance(c2);
}

static const Host FMI2 = {instantiate2, initialise2, step2, get2, save2, restore2, free2};

/* ---- FMI 3.0 ---- */
static fmi3Instance c3;

static void logger3(fmi3InstanceEnvironment env, fmi3Status s, fmi3String category, fmi3String message)
{
    (void)env;
    printf("[%d %s] %s\n", s, category, message);
}

static int instantiate3(void *library, const char *token, const char *resources)
{
    lib = library;
    LOAD(fmi3InstantiateCoSimulation)
    c3 = fmi3InstantiateCoSimulation("truck", token, resources, fmi3False, fmi3False, fmi3False,
                                     fmi3False, NULL, 0, NULL, logger3, NULL);
    return c3 ? 0 : failed("fmi3InstantiateCoSimulation");
}

static int initialise3(const Variables *in)
{
    LOAD(fmi3EnterInitializationMode) LOAD(fmi3SetFloat64) LOAD(fmi3ExitInitializationMode)
    if (fmi3EnterInitializationMode(c3, fmi3False, 0.0, 0.0, fmi3False, 0.0)) return failed("fmi3EnterInitializationMode");
    if (in->n && fmi3SetFloat64(c3, in->vr, in->n, in->value, in->n_values)) return failed("fmi3SetFloat64");
    return fmi3ExitInitializationMode(c3) ? failed("fmi3ExitInitializationMode") : 0;
}

static int step3(double t, double h)
{
    LOAD(fmi3DoStep)
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    return fmi3DoStep(c3, t, h, fmi3True, &event, &terminate, &early, &last) ? failed("fmi3DoStep") : 0;
}

static int get3(const Variables *out, double *values)
{
    LOAD(fmi3GetFloat64)
    return fmi3GetFloat64(c3, out->vr, out->n, values, out->n_values) ? failed("fmi3GetFloat64") : 0;
}

static int save3(unsigned char **blob, size_t *size)
{
    LOAD(fmi3GetFMUState) LOAD(fmi3SerializedFMUStateSize) LOAD(fmi3SerializeFMUState)
    LOAD(fmi3FreeFMUState)
    fmi3FMUState state = NULL;
    if (fmi3GetFMUState(c3, &state)) return failed("fmi3GetFMUState");
    if (fmi3SerializedFMUStateSize(c3, state, size)) return failed("fmi3SerializedFMUStateSize");
    *blob = malloc(*size);
    if (!*blob || fmi3SerializeFMUState(c3, state, (fmi3Byte *)*blob, *size)) return failed("fmi3SerializeFMUState");
    return fmi3FreeFMUState(c3, &state) ? failed("fmi3FreeFMUState") : 0;
}

static int restore3(const unsigned char *blob, size_t size)
{
    LOAD(fmi3DeserializeFMUState) LOAD(fmi3SetFMUState) LOAD(fmi3FreeFMUState)
    fmi3FMUState state = NULL;
    if (fmi3DeserializeFMUState(c3, (const fmi3Byte *)blob, size, &state)) return failed("fmi3DeserializeFMUState");
    if (fmi3SetFMUState(c3, state)) return failed("fmi3SetFMUState");
    return fmi3FreeFMUState(c3, &state) ? failed("fmi3FreeFMUState") : 0;
}

static void free3(void)
{
    fmi3TerminateTYPE *terminate = (fmi3TerminateTYPE *)find_symbol(lib, "fmi3Terminate");
    fmi3FreeInstanceTYPE *free_instance = (fmi3FreeInstanceTYPE *)find_symbol(lib, "fmi3FreeInstance");
    if (terminate && terminate(c3)) failed("fmi3Terminate");
    if (free_instance) free_instance(c3);
}

static const Host FMI3 = {instantiate3, initialise3, step3, get3, save3, restore3, free3};

/* ---- the run ---- */

/* "vr=value[:value...],..." (with_values; FMI 3.0 arrays take one value per element; "-" for
 * none) or "vr[*n],...": 0 when the list parsed. */
static int parse_variables(char *text, int with_values, Variables *v)
{
    memset(v, 0, sizeof *v);
    if (with_values && strcmp(text, "-") == 0) return 0;
    for (char *item = strtok(text, ","); item; item = strtok(NULL, ",")) {
        if (v->n == MAX_VALUES) return 1;
        char *end;
        v->vr[v->n] = (unsigned)strtoul(item, &end, 10);
        if (end == item) return 1;
        if (with_values) {
            if (*end != '=') return 1;
            do {
                if (v->n_values + v->count[v->n] == MAX_VALUES) return 1;
                char *number = end + 1;
                v->value[v->n_values + v->count[v->n]++] = strtod(number, &end);
                if (end == number) return 1;
            } while (*end == ':');
        } else {
            v->count[v->n] = *end == '*' ? (size_t)strtoul(end + 1, &end, 10) : 1;
        }
        if (*end != '\0' || v->count[v->n] == 0) return 1;
        v->n_values += v->count[v->n];
        v->n++;
    }
    return v->n == 0 || v->n_values > MAX_VALUES;
}

static int print_outputs(const Host *host, const char *label, long k, const Variables *out)
{
    double values[MAX_VALUES];
    if (host->get(out, values)) return 1;
    printf("%s %ld:", label, k);
    for (size_t i = 0; i < out->n_values; i++) printf(" %.17g", values[i]);
    printf("\n");
    return 0;
}

/* Steps from..to-1 of h, the outputs printed after each. */
static int run_steps(const Host *host, const char *label, long from, long to, double h, const Variables *out)
{
    for (long k = from; k < to; k++) {
        if (host->step((double)k * h, h) || print_outputs(host, label, k + 1, out)) return 1;
    }
    return 0;
}

static int simulate(const Host *host, long steps, double h, const Variables *in, const Variables *out)
{
    unsigned char *blob = NULL;
    size_t size = 0;
    long half = steps / 2;
    int bad = host->initialise(in) || run_steps(host, "step", 0, half, h, out)
           || host->save(&blob, &size);
    if (!bad) {
        printf("state %lu bytes:", (unsigned long)size);
        for (size_t i = 0; i < size; i++) printf("%02x", blob[i]);
        printf("\n");
        bad = run_steps(host, "step", half, steps, h, out) || host->restore(blob, size)
           || run_steps(host, "replay", half, steps, h, out);
    }
    free(blob);
    return bad;
}

int main(int argc, char **argv)
{
    Variables in, out;
    long steps = argc == 9 ? strtol(argv[5], NULL, 10) : 0;
    double h = argc == 9 ? strtod(argv[6], NULL) : 0.0;
    if (argc != 9 || (strcmp(argv[1], "2") && strcmp(argv[1], "3")) || steps < 2 || !(h > 0.0)
        || parse_variables(argv[7], 1, &in) || parse_variables(argv[8], 0, &out)) {
        puts("usage: host 2|3 <binary> <resources> <token> <steps >= 2> <h > 0> <vr=value,...|-> <vr[*n],...>");
        return 2;
    }
    const Host *host = argv[1][0] == '2' ? &FMI2 : &FMI3;
    if (host == &FMI2 && (in.n != in.n_values || out.n != out.n_values)) {
        puts("FMI 2.0 has no arrays: one value per value reference");
        return 2;
    }
    void *library = open_library(argv[2]);
    if (!library) { printf("cannot load %s\n", argv[2]); return 1; }
    if (host->instantiate(library, argv[4], argv[3])) return 1;
    int bad = simulate(host, steps, h, &in, &out);
    host->free_instance();
    fflush(stdout);
    return bad;
}
