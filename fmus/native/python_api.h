/* The part of Python's stable C API the wrapper uses, resolved at run time.
 *
 * The binary links no libpython: every function below is looked up by name in the
 * interpreter that is already in the host process or in the libpython that
 * python_loader.c opens, so one binary serves every Python 3.10+.  Only functions of
 * the stable ABI are used (no macro touches an object's layout), hence no Python
 * headers are needed to build. */
#ifndef PNEUMAROLL_PYTHON_API_H
#define PNEUMAROLL_PYTHON_API_H

#include <stddef.h>
#include <stdint.h>

typedef struct _object PyObject;
typedef intptr_t Py_ssize_t;
typedef int PyGILState_STATE;

#define PYTHON_API(X) \
    X(int, Py_IsInitialized, (void)) \
    X(void, Py_InitializeEx, (int)) \
    X(void *, PyEval_SaveThread, (void)) \
    X(PyGILState_STATE, PyGILState_Ensure, (void)) \
    X(void, PyGILState_Release, (PyGILState_STATE)) \
    X(const char *, Py_GetVersion, (void)) \
    X(void, Py_IncRef, (PyObject *)) \
    X(void, Py_DecRef, (PyObject *)) \
    X(PyObject *, PyImport_ImportModule, (const char *)) \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *)) \
    X(PyObject *, PyObject_CallObject, (PyObject *, PyObject *)) \
    X(int, PyObject_IsTrue, (PyObject *)) \
    X(PyObject *, PyTuple_New, (Py_ssize_t)) \
    X(int, PyTuple_SetItem, (PyObject *, Py_ssize_t, PyObject *)) \
    X(PyObject *, PyTuple_GetItem, (PyObject *, Py_ssize_t)) \
    X(PyObject *, PyList_New, (Py_ssize_t)) \
    X(int, PyList_SetItem, (PyObject *, Py_ssize_t, PyObject *)) \
    X(PyObject *, PyList_GetItem, (PyObject *, Py_ssize_t)) \
    X(Py_ssize_t, PyList_Size, (PyObject *)) \
    X(PyObject *, PyFloat_FromDouble, (double)) \
    X(double, PyFloat_AsDouble, (PyObject *)) \
    X(PyObject *, PyLong_FromLong, (long)) \
    X(long, PyLong_AsLong, (PyObject *)) \
    X(PyObject *, PyBool_FromLong, (long)) \
    X(PyObject *, PyUnicode_FromString, (const char *)) \
    X(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, Py_ssize_t *)) \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t)) \
    X(int, PyBytes_AsStringAndSize, (PyObject *, char **, Py_ssize_t *)) \
    X(PyObject *, PyErr_Occurred, (void)) \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **)) \
    X(void, PyErr_NormalizeException, (PyObject **, PyObject **, PyObject **)) \
    X(void, PyErr_Clear, (void)) \
    X(PyObject *, PyDict_New, (void)) \
    X(PyObject *, PyDict_GetItemString, (PyObject *, const char *)) \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *))

#define PYTHON_API_FIELD(ret, name, args) ret (*name) args;
typedef struct { PYTHON_API(PYTHON_API_FIELD) } PythonApi;
#undef PYTHON_API_FIELD

/* The resolved functions; valid once python_load() has succeeded. */
extern PythonApi py;

/* Make an interpreter usable from any thread (see python_loader.c for the search
 * order).  resources: the FMU's resources folder (for the interpreter recorded at build
 * time).  Returns 0, or -1 with a readable reason in why.  Safe to call from several
 * threads; the work is done once per process. */
int python_load(const char *resources, char *why, size_t why_size);

/* sys.path entries of the interpreter this binary started itself, or NULL when the host
 * had Python already (then its own sys.path stands).  Lines separated by '\n'. */
const char *python_extra_paths(void);

/* Take (1) or release (0) the lock that lets one thread at a time create a slave object:
 * slave scripts import their modules by hand, which is not safe from two threads at once.
 * Taken before the GIL (never while holding it), so it cannot deadlock with it. */
void python_creation_lock(int take);

#endif
