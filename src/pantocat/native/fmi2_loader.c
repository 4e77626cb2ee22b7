/* The FMU's binary as every FMI host loads it: a small loader in front of pythonfmu's library.
 *
 * pythonfmu's linux64 library refers to the Python C API but is not linked to libpython,
 * so it loads only into a process that already has Python (a Python host); a C host fails
 * with "undefined symbol: _Py_NoneStruct". And at process exit its global PyState is
 * destroyed by the C++ exit handlers before the library's ELF destructor assigns to it
 * again: a double free ("free(): corrupted unsorted chunks") after the host's last call.
 *
 * This loader, built by pantocat.fmubuild (make fmus) as binaries/linux64/<model>.so with
 * pythonfmu's library beside it as <model>.pythonfmu.so:
 *  - when it is loaded, makes libpython's symbols global if the process has no Python yet
 *    (PANTOCAT_PYTHON_LIBRARY by soname, then at the path it was built with), then loads
 *    pythonfmu's library, so that Python and its extension modules find them;
 *  - forwards every FMI 2.0 co-simulation function to pythonfmu's library;
 *  - releases pythonfmu's PyState from an exit handler registered after that library was
 *    loaded, so it runs before the C++ exit handlers destroy it: the later calls find it empty.
 * A failure to load is reported through the host's logger at fmi2Instantiate.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* glibc 2.34 moved the dl* functions into libc under a new symbol version; binding the old
 * one keeps the loader loadable on older systems (pythonfmu's library needs glibc 2.32). */
#if defined(__x86_64__) && defined(__GLIBC__)
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
#endif

#ifndef PANTOCAT_PYTHON_LIBRARY
#error "define PANTOCAT_PYTHON_LIBRARY (libpython's soname) and PANTOCAT_PYTHON_LIBRARY_PATH"
#endif

static void *pythonfmu;
static char load_error[4096];

#define FMI2_FUNCTIONS(X)                                                                                     \
    X(fmi2GetTypesPlatform) X(fmi2GetVersion) X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) \
    X(fmi2SetupExperiment) X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate)   \
    X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal)       \
    X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate)            \
    X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate)  \
    X(fmi2GetDirectionalDerivative) X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives)        \
    X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus)         \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

#define DECLARE(name) static name##TYPE *real_##name;
FMI2_FUNCTIONS(DECLARE)

static void release_python_state(void) {
    void (*finalize)(void) = (void (*)(void))dlsym(pythonfmu, "finalizePythonInterpreter");
    if (finalize != NULL) finalize();
}

static int ensure_python(void) {
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL) return 1;  /* a Python host */
    if (dlopen(PANTOCAT_PYTHON_LIBRARY, RTLD_NOW | RTLD_GLOBAL) != NULL) return 1;
    if (dlopen(PANTOCAT_PYTHON_LIBRARY_PATH, RTLD_NOW | RTLD_GLOBAL) != NULL) return 1;
    snprintf(load_error, sizeof load_error,
             "the FMU needs the Python library %s (built with %s): install that Python, or put its folder "
             "on LD_LIBRARY_PATH (%s)", PANTOCAT_PYTHON_LIBRARY, PANTOCAT_PYTHON_LIBRARY_PATH, dlerror());
    return 0;
}

__attribute__((constructor)) static void load_pythonfmu(void) {
    Dl_info self;
    char path[4096];
    size_t n;
    if (!ensure_python()) return;
    if (dladdr((void *)load_pythonfmu, &self) == 0 || self.dli_fname == NULL) {
        snprintf(load_error, sizeof load_error, "cannot find the FMU's own binary: %s", dlerror());
        return;
    }
    n = strlen(self.dli_fname);
    if (n < 3 || n + 11 > sizeof path || strcmp(self.dli_fname + n - 3, ".so") != 0) {
        snprintf(load_error, sizeof load_error, "unexpected binary name %s", self.dli_fname);
        return;
    }
    memcpy(path, self.dli_fname, n - 3);
    strcpy(path + n - 3, ".pythonfmu.so");
    pythonfmu = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (pythonfmu == NULL) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, dlerror());
        return;
    }
#define RESOLVE(name) real_##name = (name##TYPE *)dlsym(pythonfmu, #name);
    FMI2_FUNCTIONS(RESOLVE)
    atexit(release_python_state);
}

/* fmi2Instantiate reports a failed load through the host's logger. */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (real_fmi2Instantiate == NULL) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal", "%s",
                              load_error[0] ? load_error : "pythonfmu's library has no fmi2Instantiate");
        return NULL;
    }
    return real_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible,
                                loggingOn);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

#define FORWARD(name, params, args)                       \
    fmi2Status name params {                              \
        if (real_##name == NULL) return fmi2Error;        \
        return real_##name args;                          \
    }

void fmi2FreeInstance(fmi2Component c) {
    if (real_fmi2FreeInstance != NULL) real_fmi2FreeInstance(c);
}
FORWARD(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]),
        (c, on, n, categories))
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                              fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop),
        (c, tolerance_defined, tolerance, start, stop_defined, stop))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2Terminate, (fmi2Component c), (c))
FORWARD(fmi2Reset, (fmi2Component c), (c))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (c, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (c, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (c, state))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), (c, state, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
        (c, state, bytes, size))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state),
        (c, bytes, size, state))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference unknowns[], size_t n_unknowns,
                                       const fmi2ValueReference knowns[], size_t n_knowns, const fmi2Real seed[],
                                       fmi2Real sensitivity[]),
        (c, unknowns, n_unknowns, knowns, n_knowns, seed, sensitivity))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer order[], const fmi2Real value[]),
        (c, vr, n, order, value))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], fmi2Real value[]),
        (c, vr, n, order, value))
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior), (c, t, h, no_set_prior))
FORWARD(fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Status *value), (c, kind, value))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Real *value), (c, kind, value))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value), (c, kind, value))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value), (c, kind, value))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2String *value), (c, kind, value))
