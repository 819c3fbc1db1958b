/* Minimal native FMI 2.0 co-simulation host, no Python in the process: what a C/C++ master does.
   Loads PuckFlight with dlopen, runs 0.3 s at 1 ms, prints the position, then goes through the error
   paths a master can hit (a NaN input, a negative step, a fixed parameter after initialisation,
   invalid parameters in a second instance), frees everything and returns from main normally, so
   the library and libpython see an ordinary process exit.
   Usage: native_host UNZIPPED_FMU_DIR GUID VR_OF_x VR_OF_wind_y VR_OF_speed VR_OF_mass
   Exit code 0 when every call returned the status expected; the first unexpected one is printed. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static int errors_logged = 0;

static void logger(fmi2ComponentEnvironment e, fmi2String inst, fmi2Status s, fmi2String cat, fmi2String msg, ...) {
    (void)e;
    if (s >= fmi2Error) errors_logged++;
    printf("log [%d] %s %s: %s\n", s, inst ? inst : "", cat ? cat : "", msg);
}

#define EXPECT(call, want) do { fmi2Status st_ = (call); if (st_ != (want)) { \
    printf("unexpected status %d (wanted %d) from %s\n", st_, (want), #call); return 10 + __LINE__ % 80; } } while (0)

int main(int argc, char **argv) {
    setvbuf(stdout, NULL, _IONBF, 0);
    if (argc < 7) { printf("usage: %s FMU_DIR GUID VR_x VR_wind_y VR_speed VR_mass\n", argv[0]); return 2; }
    char lib[4096], res[4096];
    snprintf(lib, sizeof lib, "%s/binaries/linux64/PuckFlight.so", argv[1]);
    snprintf(res, sizeof res, "file://%s/resources", argv[1]);
    void *h = dlopen(lib, RTLD_NOW | RTLD_LOCAL);
    if (!h) { printf("dlopen failed: %s\n", dlerror()); return 1; }
#define SYM(type, name) fmi2##type##TYPE *name = (fmi2##type##TYPE *)dlsym(h, "fmi2" #type); \
    if (!name) { printf("missing fmi2" #type "\n"); return 1; }
    SYM(Instantiate, inst) SYM(SetupExperiment, setup) SYM(EnterInitializationMode, enter)
    SYM(ExitInitializationMode, exit_) SYM(DoStep, step) SYM(GetReal, getr) SYM(SetReal, setr)
    SYM(Terminate, term) SYM(FreeInstance, freei)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vx = (fmi2ValueReference)atoi(argv[3]), vwind = (fmi2ValueReference)atoi(argv[4]);
    fmi2ValueReference vspeed = (fmi2ValueReference)atoi(argv[5]), vmass = (fmi2ValueReference)atoi(argv[6]);

    fmi2Component c = inst("native", fmi2CoSimulation, argv[2], res, &cb, fmi2False, fmi2False);
    if (!c) { printf("instantiate failed\n"); return 3; }
    EXPECT(setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(enter(c), fmi2OK);
    EXPECT(exit_(c), fmi2OK);
    for (int i = 0; i < 300; i++) EXPECT(step(c, i * 0.001, 0.001, fmi2True), fmi2OK);
    fmi2ValueReference vr[3] = {vx, vx + 1, vx + 2};
    fmi2Real v[3];
    EXPECT(getr(c, vr, 3, v), fmi2OK);
    printf("t=0.3 x=%.9f y=%.9f z=%.9f\n", v[0], v[1], v[2]);

    /* error paths: each is refused with a status, and the instance goes on */
    fmi2Real nan_ = NAN, zero = 0.0, fast = 40.0, heavy = -0.17;
    EXPECT(setr(c, &vwind, 1, &nan_), fmi2OK);
    EXPECT(step(c, 0.3, 0.001, fmi2True), fmi2Discard);
    EXPECT(step(c, 0.3, 0.001, fmi2True), fmi2Discard);
    EXPECT(setr(c, &vwind, 1, &zero), fmi2OK);
    EXPECT(step(c, 0.3, -0.001, fmi2True), fmi2Error);
    EXPECT(setr(c, &vspeed, 1, &fast), fmi2Error);
    EXPECT(step(c, 0.3, 0.001, fmi2True), fmi2OK);
    fmi2Real y2;
    EXPECT(getr(c, &vr[1], 1, &y2), fmi2OK);
    if (!(y2 > v[1])) { printf("the puck did not move on after the errors\n"); return 4; }

    /* a second instance with invalid parameters: a warning when set, an error at the end of
       initialisation; then only reset or free are allowed */
    fmi2Component bad = inst("bad", fmi2CoSimulation, argv[2], res, &cb, fmi2False, fmi2False);
    if (!bad) { printf("second instantiate failed\n"); return 3; }
    EXPECT(setup(bad, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(enter(bad), fmi2OK);
    EXPECT(setr(bad, &vmass, 1, &heavy), fmi2Warning);
    EXPECT(exit_(bad), fmi2Error);
    EXPECT(step(bad, 0.0, 0.001, fmi2True), fmi2Error);
    EXPECT(term(bad), fmi2Error);
    freei(bad);

    /* a wrong GUID is refused at instantiation */
    if (inst("wrong", fmi2CoSimulation, "{00000000-0000-0000-0000-000000000000}", res, &cb, fmi2False, fmi2False)) {
        printf("a wrong GUID was accepted\n");
        return 5;
    }
    EXPECT(term(c), fmi2OK);
    freei(c);
    printf("errors logged: %d\n", errors_logged);
    return 0; /* a normal exit: atexit handlers and library destructors run */
}
