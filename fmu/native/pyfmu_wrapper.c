/* FMI 2.0 co-simulation wrapper for a pythonfmu slave class: the binary of PuckFlight.fmu on Linux.

   It replaces the binary that pythonfmu 0.7 ships (libpythonfmu-export.so) and keeps its protocol:
   the same Python calls on the same Fmi2Slave methods, resources/slavemodule.txt names the module.
   What it does differently, and why (fmu/README.md, "The binary"):
   - a Python exception is logged and returned as fmi2Error; the instance stays alive, so later
     calls and fmi2FreeInstance are safe (pythonfmu 0.7 released the instance's Python objects on any
     exception and touched them again later: use after free, SIGSEGV in the host);
   - a slave method may return an fmi2Status (an int) to report a refusal without raising;
     do_step returns a bool (False: fmi2Discard), as with pythonfmu;
   - warnings and errors always reach the host's logger (category logStatusWarning/...Error), with
     or without debug logging; OK-level messages only with debug logging on;
   - the slave module is imported once; sys.path is restored right after; nothing leaks per instance;
   - a host without Python in the process (a native C host) gets libpython loaded here (dlopen,
     RTLD_GLOBAL) instead of failing on undefined symbols; the interpreter is never finalised
     (numpy and scipy do not support Py_Finalize; finalising at exit crashed native hosts).
   The Python C API is reached through dlsym on stable-ABI functions only, so no Python headers are
   needed to build this and the binary works with any CPython 3.11+ in the host process.

   Build (puckapp fmu build does this): cc -shared -fPIC -O2 -fvisibility=hidden -o X.so this.c -ldl -lpthread
*/
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* ---- the Python C API, resolved at run time ------------------------------------------------- */
typedef struct _object PyObject;
typedef long Py_ssize_t_;
typedef int PyGILState_STATE_;

static struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void *(*EvalSaveThread)(void);
    PyGILState_STATE_ (*GILStateEnsure)(void);
    void (*GILStateRelease)(PyGILState_STATE_);
    PyObject *(*ImportModule)(const char *);
    PyObject *(*GetAttrString)(PyObject *, const char *);
    int (*SetAttrString)(PyObject *, const char *, PyObject *);
    PyObject *(*CallMethod)(PyObject *, const char *, const char *, ...);
    PyObject *(*Call)(PyObject *, PyObject *, PyObject *);
    PyObject *(*BuildValue)(const char *, ...);
    PyObject *(*ListNew)(Py_ssize_t_);
    int (*ListSetItem)(PyObject *, Py_ssize_t_, PyObject *);
    int (*ListInsert)(PyObject *, Py_ssize_t_, PyObject *);
    Py_ssize_t_ (*ListSize)(PyObject *);
    PyObject *(*ListGetItem)(PyObject *, Py_ssize_t_);
    int (*ListSetSlice)(PyObject *, Py_ssize_t_, Py_ssize_t_, PyObject *);
    int (*SequenceDelItem)(PyObject *, Py_ssize_t_);
    Py_ssize_t_ (*SequenceSize)(PyObject *);
    PyObject *(*SequenceGetItem)(PyObject *, Py_ssize_t_);
    double (*FloatAsDouble)(PyObject *);
    PyObject *(*FloatFromDouble)(double);
    long (*LongAsLong)(PyObject *);
    PyObject *(*LongFromLong)(long);
    PyObject *(*BoolFromLong)(long);
    int (*IsTrue)(PyObject *);
    const char *(*UnicodeAsUTF8AndSize)(PyObject *, Py_ssize_t_ *);
    PyObject *(*UnicodeFromString)(const char *);
    PyObject *(*Str)(PyObject *);
    int (*RichCompareBool)(PyObject *, PyObject *, int);
    PyObject *(*ErrOccurred)(void);
    void (*ErrFetch)(PyObject **, PyObject **, PyObject **);
    void (*ErrNormalize)(PyObject **, PyObject **, PyObject **);
    void (*ErrClear)(void);
    void (*ErrRestore)(PyObject *, PyObject *, PyObject *);
    void (*IncRef)(PyObject *);
    void (*DecRef)(PyObject *);
    PyObject *(*BytesFromStringAndSize)(const char *, Py_ssize_t_);
    int (*BytesAsStringAndSize)(PyObject *, char **, Py_ssize_t_ *);
    PyObject *(*DictNew)(void);
    int (*DictSetItemString)(PyObject *, const char *, PyObject *);
    PyObject *(*TupleNew)(Py_ssize_t_);
} py;

static PyObject *py_none, *py_true, *py_false;
static pthread_mutex_t py_lock = PTHREAD_MUTEX_INITIALIZER;
static int py_ready = 0;
static char py_error[2048];
static char py_chosen[3072]; /* which Python runs the slave (logged at instantiation) */

static void *find_symbol(void *lib, const char *name) { return dlsym(lib ? lib : RTLD_DEFAULT, name); }

static int bind_api(void *lib) {
#define BIND(field, name) if (!(*(void **)&py.field = find_symbol(lib, name))) { \
        snprintf(py_error, sizeof py_error, "libpython lacks %s", name); return 0; }
    BIND(IsInitialized, "Py_IsInitialized") BIND(InitializeEx, "Py_InitializeEx")
    BIND(EvalSaveThread, "PyEval_SaveThread") BIND(GILStateEnsure, "PyGILState_Ensure")
    BIND(GILStateRelease, "PyGILState_Release") BIND(ImportModule, "PyImport_ImportModule")
    BIND(GetAttrString, "PyObject_GetAttrString") BIND(SetAttrString, "PyObject_SetAttrString")
    BIND(CallMethod, "PyObject_CallMethod") BIND(Call, "PyObject_Call") BIND(BuildValue, "Py_BuildValue")
    BIND(ListNew, "PyList_New") BIND(ListSetItem, "PyList_SetItem") BIND(ListInsert, "PyList_Insert")
    BIND(ListSize, "PyList_Size") BIND(ListGetItem, "PyList_GetItem") BIND(ListSetSlice, "PyList_SetSlice")
    BIND(SequenceDelItem, "PySequence_DelItem") BIND(SequenceSize, "PySequence_Size")
    BIND(SequenceGetItem, "PySequence_GetItem") BIND(FloatAsDouble, "PyFloat_AsDouble")
    BIND(FloatFromDouble, "PyFloat_FromDouble") BIND(LongAsLong, "PyLong_AsLong")
    BIND(LongFromLong, "PyLong_FromLong") BIND(BoolFromLong, "PyBool_FromLong") BIND(IsTrue, "PyObject_IsTrue")
    BIND(UnicodeAsUTF8AndSize, "PyUnicode_AsUTF8AndSize") BIND(UnicodeFromString, "PyUnicode_FromString")
    BIND(Str, "PyObject_Str") BIND(RichCompareBool, "PyObject_RichCompareBool")
    BIND(ErrOccurred, "PyErr_Occurred") BIND(ErrFetch, "PyErr_Fetch")
    BIND(ErrNormalize, "PyErr_NormalizeException") BIND(ErrClear, "PyErr_Clear") BIND(ErrRestore, "PyErr_Restore")
    BIND(IncRef, "Py_IncRef") BIND(DecRef, "Py_DecRef")
    BIND(BytesFromStringAndSize, "PyBytes_FromStringAndSize")
    BIND(BytesAsStringAndSize, "PyBytes_AsStringAndSize") BIND(DictNew, "PyDict_New")
    BIND(DictSetItemString, "PyDict_SetItemString") BIND(TupleNew, "PyTuple_New")
#undef BIND
    return 1;
}

static void xdecref(PyObject *o) { if (o) py.DecRef(o); }

/* Text of a file (first `n` bytes), or "" */
static void read_text(const char *path, char *buf, size_t n) {
    buf[0] = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return;
    size_t k = fread(buf, 1, n - 1, f);
    buf[k] = 0;
    fclose(f);
}

/* Installation prefix of the libpython that provides the C API: dladdr gives its file; the home is
   the first parent directory (up to 3 levels) holding lib/pythonX.Y/os.py. */
static void python_home_of(void *lib, char *home, size_t nhome, char *libfile, size_t nlib) {
    Dl_info info;
    char path[PATH_MAX], ver[16] = "", probe[PATH_MAX + 64];
    const char *base, *v;
    (void)lib;
    (void)ver;
    home[0] = 0;
    if (!dladdr((void *)py.IsInitialized, &info) || !info.dli_fname) return;
    if (!realpath(info.dli_fname, path)) snprintf(path, sizeof path, "%s", info.dli_fname);
    snprintf(libfile, nlib, "%s", path);
    base = strrchr(path, '/');
    base = base ? base + 1 : path;
    v = strstr(base, "libpython");
    {
        int major = 0, minor = 0;
        if (!v || sscanf(v + 9, "%d.%d", &major, &minor) != 2) return; /* libpython3.so: no version */
        snprintf(ver, sizeof ver, "%d.%d", major, minor);
    }
    if (!*ver) return;
    for (int up = 0; up < 4; up++) {
        char *s = strrchr(path, '/');
        if (!s || s == path) return;
        *s = 0;
        snprintf(probe, sizeof probe, "%s/lib/python%s/os.py", path, ver);
        FILE *f = fopen(probe, "r");
        if (f) {
            fclose(f);
            snprintf(home, nhome, "%s", path);
            return;
        }
    }
}

/* py_chosen += the interpreter's version, prefix and site-packages (logged at each instantiation). */
static void describe_python(void) {
    size_t used;
    PyObject *sys = py.ImportModule("sys"), *site = py.ImportModule("site");
    PyObject *version = sys ? py.GetAttrString(sys, "version") : NULL;
    PyObject *prefix = sys ? py.GetAttrString(sys, "prefix") : NULL;
    PyObject *exe = sys ? py.GetAttrString(sys, "executable") : NULL;
    PyObject *pkgs = site ? py.CallMethod(site, "getsitepackages", NULL) : NULL;
    PyObject *pkgs_s = pkgs ? py.Str(pkgs) : NULL;
    PyObject *vs = version ? py.Str(version) : NULL, *ps = prefix ? py.Str(prefix) : NULL, *es = exe ? py.Str(exe) : NULL;
    py.ErrClear();
    used = strlen(py_chosen);
    snprintf(py_chosen + used, sizeof py_chosen - used, "%sPython %.40s, sys.prefix %s, sys.executable %s, "
             "site-packages %s", used ? "; " : "",
             vs ? py.UnicodeAsUTF8AndSize(vs, NULL) : "?", ps ? py.UnicodeAsUTF8AndSize(ps, NULL) : "?",
             es ? py.UnicodeAsUTF8AndSize(es, NULL) : "?", pkgs_s ? py.UnicodeAsUTF8AndSize(pkgs_s, NULL) : "?");
    py.ErrClear();
    xdecref(pkgs_s); xdecref(pkgs); xdecref(vs); xdecref(ps); xdecref(es);
    xdecref(version); xdecref(prefix); xdecref(exe); xdecref(site); xdecref(sys);
}

/* Make the Python C API usable: the host's interpreter if there is one, else load libpython. */
static int ensure_python(const char *resources) {
    pthread_mutex_lock(&py_lock);
    if (py_ready) { pthread_mutex_unlock(&py_lock); return 1; }
    void *lib = NULL;
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {
        /* A host without Python (a native host): load libpython globally, as LD_PRELOAD would. */
        char tried[1536] = "", hint[1024], path[1280];
        const char *env = getenv("PUCKFLIGHT_LIBPYTHON");
        const char *cands[24];
        int n = 0;
        if (env && *env) cands[n++] = env;
        snprintf(path, sizeof path, "%s/libpython.txt", resources ? resources : ".");
        read_text(path, hint, sizeof hint);
        hint[strcspn(hint, "\r\n")] = 0;
        if (*hint) cands[n++] = hint;
        static const char *sonames[] = {"libpython3.14.so.1.0", "libpython3.13.so.1.0",
                                        "libpython3.12.so.1.0", "libpython3.11.so.1.0",
                                        "libpython3.so"};
        for (size_t i = 0; i < sizeof sonames / sizeof *sonames; i++) cands[n++] = sonames[i];
        for (int i = 0; i < n && !lib; i++) {
            lib = dlopen(cands[i], RTLD_NOW | RTLD_GLOBAL);
            if (!lib && strlen(tried) + strlen(cands[i]) + 3 < sizeof tried) {
                strcat(tried, *tried ? ", " : "");
                strcat(tried, cands[i]);
            }
        }
        if (!lib) {
            snprintf(py_error, sizeof py_error,
                     "no Python in this process and no libpython found (tried %s); set "
                     "PUCKFLIGHT_LIBPYTHON to the path of a shared libpython3.11+ (fmu/README.md)", tried);
            pthread_mutex_unlock(&py_lock);
            return 0;
        }
    }
    if (!bind_api(lib)) { pthread_mutex_unlock(&py_lock); return 0; }
    if (!py.IsInitialized()) {
        /* Our own interpreter: no signal handlers (the host owns them), GIL released for all threads.
           It is never finalised: see the file comment. Its home is the installation the loaded
           libpython belongs to (found with dladdr), not the first python3 on PATH: without this a
           host started with env -i PATH=/usr/bin:/bin got /usr's standard library and no numpy. */
        char home[PATH_MAX] = "", libfile[PATH_MAX] = "";
        const char *user_home = getenv("PYTHONHOME");
        python_home_of(lib, home, sizeof home, libfile, sizeof libfile);
        if (*home && !(user_home && *user_home)) setenv("PYTHONHOME", home, 1);
        py.InitializeEx(0);
        if (*home && !(user_home && *user_home)) unsetenv("PYTHONHOME"); /* the host's children: untouched */
        snprintf(py_chosen, sizeof py_chosen, "libpython %s, home %s", *libfile ? libfile : "(unknown)",
                 (user_home && *user_home) ? user_home : (*home ? home : "(its built-in prefix)"));
        PyObject *sys = py.ImportModule("sys");
        if (sys) {
            PyObject *argv = py.BuildValue("[s]", "PuckFlight");
            if (argv) { py.SetAttrString(sys, "argv", argv); py.DecRef(argv); }
            py.DecRef(sys);
        }
        py.ErrClear();
        py.EvalSaveThread();
    }
    if (!*py_chosen) snprintf(py_chosen, sizeof py_chosen, "the host process's own interpreter");
    PyGILState_STATE_ g = py.GILStateEnsure();
    describe_python();
    py_none = py.BuildValue("");
    py_true = py.BoolFromLong(1);
    py_false = py.BoolFromLong(0);
    py.GILStateRelease(g);
    py_ready = 1;
    pthread_mutex_unlock(&py_lock);
    return 1;
}

/* ---- one instance --------------------------------------------------------------------------- */
typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    char *resources;
    int visible;
    int logging_on;
    char **categories;
    size_t n_categories;
    PyObject *cls;
    PyObject *instance;
    PyObject *queue;
    PyObject *strings; /* keeps the strings of the last fmi2GetString alive */
    double last_time;
    int wants_to_terminate;
} Component;

static int category_on(const Component *c, const char *cat) {
    if (!c->n_categories) return 1;
    for (size_t i = 0; i < c->n_categories; i++)
        if (!strcmp(c->categories[i], "logAll") || (cat && !strcmp(c->categories[i], cat))) return 1;
    return 0;
}

static const char *status_category(fmi2Status s) {
    switch (s) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

/* Pass one message to the host: always for warning and worse, else only with debug logging on.
   '%' is doubled because FMI 2.0 hosts may treat the message as a printf format. */
static void emit(const fmi2CallbackFunctions *cb, const char *name, int logging_on, const Component *c,
                 fmi2Status s, const char *cat, const char *msg) {
    if (!cb || !cb->logger) return;
    if (s < fmi2Warning && !(logging_on && (!c || category_on(c, cat)))) return;
    size_t n = strlen(msg), k = 0;
    char *buf = malloc(2 * n + 1);
    if (!buf) return;
    for (size_t i = 0; i < n; i++) { buf[k++] = msg[i]; if (msg[i] == '%') buf[k++] = '%'; }
    buf[k] = 0;
    cb->logger(cb->componentEnvironment, name ? name : "", s, cat ? cat : status_category(s), buf);
    free(buf);
}

static void logf_(const Component *c, fmi2Status s, const char *fmt, ...) {
    char msg[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit(&c->cb, c->name, c->logging_on, c, s, status_category(s), msg);
}

/* Forward the slave's queued LogMsg objects (status, category, msg) and empty the queue; returns the
   worst status among them, so that a call never returns a status better than what it logged. */
static fmi2Status drain_log(Component *c) {
    fmi2Status worst = fmi2OK;
    if (!c->queue) return worst;
    Py_ssize_t_ n = py.ListSize(c->queue);
    if (n <= 0) { if (n < 0) py.ErrClear(); return worst; }
    for (Py_ssize_t_ i = 0; i < n; i++) {
        PyObject *m = py.ListGetItem(c->queue, i);
        PyObject *st = m ? py.GetAttrString(m, "status") : NULL;
        PyObject *cat = m ? py.GetAttrString(m, "category") : NULL;
        PyObject *txt = m ? py.GetAttrString(m, "msg") : NULL;
        PyObject *txts = txt ? py.Str(txt) : NULL;
        long s = st ? py.LongAsLong(st) : 0;
        const char *cs = (cat && cat != py_none) ? py.UnicodeAsUTF8AndSize(cat, NULL) : NULL;
        const char *ms = txts ? py.UnicodeAsUTF8AndSize(txts, NULL) : NULL;
        if (s < 0 || s > 4) s = fmi2Error;
        if ((fmi2Status)s > worst && (fmi2Status)s != fmi2Pending) worst = (fmi2Status)s;
        py.ErrClear();
        emit(&c->cb, c->name, c->logging_on, c, (fmi2Status)s, cs, ms ? ms : "(unreadable log message)");
        xdecref(st); xdecref(cat); xdecref(txt); xdecref(txts);
    }
    py.ListSetSlice(c->queue, 0, n, NULL);
    py.ErrClear();
    return worst;
}

/* The pending Python exception as "what: Type: message" (and the traceback with debug logging). */
static void log_exception(Component *c, const char *what) {
    PyObject *t = NULL, *v = NULL, *tb = NULL;
    py.ErrFetch(&t, &v, &tb);
    py.ErrNormalize(&t, &v, &tb);
    const char *tname = "Exception", *vs = "";
    PyObject *tn = t ? py.GetAttrString(t, "__name__") : NULL;
    PyObject *vstr = v ? py.Str(v) : NULL;
    if (tn) tname = py.UnicodeAsUTF8AndSize(tn, NULL);
    if (vstr) vs = py.UnicodeAsUTF8AndSize(vstr, NULL);
    py.ErrClear();
    if (c) logf_(c, fmi2Error, "%s: %s: %s", what, tname ? tname : "Exception", vs ? vs : "");
    else snprintf(py_error, sizeof py_error, "%s: %s: %s", what, tname ? tname : "Exception", vs ? vs : "");
    if (c && c->logging_on && t) {
        PyObject *mod = py.ImportModule("traceback");
        PyObject *lines = mod ? py.CallMethod(mod, "format_exception", "(OOO)", t, v ? v : py_none,
                                              tb ? tb : py_none) : NULL;
        PyObject *sep = lines ? py.UnicodeFromString("") : NULL;
        PyObject *joined = sep ? py.CallMethod(sep, "join", "(O)", lines) : NULL;
        if (joined) emit(&c->cb, c->name, 1, c, fmi2OK, "logAll", py.UnicodeAsUTF8AndSize(joined, NULL));
        xdecref(joined); xdecref(sep); xdecref(lines); xdecref(mod);
        py.ErrClear();
    }
    xdecref(tn); xdecref(vstr); xdecref(t); xdecref(v); xdecref(tb);
}

/* Status of a slave call's result: NULL -> exception -> fmi2Error; None/True -> OK; False -> Discard
   for do_step (OK otherwise); an int -> that status. Consumes res. */
static fmi2Status result_status(Component *c, PyObject *res, const char *what, int is_step) {
    fmi2Status s = fmi2OK;
    if (!res) {
        log_exception(c, what);
        s = fmi2Error;
    } else if (res == py_none || res == py_true) {
        s = fmi2OK;
    } else if (res == py_false) {
        s = is_step ? fmi2Discard : fmi2OK;
    } else {
        long v = py.LongAsLong(res);
        if (v == -1 && py.ErrOccurred()) { py.ErrClear(); v = is_step ? (py.IsTrue(res) ? 0 : 2) : 0; }
        s = (v < 0 || v > 4) ? fmi2Error : (fmi2Status)v;
    }
    xdecref(res);
    {
        fmi2Status logged = drain_log(c);
        if (logged > s) s = logged;
    }
    return s;
}

#define GIL_BEGIN PyGILState_STATE_ gil_ = py.GILStateEnsure();
#define GIL_END py.GILStateRelease(gil_);
#define COMP(c) Component *c = (Component *)c_; if (!c) return fmi2Error;

static char *dupstr(const char *s) { return s ? strdup(s) : NULL; }

/* file:///a%20b/resources -> /a b/resources; NULL -> beside this library (binaries/<platform>/..) */
static char *resources_path(const char *uri) {
    char buf[PATH_MAX * 2];
    if (!uri || !*uri) {
        Dl_info info;
        if (!dladdr((void *)&resources_path, &info) || !info.dli_fname) return NULL;
        snprintf(buf, sizeof buf, "%s", info.dli_fname);
        for (int up = 0; up < 3; up++) { char *s = strrchr(buf, '/'); if (!s) return NULL; *s = 0; }
        strncat(buf, "/resources", sizeof buf - strlen(buf) - 1);
        return strdup(buf);
    }
    const char *p = uri;
    if (!strncmp(p, "file://localhost/", 17)) p += 16;
    else if (!strncmp(p, "file:///", 8)) p += 7;
    else if (!strncmp(p, "file:/", 6)) p += 5;
    size_t k = 0;
    for (; *p && k < sizeof buf - 1; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end == 0) { buf[k++] = (char)v; p += 2; continue; }
        }
        buf[k++] = *p;
    }
    while (k > 1 && buf[k - 1] == '/') k--;
    buf[k] = 0;
    return strdup(buf);
}

/* Create the slave object (also for fmi2Reset). Caller holds the GIL. */
static int make_instance(Component *c) {
    PyObject *kw = py.DictNew(), *args = py.TupleNew(0);
    PyObject *name = py.UnicodeFromString(c->name), *res = py.UnicodeFromString(c->resources);
    PyObject *vis = py.BoolFromLong(c->visible);
    int ok = 0;
    if (kw && args && name && res && vis) {
        py.DictSetItemString(kw, "instance_name", name);
        py.DictSetItemString(kw, "resources", res);
        py.DictSetItemString(kw, "visible", vis);
        PyObject *inst = py.Call(c->cls, args, kw);
        if (inst) {
            PyObject *queue = py.CallMethod(inst, "_get_log_queue", NULL);
            if (queue) {
                /* tell the slave that its statuses reach the host (pythonfmu's binary drops them) */
                py.SetAttrString(inst, "statuses_reach_host", py_true);
                py.ErrClear();
                xdecref(c->instance); xdecref(c->queue);
                c->instance = inst; c->queue = queue;
                ok = 1;
            } else {
                py.DecRef(inst);
            }
        }
    }
    xdecref(kw); xdecref(args); xdecref(name); xdecref(res); xdecref(vis);
    if (!ok) log_exception(c, "creating the slave");
    else drain_log(c);
    return ok;
}

/* Import the slave module named in resources/slavemodule.txt (module, then class, one a line),
   with resources on sys.path only during the import. Caller holds the GIL. */
static int load_class(Component *c, const char *guid) {
    char path[PATH_MAX + 64], text[512];
    snprintf(path, sizeof path, "%s/slavemodule.txt", c->resources);
    read_text(path, text, sizeof text);
    char *save = NULL;
    char *module = strtok_r(text, "\r\n", &save), *cls = strtok_r(NULL, "\r\n", &save);
    if (!module || !*module) {
        logf_(c, fmi2Error, "cannot read %s: is the FMU unpacked completely?", path);
        return 0;
    }
    PyObject *sys = py.ImportModule("sys");
    PyObject *sys_path = sys ? py.GetAttrString(sys, "path") : NULL;
    PyObject *entry = py.UnicodeFromString(c->resources);
    if (!sys_path || !entry) { xdecref(sys); xdecref(sys_path); xdecref(entry); log_exception(c, "sys.path"); return 0; }
    py.ListInsert(sys_path, 0, entry);
    PyObject *mod = py.ImportModule(module);
    PyObject *t = NULL, *v = NULL, *tb = NULL;
    if (!mod) py.ErrFetch(&t, &v, &tb);
    /* restore sys.path: remove the entry we inserted (where the import left it) */
    Py_ssize_t_ n = py.SequenceSize(sys_path);
    for (Py_ssize_t_ i = 0; i < n; i++) {
        PyObject *item = py.SequenceGetItem(sys_path, i);
        int same = item == entry;
        xdecref(item);
        if (same) { py.SequenceDelItem(sys_path, i); break; }
    }
    xdecref(entry); xdecref(sys_path); xdecref(sys);
    if (!mod) {
        py.ErrRestore(t, v, tb); /* the import error, to report it */
        log_exception(c, "loading the model");
        return 0;
    }
    if (guid) {
        PyObject *own = py.GetAttrString(mod, "FMU_GUID");
        if (own) {
            const char *g = py.UnicodeAsUTF8AndSize(own, NULL);
            if (g && strcmp(g, guid)) {
                logf_(c, fmi2Error, "GUID mismatch: the host expects %s but this FMU is %s "
                                    "(modelDescription.xml and resources come from different builds)", guid, g);
                py.DecRef(own); py.DecRef(mod);
                return 0;
            }
            py.DecRef(own);
        }
        py.ErrClear();
    }
    c->cls = py.GetAttrString(mod, cls && *cls ? cls : "PuckFlight");
    py.DecRef(mod);
    if (!c->cls) { log_exception(c, "finding the slave class"); return 0; }
    return 1;
}

static void free_component(Component *c) {
    if (!c) return;
    for (size_t i = 0; i < c->n_categories; i++) free(c->categories[i]);
    free(c->categories);
    free(c->name);
    free(c->resources);
    free(c);
}

/* ---- FMI 2.0 functions ---------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Component *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    if (functions) c->cb = *functions;
    c->name = dupstr(instanceName ? instanceName : "PuckFlight");
    c->visible = visible == fmi2True;
    c->logging_on = loggingOn == fmi2True;
    c->last_time = NAN;
    if (fmuType != fmi2CoSimulation) {
        logf_(c, fmi2Error, "this FMU supports co-simulation only (fmi2CoSimulation)");
        free_component(c);
        return NULL;
    }
    c->resources = resources_path(fmuResourceLocation);
    if (!c->resources) {
        logf_(c, fmi2Error, "no resource location given and none found beside the binary");
        free_component(c);
        return NULL;
    }
    if (!ensure_python(c->resources)) {
        logf_(c, fmi2Error, "cannot start Python: %s", py_error);
        free_component(c);
        return NULL;
    }
    logf_(c, fmi2OK, "Python running the slave: %s", py_chosen);
    GIL_BEGIN
    int ok = load_class(c, fmuGUID) && make_instance(c);
    if (!ok) {
        xdecref(c->instance); xdecref(c->queue); xdecref(c->cls);
    }
    GIL_END
    if (!ok) { free_component(c); return NULL; }
    return c;
}

void fmi2FreeInstance(fmi2Component c_) {
    Component *c = (Component *)c_;
    if (!c) return;
    if (py.IsInitialized()) {
        GIL_BEGIN
        drain_log(c);
        xdecref(c->strings); xdecref(c->queue); xdecref(c->instance); xdecref(c->cls);
        GIL_END
    }
    free_component(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c_, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    COMP(c)
    for (size_t i = 0; i < c->n_categories; i++) free(c->categories[i]);
    free(c->categories);
    c->categories = NULL;
    c->n_categories = 0;
    c->logging_on = loggingOn == fmi2True;
    if (n && cats) {
        c->categories = calloc(n, sizeof *c->categories);
        if (!c->categories) return fmi2Error;
        for (size_t i = 0; i < n; i++) c->categories[i] = dupstr(cats[i] ? cats[i] : "");
        c->n_categories = n;
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c_, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    COMP(c)
    GIL_BEGIN
    PyObject *pstop = stopDefined ? py.FloatFromDouble(stop) : (py.IncRef(py_none), py_none);
    PyObject *ptol = tolDefined ? py.FloatFromDouble(tol) : (py.IncRef(py_none), py_none);
    fmi2Status s = result_status(c, py.CallMethod(c->instance, "setup_experiment", "(dOO)", start, pstop, ptol),
                                 "fmi2SetupExperiment", 0);
    xdecref(pstop); xdecref(ptol);
    GIL_END
    return s;
}

static fmi2Status call0(fmi2Component c_, const char *method, const char *what) {
    COMP(c)
    GIL_BEGIN
    fmi2Status s = result_status(c, py.CallMethod(c->instance, method, NULL), what, 0);
    GIL_END
    return s;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return call0(c, "enter_initialization_mode", "fmi2EnterInitializationMode");
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return call0(c, "exit_initialization_mode", "fmi2ExitInitializationMode");
}
fmi2Status fmi2Terminate(fmi2Component c) { return call0(c, "terminate", "fmi2Terminate"); }

fmi2Status fmi2Reset(fmi2Component c_) {
    COMP(c)
    GIL_BEGIN
    int ok = make_instance(c);
    GIL_END
    c->last_time = NAN;
    c->wants_to_terminate = 0;
    return ok ? fmi2OK : fmi2Error;
}

static PyObject *vr_list(const fmi2ValueReference vr[], size_t n) {
    PyObject *l = py.ListNew((Py_ssize_t_)n);
    if (!l) return NULL;
    for (size_t i = 0; i < n; i++) py.ListSetItem(l, (Py_ssize_t_)i, py.LongFromLong((long)vr[i]));
    return l;
}

/* Call getter `method` with the value references; hand each result item to `put`. */
static fmi2Status get_values(Component *c, const fmi2ValueReference vr[], size_t n, const char *method,
                             const char *what, void (*put)(PyObject *, size_t, void *), void *out,
                             PyObject **keep) {
    if (n == 0) return fmi2OK;
    if (!vr || !out) { logf_(c, fmi2Error, "%s: NULL argument", what); return fmi2Error; }
    fmi2Status s = fmi2OK;
    GIL_BEGIN
    PyObject *vrs = vr_list(vr, n);
    PyObject *res = vrs ? py.CallMethod(c->instance, method, "(O)", vrs) : NULL;
    xdecref(vrs);
    if (!res) {
        s = result_status(c, NULL, what, 0);
    } else if (py.SequenceSize(res) != (Py_ssize_t_)n) {
        py.ErrClear();
        logf_(c, fmi2Error, "%s: the slave returned %ld values for %zu references", what,
              (long)py.SequenceSize(res), n);
        py.ErrClear();
        xdecref(res);
        s = fmi2Error;
    } else {
        for (size_t i = 0; i < n; i++) {
            PyObject *item = py.SequenceGetItem(res, (Py_ssize_t_)i);
            if (item) { put(item, i, out); py.DecRef(item); }
        }
        if (py.ErrOccurred()) s = result_status(c, NULL, what, 0);
        if (keep) { xdecref(*keep); *keep = res; } else xdecref(res);
        {
            fmi2Status logged = drain_log(c);
            if (logged > s) s = logged; /* an unknown value reference is logged as an error */
        }
    }
    GIL_END
    return s;
}

static void put_real(PyObject *o, size_t i, void *out) { ((fmi2Real *)out)[i] = py.FloatAsDouble(o); }
static void put_int(PyObject *o, size_t i, void *out) { ((fmi2Integer *)out)[i] = (fmi2Integer)py.LongAsLong(o); }
static void put_bool(PyObject *o, size_t i, void *out) { ((fmi2Boolean *)out)[i] = py.IsTrue(o) > 0 ? fmi2True : fmi2False; }
static void put_str(PyObject *o, size_t i, void *out) { ((fmi2String *)out)[i] = py.UnicodeAsUTF8AndSize(o, NULL); }

fmi2Status fmi2GetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    COMP(c) return get_values(c, vr, n, "get_real", "fmi2GetReal", put_real, v, NULL);
}
fmi2Status fmi2GetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    COMP(c) return get_values(c, vr, n, "get_integer", "fmi2GetInteger", put_int, v, NULL);
}
fmi2Status fmi2GetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    COMP(c) return get_values(c, vr, n, "get_boolean", "fmi2GetBoolean", put_bool, v, NULL);
}
fmi2Status fmi2GetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    COMP(c) return get_values(c, vr, n, "get_string", "fmi2GetString", put_str, (void *)v, &c->strings);
}

typedef PyObject *(*make_value)(const void *, size_t);
static PyObject *mk_real(const void *v, size_t i) { return py.FloatFromDouble(((const fmi2Real *)v)[i]); }
static PyObject *mk_int(const void *v, size_t i) { return py.LongFromLong(((const fmi2Integer *)v)[i]); }
static PyObject *mk_bool(const void *v, size_t i) { return py.BoolFromLong(((const fmi2Boolean *)v)[i] != fmi2False); }
static PyObject *mk_str(const void *v, size_t i) {
    const char *s = ((const fmi2String *)v)[i];
    return py.UnicodeFromString(s ? s : "");
}

static fmi2Status set_values(Component *c, const fmi2ValueReference vr[], size_t n, const void *v,
                             const char *method, const char *what, make_value mk) {
    if (n == 0) return fmi2OK;
    if (!vr || !v) { logf_(c, fmi2Error, "%s: NULL argument", what); return fmi2Error; }
    fmi2Status s;
    GIL_BEGIN
    PyObject *vrs = vr_list(vr, n), *vals = py.ListNew((Py_ssize_t_)n);
    if (vrs && vals) {
        for (size_t i = 0; i < n; i++) py.ListSetItem(vals, (Py_ssize_t_)i, mk(v, i));
        s = result_status(c, py.CallMethod(c->instance, method, "(OO)", vrs, vals), what, 0);
    } else {
        s = result_status(c, NULL, what, 0);
    }
    xdecref(vrs); xdecref(vals);
    GIL_END
    return s;
}

fmi2Status fmi2SetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    COMP(c) return set_values(c, vr, n, v, "set_real", "fmi2SetReal", mk_real);
}
fmi2Status fmi2SetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    COMP(c) return set_values(c, vr, n, v, "set_integer", "fmi2SetInteger", mk_int);
}
fmi2Status fmi2SetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    COMP(c) return set_values(c, vr, n, v, "set_boolean", "fmi2SetBoolean", mk_bool);
}
fmi2Status fmi2SetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    COMP(c) return set_values(c, vr, n, (const void *)v, "set_string", "fmi2SetString", mk_str);
}

fmi2Status fmi2GetFMUstate(fmi2Component c_, fmi2FMUstate *state) {
    COMP(c)
    if (!state) return fmi2Error;
    fmi2Status s = fmi2OK;
    GIL_BEGIN
    PyObject *st = py.CallMethod(c->instance, "_get_fmu_state", NULL);
    if (!st) {
        s = result_status(c, NULL, "fmi2GetFMUstate", 0);
    } else {
        xdecref((PyObject *)*state); /* an existing state is overwritten */
        *state = (fmi2FMUstate)st;
        drain_log(c);
    }
    GIL_END
    return s;
}

fmi2Status fmi2SetFMUstate(fmi2Component c_, fmi2FMUstate state) {
    COMP(c)
    if (!state) { logf_(c, fmi2Error, "fmi2SetFMUstate: NULL state"); return fmi2Error; }
    GIL_BEGIN
    fmi2Status s = result_status(c, py.CallMethod(c->instance, "_set_fmu_state", "(O)", (PyObject *)state),
                                 "fmi2SetFMUstate", 0);
    GIL_END
    return s;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c_, fmi2FMUstate *state) {
    COMP(c)
    if (!state || !*state) return fmi2OK;
    GIL_BEGIN
    py.DecRef((PyObject *)*state);
    GIL_END
    *state = NULL;
    return fmi2OK;
}

/* bytes of a state (new reference) or NULL with the error logged; caller holds the GIL */
static PyObject *state_bytes(Component *c, fmi2FMUstate state, const char *what) {
    PyObject *b = state ? py.CallMethod(c->instance, "_fmu_state_to_bytes", "(O)", (PyObject *)state) : NULL;
    char *p;
    Py_ssize_t_ n;
    if (b && py.BytesAsStringAndSize(b, &p, &n) == 0) return b;
    xdecref(b);
    if (py.ErrOccurred()) log_exception(c, what);
    else logf_(c, fmi2Error, "%s: no state", what);
    return NULL;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c_, fmi2FMUstate state, size_t *size) {
    COMP(c)
    if (!size) return fmi2Error;
    fmi2Status s = fmi2Error;
    GIL_BEGIN
    PyObject *b = state_bytes(c, state, "fmi2SerializedFMUstateSize");
    if (b) {
        char *p;
        Py_ssize_t_ n;
        py.BytesAsStringAndSize(b, &p, &n);
        *size = (size_t)n;
        py.DecRef(b);
        s = fmi2OK;
    }
    drain_log(c);
    GIL_END
    return s;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c_, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    COMP(c)
    fmi2Status s = fmi2Error;
    GIL_BEGIN
    PyObject *b = state_bytes(c, state, "fmi2SerializeFMUstate");
    if (b) {
        char *p;
        Py_ssize_t_ n;
        py.BytesAsStringAndSize(b, &p, &n);
        if ((size_t)n > size || !bytes) {
            logf_(c, fmi2Error, "fmi2SerializeFMUstate: buffer of %zu bytes, the state needs %ld", size, (long)n);
        } else {
            memcpy(bytes, p, (size_t)n);
            s = fmi2OK;
        }
        py.DecRef(b);
    }
    drain_log(c);
    GIL_END
    return s;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c_, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    COMP(c)
    if (!state || (!bytes && size)) return fmi2Error;
    fmi2Status s = fmi2OK;
    GIL_BEGIN
    PyObject *b = py.BytesFromStringAndSize(bytes, (Py_ssize_t_)size);
    PyObject *st = b ? py.CallMethod(c->instance, "_fmu_state_from_bytes", "(O)", b) : NULL;
    xdecref(b);
    if (!st) {
        s = result_status(c, NULL, "fmi2DeSerializeFMUstate", 0);
    } else {
        xdecref((PyObject *)*state);
        *state = (fmi2FMUstate)st;
        drain_log(c);
    }
    GIL_END
    return s;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c_, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    COMP(c) (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    logf_(c, fmi2Error, "fmi2GetDirectionalDerivative is not supported (providesDirectionalDerivative=false)");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    COMP(c) (void)vr; (void)n; (void)order; (void)v;
    logf_(c, fmi2Error, "fmi2SetRealInputDerivatives is not supported (canInterpolateInputs=false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    COMP(c) (void)vr; (void)n; (void)order; (void)v;
    logf_(c, fmi2Error, "fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c_, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    COMP(c) (void)noSetPrior;
    GIL_BEGIN
    fmi2Status s = result_status(c, py.CallMethod(c->instance, "do_step", "(dd)", t, h), "fmi2DoStep", 1);
    if (s == fmi2OK || s == fmi2Warning) {
        c->last_time = t + h;
    } else {
        c->last_time = t;
        PyObject *w = py.GetAttrString(c->instance, "wants_to_terminate");
        c->wants_to_terminate = w ? py.IsTrue(w) > 0 : 0;
        xdecref(w);
        py.ErrClear();
    }
    GIL_END
    return s;
}

fmi2Status fmi2CancelStep(fmi2Component c_) {
    COMP(c)
    logf_(c, fmi2Error, "fmi2CancelStep: fmi2DoStep never runs asynchronously here");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Status *value) {
    COMP(c) (void)s; (void)value;
    return fmi2Discard; /* fmi2DoStepStatus and fmi2PendingStatus only concern asynchronous steps */
}

fmi2Status fmi2GetRealStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Real *value) {
    COMP(c)
    if (s == fmi2LastSuccessfulTime && value) { *value = c->last_time; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Integer *value) {
    COMP(c) (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Boolean *value) {
    COMP(c)
    if (s == fmi2Terminated && value) { *value = c->wants_to_terminate ? fmi2True : fmi2False; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c_, const fmi2StatusKind s, fmi2String *value) {
    COMP(c) (void)s; (void)value;
    return fmi2Discard;
}
