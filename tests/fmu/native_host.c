/* Minimal native FMI 2.0 co-simulation host (no Python in the process): instantiate PuckFlight,
   step 0.3 s at 1 ms, print the position. Usage: native_host UNZIPPED_FMU_DIR GUID VR_OF_x */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdarg.h>
#include <unistd.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment e, fmi2String inst, fmi2Status s, fmi2String cat, fmi2String msg, ...) {
    printf("log [%d] %s\n", s, msg);
}

int main(int argc, char **argv) {
    setvbuf(stdout, NULL, _IONBF, 0);
    char lib[4096], res[4096];
    snprintf(lib, sizeof lib, "%s/binaries/linux64/PuckFlight.so", argv[1]);
    snprintf(res, sizeof res, "file://%s/resources", argv[1]);
    void *h = dlopen(lib, RTLD_NOW | RTLD_LOCAL);
    if (!h) { printf("dlopen failed: %s\n", dlerror()); return 1; }
    fmi2InstantiateTYPE *inst = dlsym(h, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = dlsym(h, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = dlsym(h, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_ = dlsym(h, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *step = dlsym(h, "fmi2DoStep");
    fmi2GetRealTYPE *getr = dlsym(h, "fmi2GetReal");
    fmi2TerminateTYPE *term = dlsym(h, "fmi2Terminate");
    fmi2FreeInstanceTYPE *freei = dlsym(h, "fmi2FreeInstance");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = inst("native", fmi2CoSimulation, argv[2], res, &cb, fmi2False, fmi2True);
    if (!c) { printf("instantiate failed\n"); return 2; }
    setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    enter(c);
    fmi2Status st = exit_(c);
    if (st != fmi2OK) { printf("exitInit status %d\n", st); return 3; }
    for (int i = 0; i < 300; i++) step(c, i * 0.001, 0.001, fmi2True);
    fmi2ValueReference vr[3] = {atoi(argv[3]), atoi(argv[3]) + 1, atoi(argv[3]) + 2};
    fmi2Real v[3];
    getr(c, vr, 3, v);
    printf("t=0.3 x=%.9f y=%.9f z=%.9f\n", v[0], v[1], v[2]);
    term(c);
    freei(c);
    /* End without running exit-time destructors: pythonfmu's library destructor finalises the embedded
       interpreter on its own thread while the process exits, and that Py_Finalize crashed (SIGSEGV in
       scipy's _uarray during the final GC) in about half of the runs seen. All FMI calls are done. */
    _exit(0);
}
