/* An FMI 2.0 co-simulation host that steps several instances, of one FMU or of several, either
 * one after the other on the main thread or all at once, each on a thread of its own
 * (tests/test_native_threads.py, docs/native.md "Threads").
 *
 *   thread_host <jobs file> <steps> <h> sequential|threads
 *
 * The jobs file holds one instance per line, five tab-separated fields:
 *   <binary> <resources URI> <GUID> <inputs: vr=value,...> <outputs: vr,...>
 * The inputs are set before initialisation and held; the outputs are read after every step.
 *
 * Per instance it prints "instance i: <FNV-1a hash of the bytes of every output of every
 * step> <the last step's outputs, %.17g>", so that two runs are compared to the bit, then
 * "wall <seconds> for <steps> steps" of the stepping alone (the threads start together, at a
 * barrier, after every instance is initialised). Exit code 0 when every call returned OK, 1
 * when one did not (the instance and call named), 2 on a bad command line or jobs file. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "fmi2Functions.h"

#define MAX_JOBS 16
#define MAX_VALUES 64
#define LINE 8192

typedef struct {
    char line[LINE];
    const char *binary, *resources, *guid;
    fmi2ValueReference in_vr[MAX_VALUES], out_vr[MAX_VALUES];
    fmi2Real in_value[MAX_VALUES], out_value[MAX_VALUES];
    size_t n_in, n_out;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2Component c;
    uint64_t hash;
    const char *failed; /* the call that did not return OK */
} Job;

static Job jobs[MAX_JOBS];
static size_t n_jobs;
static long steps;
static double h;
static pthread_barrier_t start_line;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s,
                   fmi2String category, fmi2String message, ...)
{
    (void)env; (void)category;
    printf("[%s %d] %s\n", name, s, message);
}

/* "vr=value,..." (with_values) or "vr,...": the count parsed, or -1. */
static long parse_list(char *text, int with_values, fmi2ValueReference *vr, fmi2Real *value)
{
    long n = 0;
    char *save = NULL;
    for (char *item = strtok_r(text, ",", &save); item; item = strtok_r(NULL, ",", &save)) {
        char *end;
        if (n == MAX_VALUES) return -1;
        vr[n] = (fmi2ValueReference)strtoul(item, &end, 10);
        if (end == item) return -1;
        if (with_values) {
            char *number = end + 1;
            if (*end != '=') return -1;
            value[n] = strtod(number, &end);
            if (end == number) return -1;
        }
        if (*end != '\0') return -1;
        n++;
    }
    return n;
}

/* One line of the jobs file into a job: 0 when it parsed. */
static int parse_job(Job *job)
{
    char *field[5], *save = NULL;
    job->line[strcspn(job->line, "\r\n")] = '\0';
    for (int i = 0; i < 5; i++) {
        field[i] = strtok_r(i ? NULL : job->line, "\t", &save);
        if (!field[i]) return 1;
    }
    job->binary = field[0];
    job->resources = field[1];
    job->guid = field[2];
    long n_in = parse_list(field[3], 1, job->in_vr, job->in_value);
    long n_out = parse_list(field[4], 0, job->out_vr, NULL);
    if (n_in < 0 || n_out <= 0) return 1;
    job->n_in = (size_t)n_in;
    job->n_out = (size_t)n_out;
    return 0;
}

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { job->failed = #f; return 1; }
#define CALL(f, ...) if (f(__VA_ARGS__) != fmi2OK) { job->failed = #f; return 1; }

/* Load, instantiate and initialise one job's instance: 0 when every call returned OK. */
static int start_job(Job *job, size_t index)
{
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    char name[32];
    void *lib = dlopen(job->binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { job->failed = "dlopen"; return 1; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2SetReal) LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep) LOAD(fmi2GetReal)
    LOAD(fmi2FreeInstance)
    job->do_step = fmi2DoStep;
    job->get_real = fmi2GetReal;
    job->free_instance = fmi2FreeInstance;
    snprintf(name, sizeof name, "instance%zu", index);
    job->c = fmi2Instantiate(name, fmi2CoSimulation, job->guid, job->resources, &callbacks,
                             fmi2False, fmi2False);
    if (!job->c) { job->failed = "fmi2Instantiate"; return 1; }
    CALL(fmi2SetupExperiment, job->c, fmi2False, 0.0, 0.0, fmi2False, 0.0)
    CALL(fmi2EnterInitializationMode, job->c)
    CALL(fmi2SetReal, job->c, job->in_vr, job->n_in, job->in_value)
    CALL(fmi2ExitInitializationMode, job->c)
    return 0;
}

/* Every step of one instance, its outputs folded into the job's hash. */
static void *step_job(void *arg)
{
    Job *job = arg;
    if (job->c == NULL) return NULL;
    job->hash = 1469598103934665603ULL;
    for (long k = 0; k < steps && !job->failed; k++) {
        if (job->do_step(job->c, (double)k * h, h, fmi2True) != fmi2OK) job->failed = "fmi2DoStep";
        else if (job->get_real(job->c, job->out_vr, job->n_out, job->out_value) != fmi2OK)
            job->failed = "fmi2GetReal";
        const unsigned char *bytes = (const unsigned char *)job->out_value;
        for (size_t i = 0; i < job->n_out * sizeof(fmi2Real); i++) {
            job->hash = (job->hash ^ bytes[i]) * 1099511628211ULL;
        }
    }
    return NULL;
}

static void *step_job_at_start_line(void *arg)
{
    pthread_barrier_wait(&start_line);
    return step_job(arg);
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int read_jobs(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return 1;
    while (n_jobs < MAX_JOBS && fgets(jobs[n_jobs].line, LINE, f)) {
        if (parse_job(&jobs[n_jobs])) { fclose(f); return 1; }
        n_jobs++;
    }
    fclose(f);
    return n_jobs == 0;
}

/* Steps every job, on threads or one after the other; the wall time of the stepping. */
static double run_jobs(int threaded)
{
    pthread_t threads[MAX_JOBS];
    double t0;
    if (!threaded) {
        t0 = now();
        for (size_t i = 0; i < n_jobs; i++) step_job(&jobs[i]);
        return now() - t0;
    }
    pthread_barrier_init(&start_line, NULL, (unsigned)n_jobs + 1);
    for (size_t i = 0; i < n_jobs; i++) pthread_create(&threads[i], NULL, step_job_at_start_line, &jobs[i]);
    pthread_barrier_wait(&start_line);
    t0 = now();
    for (size_t i = 0; i < n_jobs; i++) pthread_join(threads[i], NULL);
    double wall = now() - t0;
    pthread_barrier_destroy(&start_line);
    return wall;
}

int main(int argc, char **argv)
{
    steps = argc == 5 ? strtol(argv[2], NULL, 10) : 0;
    h = argc == 5 ? strtod(argv[3], NULL) : 0.0;
    int threaded = argc == 5 && strcmp(argv[4], "threads") == 0;
    if (argc != 5 || steps < 1 || !(h > 0.0) || (!threaded && strcmp(argv[4], "sequential"))
        || read_jobs(argv[1])) {
        puts("usage: thread_host <jobs file: binary\\tresources\\tguid\\tvr=value,...\\tvr,...> "
             "<steps >= 1> <h > 0> sequential|threads");
        return 2;
    }
    int bad = 0;
    for (size_t i = 0; i < n_jobs && !bad; i++) bad = start_job(&jobs[i], i);
    double wall = bad ? 0.0 : run_jobs(threaded);
    for (size_t i = 0; i < n_jobs; i++) {
        Job *job = &jobs[i];
        if (job->failed) { printf("instance %zu: %s did not return OK\n", i, job->failed); bad = 1; continue; }
        if (!job->c) continue;
        printf("instance %zu: %016llx", i, (unsigned long long)job->hash);
        for (size_t k = 0; k < job->n_out; k++) printf(" %.17g", job->out_value[k]);
        printf("\n");
        job->free_instance(job->c);
    }
    printf("wall %.6f for %ld steps\n", wall, bad ? 0L : steps * (long)n_jobs);
    fflush(stdout);
    return bad;
}
