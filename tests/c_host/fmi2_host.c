/* A plain FMI 2.0 co-simulation host in C, as the simulation tools written in C load FMUs:
 * dlopen each FMU's binary, call it through the FMI 2.0 C API, couple the catenary and the
 * pantograph with its own fixed-step Jacobi loop, free everything and exit.
 *
 *   fmi2_host CATENARY_DIR CATENARY_GUID PANTOGRAPH_DIR PANTOGRAPH_GUID STOP_TIME_S STEP_S
 *             VR_CAT_POSITION VR_CAT_HEAD VR_CAT_HEAD_VELOCITY VR_CAT_FORCE
 *             VR_PAN_FORCE VR_PAN_HEAD VR_PAN_HEAD_VELOCITY VR_PAN_POSITION
 *
 * The FMU folders are extracted FMUs; the value references come from their model
 * descriptions (the test reads them). Prints "time_s,contact_force_N" rows on stdout and
 * exits 0 when every call succeeded, 1 otherwise. tests/test_importers.py builds and runs it.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    void *library;
    fmi2Component instance;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2SetRealTYPE *setReal;
    fmi2GetRealTYPE *getReal;
    fmi2DoStepTYPE *doStep;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *freeInstance;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    if (status == fmi2OK) return;  /* the FMUs log their progress at OK: keep stderr for problems */
    fprintf(stderr, "[%s] %s (status %d): ", name, category, (int)status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void *symbol(Fmu *fmu, const char *name) {
    void *address = dlsym(fmu->library, name);
    if (address == NULL) {
        fprintf(stderr, "missing symbol %s: %s\n", name, dlerror());
        exit(1);
    }
    return address;
}

static void load(Fmu *fmu, const char *dir, const char *model, const char *guid, const char *instance_name) {
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model);
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (fmu->library == NULL) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        exit(1);
    }
    fmu->instantiate = symbol(fmu, "fmi2Instantiate");
    fmu->setupExperiment = symbol(fmu, "fmi2SetupExperiment");
    fmu->enterInitializationMode = symbol(fmu, "fmi2EnterInitializationMode");
    fmu->exitInitializationMode = symbol(fmu, "fmi2ExitInitializationMode");
    fmu->setReal = symbol(fmu, "fmi2SetReal");
    fmu->getReal = symbol(fmu, "fmi2GetReal");
    fmu->doStep = symbol(fmu, "fmi2DoStep");
    fmu->terminate = symbol(fmu, "fmi2Terminate");
    fmu->freeInstance = symbol(fmu, "fmi2FreeInstance");
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    fmu->instance = fmu->instantiate(instance_name, fmi2CoSimulation, guid, resources, &callbacks, fmi2False,
                                     fmi2False);
    if (fmu->instance == NULL) {
        fprintf(stderr, "fmi2Instantiate of %s failed\n", model);
        exit(1);
    }
}

#define CHECK(call)                                                   \
    do {                                                              \
        fmi2Status status_ = (call);                                  \
        if (status_ > fmi2Warning) {                                  \
            fprintf(stderr, "%s failed with status %d\n", #call, (int)status_); \
            return 1;                                                 \
        }                                                             \
    } while (0)

int main(int argc, char **argv) {
    Fmu catenary, pantograph;
    fmi2ValueReference cat_in[3], cat_force, pan_force, pan_out[3];
    fmi2Real stop, h, t = 0.0, cat_inputs[3], force, pan_outputs[3];
    long steps, n;
    int i;

    if (argc != 15) {
        fprintf(stderr, "usage: %s CATENARY_DIR GUID PANTOGRAPH_DIR GUID STOP_S STEP_S and 8 value references\n",
                argv[0]);
        return 2;
    }
    stop = atof(argv[5]);
    h = atof(argv[6]);
    for (i = 0; i < 3; i++) cat_in[i] = (fmi2ValueReference)atol(argv[7 + i]);
    cat_force = (fmi2ValueReference)atol(argv[10]);
    pan_force = (fmi2ValueReference)atol(argv[11]);
    for (i = 0; i < 3; i++) pan_out[i] = (fmi2ValueReference)atol(argv[12 + i]);

    load(&catenary, argv[1], "Catenary", argv[2], "Catenary");
    load(&pantograph, argv[3], "Pantograph", argv[4], "Pantograph");
    CHECK(catenary.setupExperiment(catenary.instance, fmi2False, 0.0, 0.0, fmi2True, stop));
    CHECK(pantograph.setupExperiment(pantograph.instance, fmi2False, 0.0, 0.0, fmi2True, stop));
    CHECK(catenary.enterInitializationMode(catenary.instance));
    CHECK(pantograph.enterInitializationMode(pantograph.instance));
    /* One pass of initial values: the pantograph's defaults start it at rest under its
     * initial.contact_force_N; the catenary gets the head it so places before it settles. */
    CHECK(pantograph.getReal(pantograph.instance, pan_out, 3, pan_outputs));
    cat_inputs[0] = pan_outputs[2];
    cat_inputs[1] = pan_outputs[0];
    cat_inputs[2] = pan_outputs[1];
    CHECK(catenary.setReal(catenary.instance, cat_in, 3, cat_inputs));
    CHECK(catenary.exitInitializationMode(catenary.instance));
    CHECK(pantograph.exitInitializationMode(pantograph.instance));
    CHECK(catenary.getReal(catenary.instance, &cat_force, 1, &force));
    printf("time_s,contact_force_N\n%.17g,%.17g\n", t, force);

    steps = (long)(stop / h + 0.5);
    for (n = 0; n < steps; n++) {  /* Jacobi: both step with the other's values at the step start */
        CHECK(pantograph.setReal(pantograph.instance, &pan_force, 1, &force));
        CHECK(pantograph.doStep(pantograph.instance, t, h, fmi2True));
        CHECK(catenary.doStep(catenary.instance, t, h, fmi2True));
        t = (n + 1) * h;
        CHECK(pantograph.getReal(pantograph.instance, pan_out, 3, pan_outputs));
        cat_inputs[0] = pan_outputs[2];
        cat_inputs[1] = pan_outputs[0];
        cat_inputs[2] = pan_outputs[1];
        CHECK(catenary.setReal(catenary.instance, cat_in, 3, cat_inputs));
        CHECK(catenary.getReal(catenary.instance, &cat_force, 1, &force));
        printf("%.17g,%.17g\n", t, force);
    }
    CHECK(catenary.terminate(catenary.instance));
    CHECK(pantograph.terminate(pantograph.instance));
    catenary.freeInstance(catenary.instance);
    pantograph.freeInstance(pantograph.instance);
    dlclose(catenary.library);
    dlclose(pantograph.library);
    return 0;
}
