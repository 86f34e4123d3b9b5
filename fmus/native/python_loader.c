/* Finding, loading and starting a Python interpreter for the FMU.
 *
 * A Python host (fmpy, libcosimpy, ecospy ...) already has an initialised interpreter in its
 * process: the wrapper uses that one and never initialises or finalises anything.  Any other
 * host gets the first usable interpreter of this search order:
 *
 *   1. the executable named by the environment variable PNEUMAROLL_PYTHON;
 *   2. the interpreter the FMU was built with (its path is in resources/pneumaroll_python.txt);
 *   3. python3 (Windows: python) on the PATH.
 *
 * Each candidate is asked (one short subprocess) for its version, its shared libpython, its
 * prefixes and its sys.path: it must answer within PROBE_TIMEOUT_S seconds and in at most
 * PROBE_MAX_BYTES bytes, or it is killed and the next candidate is tried (POSIX; on Windows
 * the answer is read up to the same size, without a time limit); on POSIX it runs in a process
 * group of its own, killed as a whole when the probe ends, so that nothing it started lingers;
 * the libpython is opened with RTLD_GLOBAL (so that extension
 * modules such as numpy resolve against it), the interpreter is initialised without signal
 * handlers and the GIL is released at once, so that every FMI call takes it with
 * PyGILState_Ensure from whatever thread it comes.  The interpreter is never finalised:
 * objects of other FMUs or of the host may still refer to it at process exit. */
#include "python_api.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#ifdef _WIN32
#include <windows.h>
#define popen _popen
#define pclose _pclose
typedef HMODULE Library;
static SRWLOCK load_lock = SRWLOCK_INIT, create_lock = SRWLOCK_INIT;
static void lock(void) { AcquireSRWLockExclusive(&load_lock); }
static void unlock(void) { ReleaseSRWLockExclusive(&load_lock); }
void python_creation_lock(int take)
{
    if (take) AcquireSRWLockExclusive(&create_lock); else ReleaseSRWLockExclusive(&create_lock);
}
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *find_symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static int file_exists(const char *path) { return GetFileAttributesA(path) != INVALID_FILE_ATTRIBUTES; }
static void set_home(const char *home) { if (!getenv("PYTHONHOME")) _putenv_s("PYTHONHOME", home); }
#define DEFAULT_PYTHON "python"
static Library loaded_python(void)
{
    char name[32];
    for (int minor = 10; minor < 40; minor++) {
        snprintf(name, sizeof name, "python3%d.dll", minor);
        HMODULE lib = GetModuleHandleA(name);
        if (lib) return lib;
    }
    return NULL;
}
#else
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
extern char **environ;
typedef void *Library;
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER, create_lock = PTHREAD_MUTEX_INITIALIZER;
static void lock(void) { pthread_mutex_lock(&load_lock); }
static void unlock(void) { pthread_mutex_unlock(&load_lock); }
void python_creation_lock(int take)
{
    if (take) pthread_mutex_lock(&create_lock); else pthread_mutex_unlock(&create_lock);
}
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_GLOBAL); }
static void *find_symbol(Library lib, const char *name) { return dlsym(lib, name); }
static int file_exists(const char *path) { return access(path, F_OK) == 0; }
static void set_home(const char *home) { setenv("PYTHONHOME", home, 0); }
#define DEFAULT_PYTHON "python3"
static Library loaded_python(void)
{
    /* The host process exports Python's symbols (python executable or a libpython it loaded).
     * The handle is the main program's, not RTLD_DEFAULT: glibc defines that as a null
     * pointer, which read as "no Python here" and sent every Python host through the search
     * for an interpreter (a subprocess per FMU binary, and possibly another libpython). */
    Library self = dlopen(NULL, RTLD_NOW);
    if (self && dlsym(self, "Py_IsInitialized")) return self;
    if (self) dlclose(self);
    return NULL;
}
#endif

PythonApi py;

static int loaded;             /* guarded by load_lock */
static char load_error[2048];  /* the reason of a failed load, repeated to later callers */
static char *extra_paths;      /* sys.path of the interpreter started here, or NULL */

const char *python_extra_paths(void) { return extra_paths; }

static int resolve(Library lib, char *why, size_t n)
{
#define PYTHON_API_RESOLVE(ret, name, args) \
    py.name = (ret(*) args)find_symbol(lib, #name); \
    if (!py.name) { snprintf(why, n, "the Python library has no function %s (Python 3.10+ needed)", #name); return -1; }
    PYTHON_API(PYTHON_API_RESOLVE)
#undef PYTHON_API_RESOLVE
    return 0;
}

static int version_ok(const char *version)
{
    int major = 0, minor = 0;
    return sscanf(version, "%d.%d", &major, &minor) == 2 && (major > 3 || (major == 3 && minor >= 10));
}

/* What one candidate interpreter says about itself. */
typedef struct {
    char version[32], library[1024], prefix[1024], exec_prefix[1024], missing[256];
    char *paths; /* its sys.path, one entry a line (malloc'd) */
} Interpreter;

/* Modules the FMUs' Python code needs besides the standard library. */
#define REQUIRED_MODULES "('numpy',)"

static const char QUERY[] =
    "REQUIRED=" REQUIRED_MODULES ";"
    "import os,sys,sysconfig as s;c=s.get_config_var;v=sys.version_info;"
    "n=[x for x in (c('INSTSONAME'),c('LDLIBRARY')) if x and '.so' in x];"
    "d=[x for x in (c('LIBDIR'),c('LIBPL'),os.path.join(c('LIBDIR') or '',c('MULTIARCH') or ''),"
    "os.path.join(sys.base_prefix,'lib')) if x];"
    "n,d=(['python%d%d.dll'%v[:2]],[sys.base_prefix]) if os.name=='nt' else (n,d);"
    "L=[os.path.join(a,b) for a in d for b in n if os.path.isfile(os.path.join(a,b))];"
    "print('PNEUMAROLL-PYTHON');print('%d.%d'%v[:2]);print(L[0] if L else '');"
    "print(sys.base_prefix);print(sys.base_exec_prefix);"
    "import importlib.util as u;print(' '.join(m for m in REQUIRED if not u.find_spec(m)) or '-');"
    "[print(p) for p in sys.path if p]";

static void chomp(char *line) { line[strcspn(line, "\r\n")] = 0; }

#define PROBE_TIMEOUT_S 20
#define PROBE_MAX_BYTES (1 << 20)

/* Append `len` bytes to the growing buffer *text (NUL-terminated); -1 past PROBE_MAX_BYTES. */
static int append(char **text, size_t *used, size_t *capacity, const char *data, size_t len)
{
    if (*used + len > PROBE_MAX_BYTES) return -1;
    if (*used + len + 1 > *capacity) {
        size_t grown_size = 2 * (*used + len + 1);
        char *grown = realloc(*text, grown_size);
        if (!grown) return -1;
        *text = grown;
        *capacity = grown_size;
    }
    memcpy(*text + *used, data, len);
    *used += len;
    (*text)[*used] = 0;
    return 0;
}

/* The standard output of `exe -c QUERY` (malloc'd), or NULL with the reason in why. */
static char *probe(const char *exe, char *why, size_t n)
{
    char *text = NULL, block[4096];
    size_t used = 0, capacity = 0;
    int too_much = 0;
#ifdef _WIN32
    char command[4096];
    snprintf(command, sizeof command, "\"\"%s\" -c \"%s\" 2>NUL\"", exe, QUERY);
    FILE *pipe = popen(command, "r");
    if (!pipe) { snprintf(why, n, "%s: cannot be run", exe); return NULL; }
    size_t got;
    while (!too_much && (got = fread(block, 1, sizeof block, pipe)) > 0)
        too_much = append(&text, &used, &capacity, block, got) != 0;
    if (!too_much) pclose(pipe); /* else leave it: pclose would wait for a process still writing */
#else
    int fds[2];
    if (pipe(fds) != 0) { snprintf(why, n, "%s: cannot be run (no pipe)", exe); return NULL; }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addclose(&actions, fds[1]);
    char *argv[] = {(char *)exe, "-c", (char *)QUERY, NULL};
    /* In a process group of its own, so that whatever it starts ends with it (below). */
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
    posix_spawnattr_setpgroup(&attributes, 0);
    pid_t pid;
    int failed = posix_spawnp(&pid, exe, &actions, &attributes, argv, environ);
    posix_spawnattr_destroy(&attributes);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    if (failed) { close(fds[0]); snprintf(why, n, "%s: cannot be run", exe); return NULL; }
    struct timespec start, now;
    clock_gettime(CLOCK_MONOTONIC, &start);
    int timed_out = 0;
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &now);
        long left = PROBE_TIMEOUT_S * 1000L - ((now.tv_sec - start.tv_sec) * 1000L +
                                               (now.tv_nsec - start.tv_nsec) / 1000000L);
        if (left <= 0) { timed_out = 1; break; }
        struct pollfd waiting = {fds[0], POLLIN, 0};
        int ready = poll(&waiting, 1, (int)left);
        if (ready < 0 && errno == EINTR) continue;
        if (ready <= 0) { timed_out = ready == 0; break; }
        ssize_t got = read(fds[0], block, sizeof block);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break; /* end of its output */
        if (append(&text, &used, &capacity, block, (size_t)got) != 0) { too_much = 1; break; }
    }
    close(fds[0]);
    /* The whole group, whether it answered or not: a candidate's children (a fake interpreter's
     * background processes) must not outlive the probe.  The candidate is not reaped yet, so
     * its pid, the group's id, cannot have been reused. */
    kill(-pid, SIGKILL);
    while (waitpid(pid, NULL, 0) < 0 && errno == EINTR) {}
    if (timed_out) {
        free(text);
        snprintf(why, n, "%s: did not answer within %d s (killed)", exe, PROBE_TIMEOUT_S);
        return NULL;
    }
#endif
    if (too_much) {
        free(text);
        snprintf(why, n, "%s: printed more than %d bytes (not a Python interpreter)", exe, PROBE_MAX_BYTES);
        return NULL;
    }
    if (!text) text = calloc(1, 1);
    if (!text) snprintf(why, n, "%s: out of memory", exe);
    return text;
}

/* Ask `exe` about itself; 0 when it is a usable Python 3.10+ with a shared libpython. */
static int query(const char *exe, Interpreter *out, char *why, size_t n)
{
    memset(out, 0, sizeof *out);
    if (strchr(exe, '"')) { snprintf(why, n, "%s: quotes in the path are not supported", exe); return -1; }
    char *text = probe(exe, why, n);
    if (!text) return -1;
    char *fields[] = {out->version, out->library, out->prefix, out->exec_prefix, out->missing};
    size_t sizes[] = {sizeof out->version, sizeof out->library, sizeof out->prefix, sizeof out->exec_prefix,
                      sizeof out->missing};
    const int n_fields = (int)(sizeof sizes / sizeof sizes[0]);
    int k = -1;
    size_t used = 0, capacity = 0;
    for (char *line = text, *next; line && *line; line = next) {
        next = strchr(line, '\n');
        if (next) *next++ = 0;
        chomp(line);
        if (k < 0) { if (strcmp(line, "PNEUMAROLL-PYTHON") == 0) k = 0; continue; }
        if (k < n_fields) { snprintf(fields[k], sizes[k], "%s", line); k++; continue; }
        size_t len = strlen(line);
        if (used + len + 2 > capacity) {
            capacity = 2 * (used + len + 2);
            char *grown = realloc(out->paths, capacity);
            if (!grown) break;
            out->paths = grown;
        }
        memcpy(out->paths + used, line, len);
        used += len;
        out->paths[used++] = '\n';
        out->paths[used] = 0;
    }
    free(text);
    if (k < n_fields) { snprintf(why, n, "%s: not a working Python interpreter", exe); free(out->paths); return -1; }
    if (!version_ok(out->version)) snprintf(why, n, "%s: Python %s, 3.10+ needed", exe, out->version);
    else if (!out->library[0])
        snprintf(why, n, "%s: Python %s has no shared libpython (a static build; install the "
                 "libpython%s package or use another interpreter)", exe, out->version, out->version);
    else if (strcmp(out->missing, "-") != 0)
        snprintf(why, n, "%s: Python %s lacks %s (pip install %s)", exe, out->version, out->missing, out->missing);
    else return 0;
    free(out->paths);
    out->paths = NULL;
    return -1;
}

static int start(const Interpreter *it, char *why, size_t n)
{
    Library lib = open_library(it->library);
    if (!lib) { snprintf(why, n, "cannot load %s", it->library); return -1; }
    if (resolve(lib, why, n)) return -1;
    if (!py.Py_IsInitialized()) {
        char home[2100];
        if (strcmp(it->prefix, it->exec_prefix) == 0)
            snprintf(home, sizeof home, "%s", it->prefix);
        else
#ifdef _WIN32
            snprintf(home, sizeof home, "%s", it->prefix);
#else
            snprintf(home, sizeof home, "%s:%s", it->prefix, it->exec_prefix);
#endif
        /* The interpreter's prefix, told through its own API where it still has one (so that
         * the host's environment is left alone), else through PYTHONHOME. */
        typedef wchar_t *(*DecodeLocale)(const char *, size_t *);
        typedef void (*SetPythonHome)(const wchar_t *);
        DecodeLocale decode = (DecodeLocale)find_symbol(lib, "Py_DecodeLocale");
        SetPythonHome set_python_home = (SetPythonHome)find_symbol(lib, "Py_SetPythonHome");
        wchar_t *wide_home = decode && set_python_home ? decode(home, NULL) : NULL;
        if (wide_home) set_python_home(wide_home); /* kept for the process's lifetime */
        else set_home(home);
        py.Py_InitializeEx(0);
        py.PyEval_SaveThread(); /* release the GIL: each FMI call takes it */
        extra_paths = it->paths;
    }
    return 0;
}

/* The interpreter recorded at build time: first line of resources/pneumaroll_python.txt. */
static int built_with(const char *resources, char *exe, size_t n)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/pneumaroll_python.txt", resources);
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    int ok = fgets(exe, (int)n, f) != NULL;
    fclose(f);
    if (!ok) return -1;
    chomp(exe);
    return exe[0] && file_exists(exe) ? 0 : -1;
}

static int load_once(const char *resources, char *why, size_t n)
{
    Library host = loaded_python();
    if (host) {
        if (resolve(host, why, n)) return -1;
        if (py.Py_IsInitialized()) {
            if (!version_ok(py.Py_GetVersion())) {
                snprintf(why, n, "the host's Python %.20s is too old (3.10+ needed)", py.Py_GetVersion());
                return -1;
            }
            return 0;
        }
    }
    char exe[4096], tried[1800] = "", reason[600];
    const char *candidates[3] = {getenv("PNEUMAROLL_PYTHON"), NULL, DEFAULT_PYTHON};
    if (built_with(resources, exe, sizeof exe) == 0) candidates[1] = exe;
    for (int i = 0; i < 3; i++) {
        if (!candidates[i] || !candidates[i][0]) continue;
        Interpreter it;
        if (query(candidates[i], &it, reason, sizeof reason) == 0) {
            if (start(&it, reason, sizeof reason) == 0) return 0;
            free(it.paths);
            if (py.Py_IsInitialized && py.Py_IsInitialized()) return -1; /* started, then failed */
        }
        size_t used = strlen(tried);
        snprintf(tried + used, sizeof tried - used, "%s%s", used ? "; " : "", reason);
    }
    snprintf(why, n, "no usable Python 3.10+ interpreter found (tried PNEUMAROLL_PYTHON, the "
             "interpreter the FMU was built with, %s on the PATH): %s", DEFAULT_PYTHON,
             tried[0] ? tried : "none of them exists");
    return -1;
}

int python_load(const char *resources, char *why, size_t why_size)
{
    lock();
    if (!loaded) {
        loaded = load_once(resources, load_error, sizeof load_error) == 0 ? 1 : -1;
    }
    int result = loaded;
    unlock();
    if (result < 0) { snprintf(why, why_size, "%s", load_error); return -1; }
    return 0;
}
