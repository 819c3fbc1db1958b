/* A plain C FMI 2.0 co-simulation host (no Python anywhere): what a C/C++ master does with the
   native PuckFlight.fmu. Compiled by tests/fmu with gcc (Linux) and mingw-w64 (run under Wine).

   Usage: fmi_host UNZIPPED_FMU_DIR GUID [cycles N]
   Runs the full sequence (instantiate, setup, initialise, 300 steps of 1 ms, terminate, free) and
   every error path a master can hit, checking each status, that every message is logged in the
   category of its status, and that the instance goes on after each refusal. With "cycles N" it
   then instantiates/initialises/steps/frees N more times and prints the resident memory growth
   (Linux). Exit 0 when every call returned the status expected; else the first unexpected one is
   printed with its line. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef _WIN32
#include <windows.h>
#define SEP "\\"
#define PLATFORM "win64"
#define EXT ".dll"
#else
#include <dlfcn.h>
#include <unistd.h>
#define SEP "/"
#define PLATFORM "linux64"
#define EXT ".so"
#endif
#include "fmi2Functions.h"

static int logged[5], mismatched;

static void logger(fmi2ComponentEnvironment e, fmi2String inst, fmi2Status s, fmi2String cat, fmi2String msg, ...) {
    static const char *want[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"};
    char text[2048];
    va_list ap;
    (void)e;
    va_start(ap, msg);
    vsnprintf(text, sizeof text, msg, ap);
    va_end(ap);
    if (s >= 0 && s <= 4) {
        logged[s]++;
        if (!cat || strcmp(cat, want[s]) != 0) mismatched++;
    }
    printf("log [%d] %s %s: %s\n", (int)s, inst ? inst : "", cat ? cat : "", text);
}

#define EXPECT(call, want) do { fmi2Status st_ = (call); if (st_ != (want)) { \
    printf("FAIL line %d: status %d (wanted %d) from %s\n", __LINE__, (int)st_, (int)(want), #call); return 10; } } while (0)
#define CHECK(cond) do { if (!(cond)) { printf("FAIL line %d: %s\n", __LINE__, #cond); return 11; } } while (0)

/* value references of the model description (tests/fmu check them against the C glue's enum) */
enum { VR_Z0 = 2, VR_SPEED = 3, VR_MASS = 9, VR_AERO = 12, VR_WIND_Y = 19, VR_X = 21, VR_Y = 22, VR_Z = 23,
       VR_HIT_ICE = 36, VR_IMPACT = 37, VR_DISTANCE = 38 };

static struct {
    fmi2InstantiateTYPE *inst; fmi2FreeInstanceTYPE *freei; fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter; fmi2ExitInitializationModeTYPE *exit_;
    fmi2DoStepTYPE *step; fmi2GetRealTYPE *getr; fmi2SetRealTYPE *setr; fmi2GetIntegerTYPE *geti;
    fmi2GetBooleanTYPE *getb; fmi2SetBooleanTYPE *setb; fmi2TerminateTYPE *term; fmi2ResetTYPE *reset;
    fmi2GetFMUstateTYPE *gets; fmi2SetFMUstateTYPE *sets; fmi2FreeFMUstateTYPE *frees;
    fmi2SerializedFMUstateSizeTYPE *ssize; fmi2SerializeFMUstateTYPE *ser; fmi2DeSerializeFMUstateTYPE *deser;
    fmi2SetDebugLoggingTYPE *dbg;
} f;

static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
static char res[4200];

static long rss_kb(void) {
#ifdef _WIN32
    return -1;
#else
    long pages = 0, resident = 0;
    FILE *fp = fopen("/proc/self/statm", "r");
    if (!fp) return -1;
    if (fscanf(fp, "%ld %ld", &pages, &resident) != 2) resident = -1;
    fclose(fp);
    return resident * (sysconf(_SC_PAGESIZE) / 1024);
#endif
}

static int full_run(const char *guid, double *y_end) {
    fmi2ValueReference vr[3] = {VR_X, VR_Y, VR_Z};
    fmi2Real v[3];
    fmi2Component c = f.inst("cycle", fmi2CoSimulation, guid, res, &cb, fmi2False, fmi2False);
    CHECK(c != NULL);
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(f.enter(c), fmi2OK);
    EXPECT(f.exit_(c), fmi2OK);
    for (int i = 0; i < 20; i++) EXPECT(f.step(c, i * 0.001, 0.001, fmi2True), fmi2OK);
    EXPECT(f.getr(c, vr, 3, v), fmi2OK);
    *y_end = v[1];
    EXPECT(f.term(c), fmi2OK);
    f.freei(c);
    return 0;
}

int main(int argc, char **argv) {
    char lib[4200];
    setvbuf(stdout, NULL, _IONBF, 0);
    if (argc < 3) { printf("usage: %s FMU_DIR GUID [cycles N]\n", argv[0]); return 2; }
    snprintf(lib, sizeof lib, "%s" SEP "binaries" SEP PLATFORM SEP "PuckFlight" EXT, argv[1]);
#ifdef _WIN32
    {
        char *p;
        snprintf(res, sizeof res, "file:///%s/resources", argv[1]);
        for (p = res; *p; p++) if (*p == '\\') *p = '/';
    }
    HMODULE h = LoadLibraryA(lib);
    if (!h) { printf("LoadLibrary failed: %lu\n", (unsigned long)GetLastError()); return 1; }
#define LOOK(name) (void *)GetProcAddress(h, name)
#else
    snprintf(res, sizeof res, "file://%s/resources", argv[1]);
    void *h = dlopen(lib, RTLD_NOW | RTLD_LOCAL);
    if (!h) { printf("dlopen failed: %s\n", dlerror()); return 1; }
#define LOOK(name) dlsym(h, name)
#endif
#define SYM(field, name) *(void **)(&f.field) = LOOK("fmi2" #name); \
    if (!f.field) { printf("missing fmi2" #name "\n"); return 1; }
    SYM(inst, Instantiate) SYM(freei, FreeInstance) SYM(setup, SetupExperiment)
    SYM(enter, EnterInitializationMode) SYM(exit_, ExitInitializationMode) SYM(step, DoStep)
    SYM(getr, GetReal) SYM(setr, SetReal) SYM(geti, GetInteger) SYM(getb, GetBoolean)
    SYM(setb, SetBoolean) SYM(term, Terminate) SYM(reset, Reset) SYM(gets, GetFMUstate)
    SYM(sets, SetFMUstate) SYM(frees, FreeFMUstate) SYM(ssize, SerializedFMUstateSize)
    SYM(ser, SerializeFMUstate) SYM(deser, DeSerializeFMUstate) SYM(dbg, SetDebugLogging)
    const char *guid = argv[2];

    /* refused instantiations: NULL, with the reason logged */
    CHECK(f.inst("wrong", fmi2CoSimulation, "{00000000-0000-0000-0000-000000000000}", res, &cb, fmi2False, fmi2False) == NULL);
    CHECK(f.inst("me", fmi2ModelExchange, guid, res, &cb, fmi2False, fmi2False) == NULL);
    CHECK(f.inst("nores", fmi2CoSimulation, guid, "file:///no/such/folder", &cb, fmi2False, fmi2False) == NULL);
    CHECK(f.inst("nullres", fmi2CoSimulation, guid, NULL, &cb, fmi2False, fmi2False) == NULL);

    fmi2Component c = f.inst("native", fmi2CoSimulation, guid, res, &cb, fmi2False, fmi2False);
    CHECK(c != NULL);
    /* illegal call sequences */
    fmi2Real v[3], one = 1.0;
    fmi2ValueReference vr[3] = {VR_X, VR_Y, VR_Z};
    EXPECT(f.step(c, 0.0, 0.001, fmi2True), fmi2Error);   /* doStep before initialisation */
    EXPECT(f.exit_(c), fmi2Error);                        /* exit before enter */
    EXPECT(f.getr(c, vr, 3, v), fmi2Error);               /* no values before initialisation */
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(f.enter(c), fmi2OK);
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2Error); /* setup in initialisation */
    EXPECT(f.exit_(c), fmi2OK);
    EXPECT(f.enter(c), fmi2Error);                        /* re-initialise after initialisation */
    for (int i = 0; i < 300; i++) EXPECT(f.step(c, i * 0.001, 0.001, fmi2True), fmi2OK);
    EXPECT(f.getr(c, vr, 3, v), fmi2OK);
    printf("t=0.3 x=%.12f y=%.12f z=%.12f\n", v[0], v[1], v[2]);
    CHECK(v[1] > 8.0 && v[1] < 9.5 && v[2] > 0.5);
    EXPECT(f.enter(c), fmi2Error);                        /* EnterInitializationMode after stepping */
    EXPECT(f.step(c, 0.5, 0.001, fmi2True), fmi2Error);   /* not the FMU's time (0.3) */
    EXPECT(f.step(c, 0.3, -0.001, fmi2True), fmi2Error);  /* negative step */
    /* unknown value references and types */
    fmi2ValueReference bad = 999, real_vr = VR_X, bool_vr = VR_HIT_ICE;
    fmi2Integer iv;
    fmi2Boolean bv;
    EXPECT(f.getr(c, &bad, 1, v), fmi2Error);
    EXPECT(f.getr(c, &bool_vr, 1, v), fmi2Error);
    EXPECT(f.getb(c, &real_vr, 1, &bv), fmi2Error);
    EXPECT(f.geti(c, &real_vr, 1, &iv), fmi2Error);
    EXPECT(f.getb(c, &bool_vr, 1, &bv), fmi2OK);
    CHECK(bv == fmi2False);
    EXPECT(f.setr(c, &bad, 1, &one), fmi2Error);
    fmi2ValueReference out_vr = VR_X;
    EXPECT(f.setr(c, &out_vr, 1, &one), fmi2Error);       /* an output */
    fmi2ValueReference speed = VR_SPEED;
    fmi2Real fast = 40.0;
    EXPECT(f.setr(c, &speed, 1, &fast), fmi2Error);       /* a fixed parameter after initialisation */
    const char *nocat = "noSuchCategory";
    EXPECT(f.dbg(c, fmi2True, 1, &nocat), fmi2Error);
    /* a NaN input discards the step and keeps the state; a finite one goes on */
    fmi2ValueReference wind = VR_WIND_Y;
    fmi2Real nan_ = NAN, zero = 0.0;
    EXPECT(f.setr(c, &wind, 1, &nan_), fmi2OK);
    EXPECT(f.step(c, 0.3, 0.001, fmi2True), fmi2Discard);
    EXPECT(f.setr(c, &wind, 1, &zero), fmi2OK);
    EXPECT(f.step(c, 0.3, 0.001, fmi2True), fmi2OK);
    fmi2Real y2;
    EXPECT(f.getr(c, &vr[1], 1, &y2), fmi2OK);
    CHECK(y2 > v[1]);

    /* FMU state: restore and repeat bit for bit; serialised round trip; a foreign state refused */
    fmi2FMUstate s = NULL, s2 = NULL;
    fmi2Real a[3], b[3];
    EXPECT(f.gets(c, &s), fmi2OK);
    for (int i = 0; i < 50; i++) EXPECT(f.step(c, 0.301 + i * 0.001, 0.001, fmi2True), fmi2OK);
    EXPECT(f.getr(c, vr, 3, a), fmi2OK);
    EXPECT(f.sets(c, s), fmi2OK);
    for (int i = 0; i < 50; i++) EXPECT(f.step(c, 0.301 + i * 0.001, 0.001, fmi2True), fmi2OK);
    EXPECT(f.getr(c, vr, 3, b), fmi2OK);
    CHECK(memcmp(a, b, sizeof a) == 0);
    size_t n = 0;
    EXPECT(f.ssize(c, s, &n), fmi2OK);
    fmi2Byte *bytes = (fmi2Byte *)malloc(n);
    EXPECT(f.ser(c, s, bytes, n), fmi2OK);
    EXPECT(f.deser(c, bytes, n, &s2), fmi2OK);
    EXPECT(f.sets(c, s2), fmi2OK);
    for (int i = 0; i < 50; i++) EXPECT(f.step(c, 0.301 + i * 0.001, 0.001, fmi2True), fmi2OK);
    EXPECT(f.getr(c, vr, 3, b), fmi2OK);
    CHECK(memcmp(a, b, sizeof a) == 0);
    EXPECT(f.deser(c, bytes, n - 1, &s2), fmi2Error);     /* truncated */
    {
        /* the same bytes with another GUID: a state of another build */
        char *g = NULL;
        for (size_t i = 0; i + strlen(guid) <= n; i++)
            if (memcmp(bytes + i, guid, strlen(guid)) == 0) { g = bytes + i; break; }
        CHECK(g != NULL);
        g[1] = g[1] == 'a' ? 'b' : 'a';
        EXPECT(f.deser(c, bytes, n, &s2), fmi2Error);
        fmi2FMUstate forged = (fmi2FMUstate)bytes;
        EXPECT(f.sets(c, forged), fmi2Error);
    }
    free(bytes);
    EXPECT(f.frees(c, &s), fmi2OK);
    EXPECT(f.frees(c, &s2), fmi2OK);

    /* fly to the ice: hit_ice, impact_time, distance */
    double t = 0.351;
    for (int i = 0; i < 1000; i++, t = 0.351 + i * 0.001) EXPECT(f.step(c, t, 0.001, fmi2True), fmi2OK);
    fmi2ValueReference land[2] = {VR_IMPACT, VR_DISTANCE};
    fmi2Real lv[2];
    EXPECT(f.getr(c, land, 2, lv), fmi2OK);
    EXPECT(f.getb(c, &bool_vr, 1, &bv), fmi2OK);
    printf("impact_time=%.9f distance=%.6f hit_ice=%d\n", lv[0], lv[1], (int)bv);
    CHECK(bv == fmi2True && lv[0] > 0.9 && lv[0] < 1.2);
    EXPECT(f.term(c), fmi2OK);
    EXPECT(f.step(c, t, 0.001, fmi2True), fmi2Error);     /* after terminate */
    f.freei(c);

    /* invalid parameters: a warning when set, an error at the end of initialisation; Reset recovers */
    fmi2Component d = f.inst("invalid", fmi2CoSimulation, guid, res, &cb, fmi2False, fmi2False);
    CHECK(d != NULL);
    fmi2ValueReference mass = VR_MASS;
    fmi2Real neg = -5.0, heavy = -0.17, ok_speed = 35.0;
    EXPECT(f.setup(d, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(f.enter(d), fmi2OK);
    EXPECT(f.setr(d, &speed, 1, &neg), fmi2Warning);
    EXPECT(f.setr(d, &mass, 1, &heavy), fmi2Warning);
    EXPECT(f.exit_(d), fmi2Error);
    EXPECT(f.step(d, 0.0, 0.001, fmi2True), fmi2Error);
    EXPECT(f.reset(d), fmi2OK);
    EXPECT(f.setup(d, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(f.enter(d), fmi2OK);
    EXPECT(f.setr(d, &speed, 1, &ok_speed), fmi2OK);
    EXPECT(f.exit_(d), fmi2OK);
    EXPECT(f.step(d, 0.0, 0.001, fmi2True), fmi2OK);
    EXPECT(f.term(d), fmi2OK);
    f.freei(d);

    /* speed at the declared max is accepted, just above it refused */
    fmi2Component e = f.inst("limits", fmi2CoSimulation, guid, res, &cb, fmi2False, fmi2False);
    CHECK(e != NULL);
    fmi2Real vmax = 100.0, above = 100.00000000000001;
    EXPECT(f.setup(e, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    EXPECT(f.enter(e), fmi2OK);
    EXPECT(f.setr(e, &speed, 1, &above), fmi2Warning);
    EXPECT(f.setr(e, &speed, 1, &vmax), fmi2OK);
    EXPECT(f.exit_(e), fmi2OK);
    EXPECT(f.term(e), fmi2OK);
    f.freei(e);

    printf("logged: ok %d warning %d discard %d error %d fatal %d; category mismatches %d\n",
           logged[0], logged[1], logged[2], logged[3], logged[4], mismatched);
    CHECK(mismatched == 0);
    CHECK(logged[1] >= 3 && logged[2] >= 1 && logged[3] >= 15);

    if (argc >= 5 && strcmp(argv[3], "cycles") == 0) {
        int cycles = atoi(argv[4]);
        double y_first = 0, y_end = 0;
        long before, after;
        for (int i = 0; i < 100; i++) if (full_run(guid, &y_first)) return 12;
        before = rss_kb();
        for (int i = 0; i < cycles; i++) {
            if (full_run(guid, &y_end)) return 12;
            CHECK(y_end == y_first);
        }
        after = rss_kb();
        printf("cycles=%d rss_before_kb=%ld rss_after_kb=%ld growth_kb=%ld\n", cycles, before, after, after - before);
    }
    printf("OK\n");
    return 0;
}
