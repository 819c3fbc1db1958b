/* PuckFlight: FMI 2.0 co-simulation glue of puckapp's compiled flight core (the native FMU).

   Plain C99, libm only (Modelica Reference-FMUs style: an explicit value-reference enum, one
   instance struct, a state machine checked on every call). The equations are in the core
   (puckapp/physics/native/, puck_core.h), the same C files Python's compiled path builds; this
   file maps FMI variables onto it:
   - parameters (fixed) and their start values: the build writes them, with the coefficient table
     and the GUID, into resources/puckflight.cfg, read at fmi2Instantiate (so one binary serves
     every build, and a profile build differs only in its resources and GUID);
   - wind inputs, held over each communication step; outputs computed from the 14-state.
   Conformance (fmu/README.md, "When something is wrong"): fmi2Error for an illegal call sequence,
   a communication point that is not the FMU's time and an unknown value reference; invalid
   parameters are refused at fmi2ExitInitializationMode with fmi2Error; an FMU state from another
   build (another GUID) is refused with fmi2Error; every message is logged in the category of the
   status returned (warnings and errors always, OK-level messages only with debug logging on). */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "puck_core.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- variables ---------------------------------------------------------------------------- */
typedef enum {
    vr_x0 = 0, vr_y0 = 1, vr_z0 = 2, vr_speed = 3, vr_elevation = 4, vr_azimuth = 5, vr_aoa = 6,
    vr_spin = 7, vr_rho = 8, vr_mass = 9, vr_radius = 10, vr_thickness = 11,
    vr_aero = 12, vr_magnus = 13, /* Boolean parameters */
    vr_cl_scale = 14, vr_cd_scale = 15, vr_cm_scale = 16, vr_max_step = 17,
    vr_wind_x = 18, vr_wind_y = 19, vr_wind_z = 20, /* inputs */
    vr_x = 21, vr_y = 22, vr_z = 23, vr_vx = 24, vr_vy = 25, vr_vz = 26,
    vr_q0 = 27, vr_q1 = 28, vr_q2 = 29, vr_q3 = 30, vr_wx = 31, vr_wy = 32, vr_wz = 33,
    vr_speed_out = 34, vr_alpha = 35, /* real outputs, OUT_* order */
    vr_hit_ice = 36, /* Boolean output */
    vr_impact_time = 37, vr_distance = 38,
    vr_magnus_k = 39,
    N_VR = 40
} ValueReference;

enum { N_OUT = 15 }; /* x .. alpha */

typedef enum { K_PARAM, K_BOOL_PARAM, K_INPUT, K_OUTPUT, K_BOOL_OUTPUT } Kind;

/* Parameter ranges: what fmi2ExitInitializationMode accepts, exactly as the model description
   declares min/max (an open bound is declared as the nearest double inside it). */
typedef struct {
    const char *name;
    const char *unit;
    double lo, hi;
    int lo_open, hi_open;
} Range;

static const Range RANGES[N_VR] = {
    [vr_x0] = {"x0", "m", -100, 100, 0, 0},
    [vr_y0] = {"y0", "m", -100, 100, 0, 0},
    [vr_z0] = {"z0", "m", 0, 100, 0, 0},
    [vr_speed] = {"speed", "m/s", 0, 100, 1, 0},
    [vr_elevation] = {"elevation", "deg", -90, 90, 1, 1},
    [vr_azimuth] = {"azimuth", "deg", -HUGE_VAL, HUGE_VAL, 0, 0},
    [vr_aoa] = {"aoa", "deg", -90, 90, 0, 0},
    [vr_spin] = {"spin", "rev/s", -200, 200, 0, 0},
    [vr_rho] = {"rho", "kg/m3", 0, 5, 1, 0},
    [vr_mass] = {"mass", "kg", 0, HUGE_VAL, 1, 0},
    [vr_radius] = {"radius", "m", 0, HUGE_VAL, 1, 0},
    [vr_thickness] = {"thickness", "m", 0, HUGE_VAL, 1, 0},
    [vr_aero] = {"aero", "", 0, 0, 0, 0},
    [vr_magnus] = {"magnus", "", 0, 0, 0, 0},
    [vr_cl_scale] = {"cl_scale", "1", 0, HUGE_VAL, 0, 0},
    [vr_cd_scale] = {"cd_scale", "1", 0, HUGE_VAL, 0, 0},
    [vr_cm_scale] = {"cm_scale", "1", 0, HUGE_VAL, 0, 0},
    [vr_max_step] = {"max_step", "s", 0, HUGE_VAL, 0, 0},
    [vr_wind_x] = {"wind_x", "m/s", 0, 0, 0, 0},
    [vr_wind_y] = {"wind_y", "m/s", 0, 0, 0, 0},
    [vr_wind_z] = {"wind_z", "m/s", 0, 0, 0, 0},
    [vr_x] = {"x"}, [vr_y] = {"y"}, [vr_z] = {"z"}, [vr_vx] = {"vx"}, [vr_vy] = {"vy"}, [vr_vz] = {"vz"},
    [vr_q0] = {"q0"}, [vr_q1] = {"q1"}, [vr_q2] = {"q2"}, [vr_q3] = {"q3"},
    [vr_wx] = {"wx"}, [vr_wy] = {"wy"}, [vr_wz] = {"wz"}, [vr_speed_out] = {"speed_out"},
    [vr_alpha] = {"alpha"}, [vr_hit_ice] = {"hit_ice"}, [vr_impact_time] = {"impact_time"},
    [vr_distance] = {"distance"},
    [vr_magnus_k] = {"magnus_k", "1", 0, HUGE_VAL, 0, 0},
};

static Kind kind_of(fmi2ValueReference vr) {
    if (vr == vr_aero || vr == vr_magnus) return K_BOOL_PARAM;
    if (vr == vr_hit_ice) return K_BOOL_OUTPUT;
    if (vr >= vr_wind_x && vr <= vr_wind_z) return K_INPUT;
    if (vr >= vr_x && vr <= vr_distance) return K_OUTPUT;
    return K_PARAM;
}

/* ---- the instance ------------------------------------------------------------------------- */
typedef enum {
    M_INSTANTIATED = 1, M_INIT = 2, M_STEP = 4, M_TERMINATED = 8, M_ERROR = 16
} Mode;

#define GUID_MAX 64
#define STATE_MAGIC 0x50464C54u /* "PFLT" */
#define STATE_VERSION 1u

/* Everything that changes during a run: copied whole by fmi2GetFMUstate. No pointers in here. */
typedef struct {
    unsigned magic, version;
    char guid[GUID_MAX];
    int mode;
    double time;
    double value[N_VR]; /* parameters and inputs (Booleans as 0/1) */
    int initialised;    /* a launch state exists */
    double y[PUCK_NSTATE];
    int landed;
    double impact; /* -1 until the rim touches the ice */
    double distance;
    double out[N_OUT];
    double wind_used[3];
} Model;

typedef struct {
    char *name;
    const fmi2CallbackFunctions *cb;
    fmi2Boolean logging_on;
    int log_cat[5]; /* warning, discard, error, fatal, all (OK-level messages) */
    Model m;
    double start[N_VR]; /* the build's start values (resources/puckflight.cfg) */
    puck_params base;   /* the core's parameters with the build's coefficient table */
    puck_params run;    /* base + this run's parameters and wind, prepared */
    int run_ready;      /* run matches m.value (rebuilt after a state is restored) */
    double *record;     /* the core's step records of one piece (path length) */
    long record_capacity;
} Instance;

static const double NOT_YET = -1.0;

/* ---- logging ------------------------------------------------------------------------------ */
static const char *CATEGORIES[5] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                    "logStatusFatal", "logAll"};

static int category_index(fmi2Status s) {
    switch (s) {
    case fmi2Warning: return 0;
    case fmi2Discard: return 1;
    case fmi2Error: return 2;
    case fmi2Fatal: return 3;
    default: return 4;
    }
}

static void vlog(const fmi2CallbackFunctions *cb, const char *name, const Instance *c, fmi2Status s,
                 const char *fmt, va_list ap) {
    char msg[1024];
    int idx = category_index(s);
    if (!cb || !cb->logger) return;
    /* warnings and errors always; OK-level messages only with debug logging on for logAll */
    if (s == fmi2OK || s == fmi2Pending) {
        if (!c || !c->logging_on || !c->log_cat[4]) return;
    }
    vsnprintf(msg, sizeof msg, fmt, ap);
    /* the logger's message is a format string (fmpy, libcosim format it): escape '%' */
    {
        char safe[2100];
        size_t j = 0;
        for (size_t i = 0; msg[i] && j + 2 < sizeof safe; i++) {
            if (msg[i] == '%') safe[j++] = '%';
            safe[j++] = msg[i];
        }
        safe[j] = 0;
        cb->logger(cb->componentEnvironment, name ? name : "PuckFlight", s, CATEGORIES[idx], safe);
    }
}

static void logmsg(const Instance *c, fmi2Status s, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c->cb, c->name, c, s, fmt, ap);
    va_end(ap);
}

static void logcb(const fmi2CallbackFunctions *cb, const char *name, fmi2Status s, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(cb, name, NULL, s, fmt, ap);
    va_end(ap);
}

/* Called on every entry point: is this call allowed in the current mode? */
static int allowed(Instance *c, const char *f, int modes) {
    static const char *names[] = {"instantiated", "initialization mode", "step mode", "terminated", "error"};
    if (c->m.mode & modes) return 1;
    {
        int k = 0, mode = c->m.mode;
        while (mode > 1) { mode >>= 1; k++; }
        logmsg(c, fmi2Error, "%s: %s is not allowed in %s (FMI 2.0 call sequence)", c->name, f, names[k]);
    }
    return 0;
}

#define CHECK(c_, f, modes) Instance *c = (Instance *)(c_); \
    if (!c || !allowed(c, f, modes)) return fmi2Error

/* ---- resources ---------------------------------------------------------------------------- */
static int hexval(int ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* file:///a/b, file:/a/b, file://localhost/a/b, file:///C:/a (Windows) or a plain path -> path */
static char *uri_to_path(const char *uri) {
    const char *p = uri;
    char *out, *q;
    if (!uri) return NULL;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
#ifdef _WIN32
    if (p[0] == '/' && p[1] && p[2] == ':') p++;
#endif
    out = (char *)malloc(strlen(p) + 2);
    if (!out) return NULL;
    for (q = out; *p; p++) {
        if (*p == '%' && hexval(p[1]) >= 0 && hexval(p[2]) >= 0) {
            *q++ = (char)(hexval(p[1]) * 16 + hexval(p[2]));
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = 0;
    while (q > out && (q[-1] == '/' || q[-1] == '\\')) *--q = 0;
    return out;
}

static int index_of(const char *name) {
    for (int i = 0; i < N_VR; i++)
        if (RANGES[i].name && strcmp(RANGES[i].name, name) == 0) return i;
    return -1;
}

/* Reads resources/puckflight.cfg: "guid G", "start NAME VALUE", "cn VALUE", "row A CD CL CM".
   Numbers are written by the build in C-locale repr form. Returns an error text or NULL. */
static const char *read_config(Instance *c, const char *dir, char *guid, char *why, size_t nwhy) {
    char path[4096], line[512];
    FILE *f;
    int rows = 0;
    double alpha[PUCK_MAX_ROWS], cd[PUCK_MAX_ROWS], cl[PUCK_MAX_ROWS], cm[PUCK_MAX_ROWS], cn = -1;
    snprintf(path, sizeof path, "%s/puckflight.cfg", dir);
    f = fopen(path, "r");
    if (!f) {
        snprintf(why, nwhy, "cannot open %s (is fmuResourceLocation the FMU's resources folder?)", path);
        return why;
    }
    guid[0] = 0;
    while (fgets(line, sizeof line, f)) {
        char key[32], name[64];
        double a, b, d, e;
        if (line[0] == '#' || line[0] == '\n') continue;
        if (sscanf(line, "guid %63s", guid) == 1) continue;
        if (sscanf(line, "start %63s %lf", name, &a) == 2) {
            int k = index_of(name);
            if (k < 0 || kind_of((fmi2ValueReference)k) >= K_OUTPUT) {
                snprintf(why, nwhy, "%s: unknown start value %s", path, name);
                fclose(f);
                return why;
            }
            c->start[k] = a;
            continue;
        }
        if (sscanf(line, "cn %lf", &a) == 1) { cn = a; continue; }
        if (sscanf(line, "row %lf %lf %lf %lf", &a, &b, &d, &e) == 4) {
            if (rows >= PUCK_MAX_ROWS) {
                snprintf(why, nwhy, "%s: more than %d coefficient rows", path, PUCK_MAX_ROWS);
                fclose(f);
                return why;
            }
            alpha[rows] = a; cd[rows] = b; cl[rows] = d; cm[rows] = e;
            rows++;
            continue;
        }
        if (sscanf(line, "%31s", key) == 1) {
            snprintf(why, nwhy, "%s: cannot read the line starting %s", path, key);
            fclose(f);
            return why;
        }
    }
    fclose(f);
    if (!guid[0] || (rows && (rows < 3 || cn < 0))) {
        snprintf(why, nwhy, "%s: incomplete (needs a guid; a table needs cn and at least 3 rows)", path);
        return why;
    }
    puck_params_default(&c->base);
    if (rows) {
        int rc = puck_params_set_table(&c->base, rows, alpha, cd, cl, cm, cn);
        if (rc == PUCK_OK) rc = puck_params_prepare(&c->base);
        if (rc != PUCK_OK) {
            snprintf(why, nwhy, "%s: the coefficient table is refused: %s", path, puck_strerror(rc));
            return why;
        }
    }
    return NULL;
}

/* ---- the model ---------------------------------------------------------------------------- */
static const char *check_param(int k, double v, char *why, size_t n) {
    const Range *r = &RANGES[k];
    int lo_ok, hi_ok;
    if (!isfinite(v)) {
        snprintf(why, n, "%s = %.17g: must be a finite number", r->name, v);
        return why;
    }
    lo_ok = r->lo_open ? v > r->lo : v >= r->lo;
    hi_ok = r->hi_open ? v < r->hi : v <= r->hi;
    if (lo_ok && hi_ok) return NULL;
    {
        char lo[64] = "", hi[64] = "";
        if (!isinf(r->lo)) snprintf(lo, sizeof lo, "%.17g %s ", r->lo, r->lo_open ? "<" : "<=");
        if (!isinf(r->hi)) snprintf(hi, sizeof hi, " %s %.17g", r->hi_open ? "<" : "<=", r->hi);
        snprintf(why, n, "%s = %.17g %s: out of range, needs %s%s%s", r->name, v, r->unit, lo, r->name, hi);
    }
    return why;
}

/* c->run from c->base and the current parameter values (the core validates them again). */
static int prepare_run(Instance *c, char *why, size_t n) {
    const double *value = c->m.value;
    puck_params *p = &c->run;
    int rc;
    memcpy(p, &c->base, sizeof *p);
    p->mass = value[vr_mass];
    p->radius = value[vr_radius];
    p->thickness = value[vr_thickness];
    p->rho = value[vr_rho];
    p->aero = value[vr_aero] != 0;
    p->magnus = value[vr_magnus] != 0;
    p->magnus_k = value[vr_magnus_k];
    p->cl_scale = value[vr_cl_scale];
    p->cd_scale = value[vr_cd_scale];
    p->cm_scale = value[vr_cm_scale];
    p->wind[0] = c->m.wind_used[0];
    p->wind[1] = c->m.wind_used[1];
    p->wind[2] = c->m.wind_used[2];
    rc = puck_params_prepare(p);
    if (rc != PUCK_OK) {
        snprintf(why, n, "the flight core refuses the parameters: %s", puck_strerror(rc));
        c->run_ready = 0;
        return rc;
    }
    c->run_ready = 1;
    return PUCK_OK;
}

/* The 14-state of a launch given as the FMU's angles (model.launch_from_angles + initial_state). */
static void launch_state(const puck_params *p, const double *value, double y[PUCK_NSTATE]) {
    double e = value[vr_elevation] * M_PI / 180, a = value[vr_azimuth] * M_PI / 180;
    double al = value[vr_aoa] * M_PI / 180, spin = value[vr_spin], speed = value[vr_speed];
    double d[3] = {cos(e) * sin(a), cos(e) * cos(a), sin(e)};
    double up[3] = {-sin(e) * sin(a), -sin(e) * cos(a), cos(e)};
    double n[3], yb[3], xb[3], m[3][3], qx, qy, qz, qw, tr, s, nq;
    double w = 2 * M_PI * spin;
    for (int i = 0; i < 3; i++) {
        n[i] = cos(al) * up[i] - sin(al) * d[i];
        yb[i] = cos(al) * d[i] + sin(al) * up[i];
    }
    xb[0] = yb[1] * n[2] - yb[2] * n[1];
    xb[1] = yb[2] * n[0] - yb[0] * n[2];
    xb[2] = yb[0] * n[1] - yb[1] * n[0];
    for (int i = 0; i < 3; i++) { m[i][0] = xb[i]; m[i][1] = yb[i]; m[i][2] = n[i]; }
    tr = m[0][0] + m[1][1] + m[2][2]; /* rotation matrix -> quaternion (x, y, z, w), Shepperd */
    if (tr > 0) {
        s = 2 * sqrt(tr + 1);
        qw = 0.25 * s; qx = (m[2][1] - m[1][2]) / s; qy = (m[0][2] - m[2][0]) / s; qz = (m[1][0] - m[0][1]) / s;
    } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
        s = 2 * sqrt(1 + m[0][0] - m[1][1] - m[2][2]);
        qw = (m[2][1] - m[1][2]) / s; qx = 0.25 * s; qy = (m[0][1] + m[1][0]) / s; qz = (m[0][2] + m[2][0]) / s;
    } else if (m[1][1] > m[2][2]) {
        s = 2 * sqrt(1 + m[1][1] - m[0][0] - m[2][2]);
        qw = (m[0][2] - m[2][0]) / s; qx = (m[0][1] + m[1][0]) / s; qy = 0.25 * s; qz = (m[1][2] + m[2][1]) / s;
    } else {
        s = 2 * sqrt(1 + m[2][2] - m[0][0] - m[1][1]);
        qw = (m[1][0] - m[0][1]) / s; qx = (m[0][2] + m[2][0]) / s; qy = (m[1][2] + m[2][1]) / s; qz = 0.25 * s;
    }
    nq = 1 / sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
    {
        double pos[3] = {value[vr_x0], value[vr_y0], value[vr_z0]}, vel[3], q[4], om[3];
        for (int i = 0; i < 3; i++) { vel[i] = speed * d[i]; om[i] = w * n[i]; }
        q[0] = qx * nq; q[1] = qy * nq; q[2] = qz * nq; q[3] = qw * nq;
        puck_initial_state(p, pos, vel, q, om, y);
    }
}

/* The real outputs of a state (cosim.output_values), the quaternion in the previous hemisphere. */
static void outputs_of(const double *value, const double y[PUCK_NSTATE], const double wind[3],
                       const double *prev, double out[N_OUT]) {
    double px = y[6], py = y[7], pz = y[8], pw = y[9], psi = y[13];
    double inv = 1 / sqrt(px * px + py * py + pz * pz + pw * pw), s, c, qx, qy, qz, qw, qn;
    double nx, ny, nz, hn, ws, ix, ia, ux, uy, uz, us, sa;
    double m = value[vr_mass], r = value[vr_radius], h = value[vr_thickness];
    px *= inv; py *= inv; pz *= inv; pw *= inv;
    s = sin(0.5 * psi); c = cos(0.5 * psi);
    qx = px * c + py * s; qy = py * c - px * s; qz = pw * s + pz * c; qw = pw * c - pz * s;
    qn = 1 / sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
    if (qw < 0) qn = -qn;
    qx *= qn; qy *= qn; qz *= qn; qw *= qn;
    nx = 2 * (px * pz + pw * py); ny = 2 * (py * pz - pw * px); nz = pw * pw - px * px - py * py + pz * pz;
    ia = 0.5 * m * r * r;
    ix = m * (3 * r * r + h * h) / 12;
    hn = y[10] * nx + y[11] * ny + y[12] * nz;
    ws = hn / ia;
    out[0] = y[0]; out[1] = y[1]; out[2] = y[2];
    out[3] = y[3]; out[4] = y[4]; out[5] = y[5];
    out[6] = qw; out[7] = qx; out[8] = qy; out[9] = qz;
    out[10] = (y[10] - hn * nx) / ix + ws * nx;
    out[11] = (y[11] - hn * ny) / ix + ws * ny;
    out[12] = (y[12] - hn * nz) / ix + ws * nz;
    out[13] = sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5]);
    ux = y[3] - wind[0]; uy = y[4] - wind[1]; uz = y[5] - wind[2];
    us = sqrt(ux * ux + uy * uy + uz * uz);
    sa = us > 0 ? -(ux * nx + uy * ny + uz * nz) / us : 0.0;
    out[14] = asin(sa < -1 ? -1 : sa > 1 ? 1 : sa) * 180 / M_PI;
    if (prev && out[6] * prev[6] + out[7] * prev[7] + out[8] * prev[8] + out[9] * prev[9] < 0)
        for (int i = 6; i < 10; i++) out[i] = -out[i];
}

static void reset_model(Instance *c) {
    Model *m = &c->m;
    memcpy(m->value, c->start, sizeof m->value);
    m->mode = M_INSTANTIATED;
    m->time = 0;
    m->initialised = 0;
    m->landed = 0;
    m->impact = NOT_YET;
    m->distance = 0;
    memset(m->y, 0, sizeof m->y);
    for (int i = 0; i < N_OUT; i++) m->out[i] = NAN;
    m->wind_used[0] = m->wind_used[1] = m->wind_used[2] = 0;
}

/* Before initialisation ends the outputs show the launch state of the current parameters. */
static void preview(Instance *c) {
    Model *m = &c->m;
    char why[256];
    double y[PUCK_NSTATE], zero[3] = {0, 0, 0};
    m->wind_used[0] = m->wind_used[1] = m->wind_used[2] = 0;
    for (int k = 0; k < N_VR; k++) {
        Kind kk = kind_of((fmi2ValueReference)k);
        if ((kk == K_PARAM) && check_param(k, m->value[k], why, sizeof why)) {
            for (int i = 0; i < N_OUT; i++) m->out[i] = NAN;
            return;
        }
    }
    if (prepare_run(c, why, sizeof why) != PUCK_OK) {
        for (int i = 0; i < N_OUT; i++) m->out[i] = NAN;
        return;
    }
    launch_state(&c->run, m->value, y);
    outputs_of(m->value, y, zero, NULL, m->out);
}

/* ---- FMI: life cycle ---------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    char *dir, guid[GUID_MAX], why[4600];
    const char *name = instanceName ? instanceName : "PuckFlight";
    (void)visible;
    if (fmuType != fmi2CoSimulation) {
        logcb(functions, name, fmi2Error, "%s: PuckFlight is a co-simulation FMU only; fmi2ModelExchange refused", name);
        return NULL;
    }
    if (!fmuGUID) {
        logcb(functions, name, fmi2Error, "%s: fmi2Instantiate without a GUID", name);
        return NULL;
    }
    dir = uri_to_path(fmuResourceLocation);
    if (!dir) {
        logcb(functions, name, fmi2Error, "%s: fmi2Instantiate needs fmuResourceLocation (the FMU's resources folder)", name);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    if (!c) { free(dir); return NULL; }
    c->name = (char *)malloc(strlen(name) + 1);
    if (!c->name) { free(c); free(dir); return NULL; }
    strcpy(c->name, name);
    c->cb = functions;
    c->logging_on = loggingOn;
    for (int i = 0; i < 5; i++) c->log_cat[i] = 1;
    if (read_config(c, dir, guid, why, sizeof why)) {
        logcb(functions, name, fmi2Error, "%s: cannot start: %s", name, why);
        free(dir); free(c->name); free(c);
        return NULL;
    }
    free(dir);
    if (strcmp(guid, fmuGUID) != 0) {
        logcb(functions, name, fmi2Error, "%s: GUID mismatch: the host gave %s, this FMU is %s", name, fmuGUID, guid);
        free(c->name); free(c);
        return NULL;
    }
    c->record_capacity = 64;
    c->m.magic = STATE_MAGIC;
    c->m.version = STATE_VERSION;
    strncpy(c->m.guid, guid, GUID_MAX - 1);
    reset_model(c);
    preview(c);
    logmsg(c, fmi2OK, "%s: instantiated (PuckFlight native, GUID %s)", c->name, guid);
    return c;
}

void fmi2FreeInstance(fmi2Component c_) {
    Instance *c = (Instance *)c_;
    if (!c) return;
    free(c->record);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c_, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    CHECK(c_, "fmi2SetDebugLogging", M_INSTANTIATED | M_INIT | M_STEP | M_TERMINATED | M_ERROR);
    c->logging_on = loggingOn;
    if (n == 0) {
        for (int i = 0; i < 5; i++) c->log_cat[i] = 1;
        return fmi2OK;
    }
    for (int i = 0; i < 5; i++) c->log_cat[i] = 0;
    for (size_t i = 0; i < n; i++) {
        int found = 0;
        for (int k = 0; k < 5; k++)
            if (cats[i] && strcmp(cats[i], CATEGORIES[k]) == 0) { c->log_cat[k] = 1; found = 1; }
        if (!found) {
            logmsg(c, fmi2Error, "%s: fmi2SetDebugLogging: unknown log category %s", c->name, cats[i] ? cats[i] : "(null)");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c_, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    CHECK(c_, "fmi2SetupExperiment", M_INSTANTIATED);
    (void)tolDefined; (void)tol;
    if (!isfinite(start) || (stopDefined && !(stop >= start))) {
        logmsg(c, fmi2Error, "%s: fmi2SetupExperiment: start time %g must be finite and stop time %g not before it",
               c->name, start, stop);
        return fmi2Error;
    }
    c->m.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c_) {
    CHECK(c_, "fmi2EnterInitializationMode", M_INSTANTIATED);
    c->m.mode = M_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c_) {
    char why[2048], one[256];
    size_t used = 0;
    Model *m;
    CHECK(c_, "fmi2ExitInitializationMode", M_INIT);
    m = &c->m;
    why[0] = 0;
    for (int k = 0; k < N_VR; k++) {
        if (kind_of((fmi2ValueReference)k) == K_PARAM && check_param(k, m->value[k], one, sizeof one)) {
            used += (size_t)snprintf(why + used, used < sizeof why ? sizeof why - used : 0, "%s%s", used ? "; " : "", one);
            if (used >= sizeof why) used = sizeof why - 1;
        }
    }
    if (used) {
        m->mode = M_ERROR;
        logmsg(c, fmi2Error, "%s: invalid parameters: %s. fmi2Reset and valid values start over", c->name, why);
        return fmi2Error;
    }
    for (int i = 0; i < 3; i++) {
        double w = m->value[vr_wind_x + i];
        m->wind_used[i] = isfinite(w) ? w : 0;
    }
    if (prepare_run(c, why, sizeof why) != PUCK_OK) {
        m->mode = M_ERROR;
        logmsg(c, fmi2Error, "%s: invalid parameters: %s. fmi2Reset and valid values start over", c->name, why);
        return fmi2Error;
    }
    launch_state(&c->run, m->value, m->y);
    m->initialised = 1;
    m->landed = m->y[2] <= 0;
    m->impact = m->landed ? m->time : NOT_YET;
    m->distance = 0;
    outputs_of(m->value, m->y, m->wind_used, NULL, m->out);
    m->mode = M_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c_) {
    CHECK(c_, "fmi2Terminate", M_STEP);
    c->m.mode = M_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c_) {
    CHECK(c_, "fmi2Reset", M_INSTANTIATED | M_INIT | M_STEP | M_TERMINATED | M_ERROR);
    reset_model(c);
    preview(c);
    return fmi2OK;
}

/* ---- FMI: values -------------------------------------------------------------------------- */
#define GET_MODES (M_INIT | M_STEP | M_TERMINATED | M_ERROR)

static int value_of(const Instance *c, fmi2ValueReference vr, double *v) {
    const Model *m = &c->m;
    if (vr >= N_VR) return 0;
    switch (kind_of(vr)) {
    case K_PARAM: case K_BOOL_PARAM: case K_INPUT: *v = m->value[vr]; return 1;
    case K_BOOL_OUTPUT: *v = m->landed; return 1;
    default:
        if (vr == vr_impact_time) *v = m->impact;
        else if (vr == vr_distance) *v = m->distance;
        else *v = m->out[vr - vr_x];
        return 1;
    }
}

static int is_boolean(fmi2ValueReference vr) {
    return vr < N_VR && (kind_of(vr) == K_BOOL_PARAM || kind_of(vr) == K_BOOL_OUTPUT);
}

fmi2Status fmi2GetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    CHECK(c_, "fmi2GetReal", GET_MODES);
    if (n && (!vr || !v)) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR || is_boolean(vr[i]) || !value_of(c, vr[i], &v[i])) {
            logmsg(c, fmi2Error, "%s: fmi2GetReal: no Real variable with value reference %u", c->name, (unsigned)vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    CHECK(c_, "fmi2GetBoolean", GET_MODES);
    if (n && (!vr || !v)) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        double x;
        if (!is_boolean(vr[i]) || !value_of(c, vr[i], &x)) {
            logmsg(c, fmi2Error, "%s: fmi2GetBoolean: no Boolean variable with value reference %u", c->name, (unsigned)vr[i]);
            return fmi2Error;
        }
        v[i] = x != 0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    CHECK(c_, "fmi2GetInteger", GET_MODES);
    (void)v;
    if (n == 0) return fmi2OK;
    logmsg(c, fmi2Error, "%s: fmi2GetInteger: no Integer variable with value reference %u (PuckFlight has none)",
           c->name, vr ? (unsigned)vr[0] : 0u);
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    CHECK(c_, "fmi2GetString", GET_MODES);
    (void)v;
    if (n == 0) return fmi2OK;
    logmsg(c, fmi2Error, "%s: fmi2GetString: no String variable with value reference %u (PuckFlight has none)",
           c->name, vr ? (unsigned)vr[0] : 0u);
    return fmi2Error;
}

/* One value: parameters before initialisation ends, inputs in initialisation and step mode. */
static fmi2Status set_one(Instance *c, fmi2ValueReference vr, double v, int boolean, const char *f) {
    Model *m = &c->m;
    Kind k;
    char why[256];
    if (vr >= N_VR || is_boolean(vr) != boolean) {
        logmsg(c, fmi2Error, "%s: %s: no %s variable with value reference %u", c->name, f,
               boolean ? "Boolean" : "Real", (unsigned)vr);
        return fmi2Error;
    }
    k = kind_of(vr);
    if (k == K_OUTPUT || k == K_BOOL_OUTPUT) {
        logmsg(c, fmi2Error, "%s: %s is an output and cannot be set", c->name, RANGES[vr].name);
        return fmi2Error;
    }
    if (k == K_INPUT) {
        if (!(m->mode & (M_INSTANTIATED | M_INIT | M_STEP))) {
            logmsg(c, fmi2Error, "%s: input %s cannot be set after fmi2Terminate", c->name, RANGES[vr].name);
            return fmi2Error;
        }
        m->value[vr] = v; /* checked when a step uses it */
        return fmi2OK;
    }
    if (!(m->mode & (M_INSTANTIATED | M_INIT))) {
        logmsg(c, fmi2Error, "%s: %s is a fixed parameter: set it before fmi2ExitInitializationMode; "
               "the value %.17g was not applied (it stays %.17g)", c->name, RANGES[vr].name, v, m->value[vr]);
        return fmi2Error;
    }
    m->value[vr] = v;
    if (k == K_PARAM && check_param((int)vr, v, why, sizeof why)) {
        logmsg(c, fmi2Warning, "%s: invalid parameter %s; fmi2ExitInitializationMode will refuse it", c->name, why);
        preview(c);
        return fmi2Warning;
    }
    preview(c);
    return fmi2OK;
}

#define SET_MODES (M_INSTANTIATED | M_INIT | M_STEP)

fmi2Status fmi2SetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    fmi2Status worst = fmi2OK;
    CHECK(c_, "fmi2SetReal", SET_MODES);
    if (n && (!vr || !v)) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        fmi2Status s = set_one(c, vr[i], v[i], 0, "fmi2SetReal");
        if (s > worst) worst = s;
    }
    return worst;
}

fmi2Status fmi2SetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    fmi2Status worst = fmi2OK;
    CHECK(c_, "fmi2SetBoolean", SET_MODES);
    if (n && (!vr || !v)) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        fmi2Status s = set_one(c, vr[i], v[i] ? 1.0 : 0.0, 1, "fmi2SetBoolean");
        if (s > worst) worst = s;
    }
    return worst;
}

fmi2Status fmi2SetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    CHECK(c_, "fmi2SetInteger", SET_MODES);
    (void)v;
    if (n == 0) return fmi2OK;
    logmsg(c, fmi2Error, "%s: fmi2SetInteger: no Integer variable with value reference %u (PuckFlight has none)",
           c->name, vr ? (unsigned)vr[0] : 0u);
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    CHECK(c_, "fmi2SetString", SET_MODES);
    (void)v;
    if (n == 0) return fmi2OK;
    logmsg(c, fmi2Error, "%s: fmi2SetString: no String variable with value reference %u (PuckFlight has none)",
           c->name, vr ? (unsigned)vr[0] : 0u);
    return fmi2Error;
}

/* Gauss-Legendre nodes and weights on [0, 1], 5 points (cosim._GL_X, _GL_W). */
static const double GL_X[5] = {0.5 - 0.5 * 0.906179845938664, 0.5 - 0.5 * 0.5384693101056831, 0.5,
                               0.5 + 0.5 * 0.5384693101056831, 0.5 + 0.5 * 0.906179845938664};
static const double GL_W[5] = {0.5 * 0.23692688505618908, 0.5 * 0.47862867049936647, 0.5 * 0.5688888888888889,
                               0.5 * 0.47862867049936647, 0.5 * 0.23692688505618908};

/* Path length of the centre of mass over recorded steps up to t_stop (cosim._path_length). */
static double path_length(const double *rec, long n, double t_stop) {
    double total = 0;
    for (long k = 0; k + 1 < n; k++) {
        const double *a = rec + k * PUCK_RECORD_SIZE, *b = a + PUCK_RECORD_SIZE;
        double ta = a[0], h = b[0] - a[0], frac, acc = 0;
        const double *v0 = a + 1 + 3, *v1 = b + 1 + 3, *f0 = a + 1 + PUCK_NSTATE + 3, *f1 = b + 1 + PUCK_NSTATE + 3;
        if (ta >= t_stop) break;
        if (h <= 0) continue;
        frac = (t_stop - ta) / h;
        if (frac > 1) frac = 1;
        for (int i = 0; i < 5; i++) {
            double x = GL_X[i] * frac, x2 = x * x, x3 = x2 * x, v[3];
            double h00 = 2 * x3 - 3 * x2 + 1, h10 = (x3 - 2 * x2 + x) * h, h01 = -2 * x3 + 3 * x2, h11 = (x3 - x2) * h;
            for (int j = 0; j < 3; j++) v[j] = h00 * v0[j] + h10 * f0[j] + h01 * v1[j] + h11 * f1[j];
            acc += GL_W[i] * sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        }
        total += acc * frac * h;
    }
    return total;
}

/* One communication step [t0, t0 + h] of state y (cosim.advance): max_step pieces, each one adaptive
   DOP853 run of the core to the piece's end or the ice. Returns 0, or -1 with a reason. */
static int advance(Instance *c, double y[PUCK_NSTATE], double t0, double h, int *landed, double *t_impact,
                   double *path, char *why, size_t nwhy) {
    double max_step = c->m.value[vr_max_step], t = t0;
    long pieces = 1;
    *landed = 0;
    *path = 0;
    if (max_step > 0) {
        double q = ceil(h / max_step - 1e-9);
        pieces = q < 1 ? 1 : q > 1e7 ? 10000000 : (long)q;
    }
    for (long i = 0; i < pieces; i++) {
        double t1 = i == pieces - 1 ? t0 + h : t0 + (double)(i + 1) * h / (double)pieces;
        puck_stop s;
        puck_result r;
        int rc;
        for (;;) {
            if (!c->record) {
                c->record = (double *)malloc((size_t)c->record_capacity * PUCK_RECORD_SIZE * sizeof(double));
                if (!c->record) { snprintf(why, nwhy, "out of memory"); return -1; }
            }
            puck_stop_default(&s);
            s.t_end = t1;
            s.record = c->record;
            s.record_capacity = c->record_capacity;
            rc = puck_fly(&c->run, y, t, &s, &r);
            if (rc != PUCK_OK || !r.records_truncated || c->record_capacity >= (1L << 22)) break;
            free(c->record); /* more integrator steps than records: again with room for them all */
            c->record = NULL;
            c->record_capacity *= 4;
        }
        if (rc != PUCK_OK) {
            snprintf(why, nwhy, "the flight integration failed: %s", puck_strerror(rc));
            return -1;
        }
        for (int k = 0; k < PUCK_NSTATE; k++)
            if (!isfinite(r.y[k])) { snprintf(why, nwhy, "the flight integration produced a non-finite state"); return -1; }
        *path += path_length(c->record, r.n_records, r.t);
        memcpy(y, r.y, sizeof r.y);
        if (r.stopped_by == PUCK_STOP_ICE) {
            *landed = 1;
            *t_impact = r.t;
            return 0;
        }
        t = t1;
    }
    return 0;
}

/* ---- FMI: stepping ------------------------------------------------------------------------ */
fmi2Status fmi2DoStep(fmi2Component c_, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Model *m;
    double wind[3], tol, y[PUCK_NSTATE], t_impact = 0, path = 0;
    int landed = 0;
    char why[256];
    CHECK(c_, "fmi2DoStep", M_STEP);
    (void)noSetPrior;
    m = &c->m;
    tol = 1e-9 * (fabs(m->time) > 1 ? fabs(m->time) : 1);
    if (!isfinite(t) || fabs(t - m->time) > tol) {
        logmsg(c, fmi2Error, "%s: fmi2DoStep: the communication point %.17g is not the FMU's time %.17g",
               c->name, t, m->time);
        return fmi2Error;
    }
    if (!isfinite(h) || h < 0) {
        logmsg(c, fmi2Error, "%s: fmi2DoStep: the step size must be finite and >= 0, got %.17g", c->name, h);
        return fmi2Error;
    }
    for (int i = 0; i < 3; i++) {
        wind[i] = m->value[vr_wind_x + i];
        if (!isfinite(wind[i])) {
            logmsg(c, fmi2Discard, "%s: step from t=%.17g discarded: input %s = %g is not finite; the state is "
                   "unchanged", c->name, t, RANGES[vr_wind_x + i].name, wind[i]);
            return fmi2Discard;
        }
    }
    if (h == 0 || m->landed) {
        m->time = t + h;
        return fmi2OK;
    }
    if (!c->run_ready || memcmp(wind, c->run.wind, sizeof wind) != 0) {
        double keep[3];
        memcpy(keep, m->wind_used, sizeof keep);
        memcpy(m->wind_used, wind, sizeof wind);
        if (prepare_run(c, why, sizeof why) != PUCK_OK) {
            memcpy(m->wind_used, keep, sizeof keep);
            logmsg(c, fmi2Discard, "%s: step from t=%.17g discarded: %s", c->name, t, why);
            return fmi2Discard;
        }
    }
    memcpy(y, m->y, sizeof y);
    if (advance(c, y, t, h, &landed, &t_impact, &path, why, sizeof why) != 0) {
        logmsg(c, fmi2Discard, "%s: step from t=%.17g discarded: %s; the state is unchanged", c->name, t, why);
        return fmi2Discard;
    }
    memcpy(m->y, y, sizeof y);
    memcpy(m->wind_used, wind, sizeof wind);
    if (landed) {
        m->landed = 1;
        m->impact = t_impact;
    }
    m->distance += path;
    {
        double prev[N_OUT];
        memcpy(prev, m->out, sizeof prev);
        outputs_of(m->value, m->y, wind, prev, m->out);
    }
    m->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c_) {
    CHECK(c_, "fmi2CancelStep", M_STEP);
    logmsg(c, fmi2Error, "%s: fmi2CancelStep: PuckFlight steps synchronously (nothing to cancel)", c->name);
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    CHECK(c_, "fmi2SetRealInputDerivatives", M_INIT | M_STEP);
    (void)vr; (void)n; (void)order; (void)value;
    logmsg(c, fmi2Error, "%s: fmi2SetRealInputDerivatives: canInterpolateInputs is false", c->name);
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    CHECK(c_, "fmi2GetRealOutputDerivatives", M_STEP | M_TERMINATED | M_ERROR);
    (void)vr; (void)n; (void)order; (void)value;
    logmsg(c, fmi2Error, "%s: fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0", c->name);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c_, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    CHECK(c_, "fmi2GetDirectionalDerivative", M_INIT | M_STEP | M_TERMINATED | M_ERROR);
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    logmsg(c, fmi2Error, "%s: fmi2GetDirectionalDerivative: providesDirectionalDerivative is false", c->name);
    return fmi2Error;
}

static fmi2Status no_status(Instance *c, const char *f) {
    logmsg(c, fmi2Error, "%s: %s: no such status (PuckFlight steps synchronously)", c->name, f);
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Status *value) {
    CHECK(c_, "fmi2GetStatus", M_STEP | M_TERMINATED | M_ERROR);
    (void)s; (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Real *value) {
    CHECK(c_, "fmi2GetRealStatus", M_STEP | M_TERMINATED | M_ERROR);
    if (s == fmi2LastSuccessfulTime && value) { *value = c->m.time; return fmi2OK; }
    return no_status(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Integer *value) {
    CHECK(c_, "fmi2GetIntegerStatus", M_STEP | M_TERMINATED | M_ERROR);
    (void)s; (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK(c_, "fmi2GetBooleanStatus", M_STEP | M_TERMINATED | M_ERROR);
    if (s == fmi2Terminated && value) { *value = fmi2False; return fmi2OK; }
    return no_status(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c_, const fmi2StatusKind s, fmi2String *value) {
    CHECK(c_, "fmi2GetStringStatus", M_STEP | M_TERMINATED | M_ERROR);
    (void)s; (void)value;
    return no_status(c, "fmi2GetStringStatus");
}

/* ---- FMI: states, tied to the GUID -------------------------------------------------------- */
#define ANY_MODE (M_INSTANTIATED | M_INIT | M_STEP | M_TERMINATED | M_ERROR)

static int foreign(Instance *c, const Model *s, const char *f) {
    if (!s || s->magic != STATE_MAGIC || s->version != STATE_VERSION) {
        logmsg(c, fmi2Error, "%s: %s: not a PuckFlight FMU state; nothing changed", c->name, f);
        return 1;
    }
    if (strncmp(s->guid, c->m.guid, GUID_MAX) != 0) {
        logmsg(c, fmi2Error, "%s: %s: the state belongs to another build of PuckFlight (GUID %.*s, this one "
               "is %s); nothing changed", c->name, f, GUID_MAX, s->guid, c->m.guid);
        return 1;
    }
    return 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component c_, fmi2FMUstate *state) {
    Model *s;
    CHECK(c_, "fmi2GetFMUstate", ANY_MODE);
    if (!state) return fmi2Error;
    s = (Model *)(*state ? *state : malloc(sizeof(Model)));
    if (!s) {
        logmsg(c, fmi2Error, "%s: fmi2GetFMUstate: out of memory", c->name);
        return fmi2Error;
    }
    if (*state && foreign(c, s, "fmi2GetFMUstate")) return fmi2Error;
    memcpy(s, &c->m, sizeof *s);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c_, fmi2FMUstate state) {
    CHECK(c_, "fmi2SetFMUstate", ANY_MODE);
    if (foreign(c, (const Model *)state, "fmi2SetFMUstate")) return fmi2Error;
    memcpy(&c->m, state, sizeof c->m);
    c->run_ready = 0;
    if (c->m.mode & (M_STEP | M_TERMINATED)) {
        char why[256];
        if (prepare_run(c, why, sizeof why) != PUCK_OK) {
            logmsg(c, fmi2Error, "%s: fmi2SetFMUstate: %s", c->name, why);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c_, fmi2FMUstate *state) {
    CHECK(c_, "fmi2FreeFMUstate", ANY_MODE);
    if (!state) return fmi2OK;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c_, fmi2FMUstate state, size_t *size) {
    CHECK(c_, "fmi2SerializedFMUstateSize", ANY_MODE);
    if (!size || foreign(c, (const Model *)state, "fmi2SerializedFMUstateSize")) return fmi2Error;
    *size = sizeof(Model);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c_, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    CHECK(c_, "fmi2SerializeFMUstate", ANY_MODE);
    if (!bytes || foreign(c, (const Model *)state, "fmi2SerializeFMUstate")) return fmi2Error;
    if (size < sizeof(Model)) {
        logmsg(c, fmi2Error, "%s: fmi2SerializeFMUstate: buffer of %lu bytes, needs %lu", c->name,
               (unsigned long)size, (unsigned long)sizeof(Model));
        return fmi2Error;
    }
    memcpy(bytes, state, sizeof(Model));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c_, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Model tmp, *s;
    CHECK(c_, "fmi2DeSerializeFMUstate", ANY_MODE);
    if (!bytes || !state) return fmi2Error;
    if (size != sizeof(Model)) {
        logmsg(c, fmi2Error, "%s: fmi2DeSerializeFMUstate: %lu bytes are not a PuckFlight state (%lu); nothing "
               "changed", c->name, (unsigned long)size, (unsigned long)sizeof(Model));
        return fmi2Error;
    }
    memcpy(&tmp, bytes, sizeof tmp);
    if (foreign(c, &tmp, "fmi2DeSerializeFMUstate")) return fmi2Error;
    s = (Model *)(*state ? *state : malloc(sizeof(Model)));
    if (!s) return fmi2Error;
    memcpy(s, &tmp, sizeof tmp);
    *state = s;
    return fmi2OK;
}
