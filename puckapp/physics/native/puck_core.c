/* puck_core.c: the puck's flight, one shot at a time (see puck_core.h). C99 + libm; no globals. */
#include "puck_core.h"

#include <math.h>
#include <stddef.h>

#define PUCK_PI 3.141592653589793
#define DEG (180.0 / PUCK_PI)
#define EPS_SPEED 1e-12
#define FIRST_STEP 0.005
#define MAX_STEPS_DEFAULT 200000L
#define ORIENT_RTOL_FACTOR 100.0
#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define ERROR_EXPONENT (-1.0 / 8.0)

/* DOP853 (Hairer's coefficients, exactly as scipy.integrate._ivp.dop853_coefficients holds them). */
static const double DOP_C[12] = {0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0};
static const double DOP_B[12] = {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259};
static const double DOP_E3[13] = {-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0};
static const double DOP_E5[13] = {0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0};
static const double DOP_A[12][12] = {
    {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0},
    {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0},
    {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0},
    {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0},
};

/* The shipped table, physics/data/default_coefficients.csv (tests/physics/test_native.py checks it). */
static const double DEFAULT_ALPHA[10] = {0, 10, 20, 30, 40, 50, 60, 70, 80, 90};
static const double DEFAULT_CD[10] = {0.238, 0.264, 0.323, 0.408, 0.510, 0.612, 0.705, 0.782, 0.825, 0.842};
static const double DEFAULT_CL[10] = {0.000, 0.093, 0.177, 0.251, 0.288, 0.279, 0.223, 0.149, 0.074, 0.000};
static const double DEFAULT_CM[10] = {0.000, 0.040, 0.065, 0.080, 0.085, 0.080, 0.065, 0.045, 0.022, 0.000};
#define DEFAULT_SPIN_DECAY 3.0e-6

int puck_api_version(void) { return PUCK_CORE_API_VERSION; }

long puck_struct_size(int which)
{
    return which == 0 ? (long)sizeof(puck_params) : which == 1 ? (long)sizeof(puck_stop)
         : which == 2 ? (long)sizeof(puck_result) : -1L;
}

const char *puck_strerror(int code)
{
    switch (code) {
    case PUCK_OK: return "ok";
    case PUCK_ERR_ARGUMENT: return "invalid argument (null pointer, count or time interval)";
    case PUCK_ERR_PARAMS: return "a model parameter is out of range";
    case PUCK_ERR_TABLE: return "the coefficient table is invalid";
    case PUCK_ERR_STATE: return "the state is not finite or its quaternion is zero";
    case PUCK_ERR_MAX_STEPS: return "more integrator steps than the step budget allows";
    case PUCK_ERR_STEP_TOO_SMALL: return "integration failed: required step size is less than spacing between numbers";
    default: return "unknown error";
    }
}

/* ---------------------------------------------------------------- coefficient table (PCHIP) */

static double sgn(double x) { return x > 0.0 ? 1.0 : x < 0.0 ? -1.0 : 0.0; }

/* scipy PchipInterpolator._edge_case: one-sided three-point slope, shape-preserving. */
static double pchip_edge(double h0, double h1, double m0, double m1)
{
    double d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if (sgn(d) != sgn(m0)) return 0.0;
    if (sgn(m0) != sgn(m1) && fabs(d) > 3.0 * fabs(m0)) return 3.0 * m0;
    return d;
}

/* Slopes dk of PCHIP through (x, y), n >= 3 (scipy PchipInterpolator._find_derivatives). */
static void pchip_slopes(int n, const double *x, const double *y, double *dk)
{
    int k;
    for (k = 1; k < n - 1; ++k) {
        double h0 = x[k] - x[k - 1], h1 = x[k + 1] - x[k];
        double m0 = (y[k] - y[k - 1]) / h0, m1 = (y[k + 1] - y[k]) / h1;
        if (sgn(m1) != sgn(m0) || m1 == 0.0 || m0 == 0.0) {
            dk[k] = 0.0;
        } else {
            double w1 = 2.0 * h1 + h0, w2 = h1 + 2.0 * h0;
            dk[k] = 1.0 / ((w1 / m0 + w2 / m1) / (w1 + w2));
        }
    }
    {
        double h0 = x[1] - x[0], h1 = x[2] - x[1];
        dk[0] = pchip_edge(h0, h1, (y[1] - y[0]) / h0, (y[2] - y[1]) / h1);
        h0 = x[n - 1] - x[n - 2];
        h1 = x[n - 2] - x[n - 3];
        dk[n - 1] = pchip_edge(h0, h1, (y[n - 1] - y[n - 2]) / h0, (y[n - 2] - y[n - 3]) / h1);
    }
}

static int table_invalid(int n, const double *a, const double *cd, const double *cl, const double *cm,
                         double cn)
{
    int i;
    if (n < 3 || n > PUCK_MAX_ROWS) return 1;
    for (i = 0; i < n; ++i)
        if (!isfinite(a[i]) || !isfinite(cd[i]) || !isfinite(cl[i]) || !isfinite(cm[i])) return 1;
    if (a[0] != 0.0 || a[n - 1] > 90.0 || a[n - 1] < 45.0) return 1;
    for (i = 1; i < n; ++i)
        if (!(a[i] - a[i - 1] > 0.0)) return 1;
    for (i = 0; i < n; ++i)
        if (!(cd[i] > 0.0)) return 1;
    if (cl[0] != 0.0 || cm[0] != 0.0) return 1;
    if (a[n - 1] == 90.0 && (cl[n - 1] != 0.0 || cm[n - 1] != 0.0)) return 1;
    if (!(isfinite(cn) && cn >= 0.0)) return 1;
    return 0;
}

int puck_params_set_table(puck_params *p, int n, const double *alpha_deg, const double *cd,
                          const double *cl, const double *cm, double spin_decay)
{
    /* coefficients._build: extend to 90 deg, mirror about 90 (cd even, cl/cm odd) and about 0. */
    double a[PUCK_MAX_ROWS + 3], col[3][PUCK_MAX_ROWS + 3];
    double full_y[PUCK_MAX_KNOTS], dk[PUCK_MAX_KNOTS];
    int m, full, i, c;
    if (!p || !alpha_deg || !cd || !cl || !cm) return PUCK_ERR_ARGUMENT;
    if (table_invalid(n, alpha_deg, cd, cl, cm, spin_decay)) return PUCK_ERR_TABLE;
    p->prepared = 0;
    p->n_rows = n;
    for (i = 0; i < n; ++i) {
        p->rows[0][i] = alpha_deg[i];
        p->rows[1][i] = cd[i];
        p->rows[2][i] = cl[i];
        p->rows[3][i] = cm[i];
        a[i] = alpha_deg[i];
        col[0][i] = cd[i];
        col[1][i] = cl[i];
        col[2][i] = cm[i];
    }
    m = n;
    if (a[m - 1] < 90.0) {
        a[m] = 90.0;
        col[0][m] = col[0][m - 1];
        col[1][m] = 0.0;
        col[2][m] = 0.0;
        ++m;
    }
    /* half: a, then 180 - a[m-2], 180 - a[m-3] */
    a[m] = 180.0 - a[m - 2];
    a[m + 1] = 180.0 - a[m - 3];
    for (c = 0; c < 3; ++c) {
        double s = c == 0 ? 1.0 : -1.0;
        double y2 = col[c][m - 2], y3 = col[c][m - 3];
        col[c][m] = s * y2;
        col[c][m + 1] = s * y3;
    }
    m += 2;
    full = 2 * m - 1;
    for (i = 0; i < m - 1; ++i) p->knot[i] = -a[m - 1 - i];
    for (i = 0; i < m; ++i) p->knot[m - 1 + i] = a[i];
    p->n_knots = full;
    for (c = 0; c < 3; ++c) {
        double s = c == 0 ? 1.0 : -1.0;
        for (i = 0; i < m - 1; ++i) full_y[i] = s * col[c][m - 1 - i];
        for (i = 0; i < m; ++i) full_y[m - 1 + i] = col[c][i];
        pchip_slopes(full, p->knot, full_y, dk);
        for (i = 0; i < full - 1; ++i) {
            /* scipy CubicHermiteSpline's coefficients */
            double dx = p->knot[i + 1] - p->knot[i];
            double slope = (full_y[i + 1] - full_y[i]) / dx;
            double t = (dk[i] + dk[i + 1] - 2.0 * slope) / dx;
            p->coef[i][4 * c + 0] = t / dx;
            p->coef[i][4 * c + 1] = (slope - dk[i]) / dx - t;
            p->coef[i][4 * c + 2] = dk[i];
            p->coef[i][4 * c + 3] = full_y[i];
        }
    }
    p->spin_decay = spin_decay;
    return PUCK_OK;
}

void puck_coefficients(const puck_params *p, double alpha_deg, double out[3])
{
    /* i = bisect_right(knot, alpha) - 1, clipped to the intervals (coefficients.evaluate_scalar) */
    int lo = 0, hi = p->n_knots, i;
    const double *c;
    double s;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (alpha_deg < p->knot[mid]) hi = mid; else lo = mid + 1;
    }
    i = lo - 1;
    if (i < 0) i = 0;
    if (i > p->n_knots - 2) i = p->n_knots - 2;
    s = alpha_deg - p->knot[i];
    c = p->coef[i];
    out[0] = ((c[0] * s + c[1]) * s + c[2]) * s + c[3];
    out[1] = ((c[4] * s + c[5]) * s + c[6]) * s + c[7];
    out[2] = ((c[8] * s + c[9]) * s + c[10]) * s + c[11];
}

/* ---------------------------------------------------------------- parameters */

void puck_params_default(puck_params *p)
{
    if (!p) return;
    p->mass = 0.170;
    p->radius = 0.0381;
    p->thickness = 0.0254;
    p->rho = 1.29;
    p->gravity = 9.81;
    p->aero = 1;
    p->magnus = 0;
    p->magnus_k = 0.17;
    p->cd_scale = p->cl_scale = p->cm_scale = 1.0;
    p->wind[0] = p->wind[1] = p->wind[2] = 0.0;
    puck_params_set_table(p, 10, DEFAULT_ALPHA, DEFAULT_CD, DEFAULT_CL, DEFAULT_CM, DEFAULT_SPIN_DECAY);
    puck_params_prepare(p);
}

static int nonneg(double v) { return isfinite(v) && v >= 0.0; }
static int positive(double v) { return isfinite(v) && v > 0.0; }

int puck_params_prepare(puck_params *p)
{
    if (!p) return PUCK_ERR_ARGUMENT;
    p->prepared = 0;
    if (p->n_knots < 3 || p->n_knots > PUCK_MAX_KNOTS) return PUCK_ERR_TABLE;
    if (!positive(p->mass) || !positive(p->radius) || !positive(p->thickness)) return PUCK_ERR_PARAMS;
    if (!nonneg(p->rho) || !nonneg(p->cl_scale) || !nonneg(p->cd_scale) || !nonneg(p->cm_scale) ||
        !nonneg(p->magnus_k) || !nonneg(p->gravity))
        return PUCK_ERR_PARAMS;
    if (p->rho <= 0.0 || p->rho > 5.0) return PUCK_ERR_PARAMS;
    if (!isfinite(p->wind[0]) || !isfinite(p->wind[1]) || !isfinite(p->wind[2])) return PUCK_ERR_PARAMS;
    if (!nonneg(p->spin_decay)) return PUCK_ERR_PARAMS;
    p->ix = p->mass * (3.0 * p->radius * p->radius + p->thickness * p->thickness) / 12.0;
    p->iz = 0.5 * p->mass * p->radius * p->radius;
    p->qa = 0.5 * p->rho * (PUCK_PI * p->radius * p->radius);
    p->chord = 4.0 * p->radius / PUCK_PI;
    p->inv_ix = 1.0 / p->ix;
    p->inv_iz = 1.0 / p->iz;
    p->inv_mass = 1.0 / p->mass;
    p->prepared = 1;
    return PUCK_OK;
}

/* ---------------------------------------------------------------- equations of motion */

void puck_derivative(const puck_params *p, double t, const double y[PUCK_NSTATE], double dy[PUCK_NSTATE])
{
    const double px = y[6], py = y[7], pz = y[8], pw = y[9];
    const double hx = y[10], hy = y[11], hz = y[12];
    const double vx = y[3], vy = y[4], vz = y[5];
    double inv, nx, ny, nz, hn, ws, ox, oy, oz;
    double ax = 0.0, ay = 0.0, az = -p->gravity, tx = 0.0, ty = 0.0, tz = 0.0;
    (void)t;
    inv = 1.0 / (px * px + py * py + pz * pz + pw * pw);
    nx = 2.0 * (px * pz + pw * py) * inv;
    ny = 2.0 * (py * pz - pw * px) * inv;
    nz = (pw * pw - px * px - py * py + pz * pz) * inv;
    hn = hx * nx + hy * ny + hz * nz;
    ws = hn * p->inv_iz;
    ox = (hx - hn * nx) * p->inv_ix;
    oy = (hy - hn * ny) * p->inv_ix;
    oz = (hz - hn * nz) * p->inv_ix;
    if (p->aero) {
        double ux = vx - p->wind[0], uy = vy - p->wind[1], uz = vz - p->wind[2];
        double speed = sqrt(ux * ux + uy * uy + uz * uz);
        double inv_s = 1.0 / (speed > EPS_SPEED ? speed : EPS_SPEED);
        double vhx = ux * inv_s, vhy = uy * inv_s, vhz = uz * inv_s;
        double sin_a = -(vhx * nx + vhy * ny + vhz * nz);
        double cos_a, c[3], qa, inv_c, nnx, nny, nnz, fd, fl, fx, fy, fz, m, tm, sx, sy, sz, tn;
        sin_a = sin_a < -1.0 ? -1.0 : sin_a > 1.0 ? 1.0 : sin_a;
        cos_a = sqrt(1.0 - sin_a * sin_a);
        puck_coefficients(p, asin(sin_a) * DEG, c);
        qa = p->qa * speed * speed;
        inv_c = 1.0 / (cos_a > 1e-9 ? cos_a : 1e-9);
        nnx = (nx + sin_a * vhx) * inv_c;
        nny = (ny + sin_a * vhy) * inv_c;
        nnz = (nz + sin_a * vhz) * inv_c;
        fd = -qa * c[0] * p->cd_scale;
        fl = qa * c[1] * p->cl_scale;
        fx = fd * vhx + fl * nnx;
        fy = fd * vhy + fl * nny;
        fz = fd * vhz + fl * nnz;
        if (p->magnus && p->magnus_k > 0.0) {
            double wx = ox + ws * nx, wy = oy + ws * ny, wz = oz + ws * nz;
            double km = p->qa * p->magnus_k * p->radius;
            fx = fx + km * (wy * uz - wz * uy);
            fy = fy + km * (wz * ux - wx * uz);
            fz = fz + km * (wx * uy - wy * ux);
        }
        m = p->inv_mass;
        ax = fx * m;
        ay = fy * m;
        az = fz * m - p->gravity;
        tm = qa * p->chord * c[2] * p->cm_scale;
        sx = vhy * nnz - vhz * nny;
        sy = vhz * nnx - vhx * nnz;
        sz = vhx * nny - vhy * nnx;
        tn = -p->spin_decay * ws;
        tx = tm * sx + tn * nx;
        ty = tm * sy + tn * ny;
        tz = tm * sz + tn * nz;
    }
    dy[0] = vx;
    dy[1] = vy;
    dy[2] = vz;
    dy[3] = ax;
    dy[4] = ay;
    dy[5] = az;
    dy[6] = 0.5 * (pw * ox + oy * pz - oz * py);
    dy[7] = 0.5 * (pw * oy + oz * px - ox * pz);
    dy[8] = 0.5 * (pw * oz + ox * py - oy * px);
    dy[9] = -0.5 * (ox * px + oy * py + oz * pz);
    dy[10] = tx;
    dy[11] = ty;
    dy[12] = tz;
    dy[13] = ws;
}

int puck_initial_state(const puck_params *p, const double position[3], const double velocity[3],
                       const double quat_xyzw[4], const double omega[3], double y[PUCK_NSTATE])
{
    double q[4], norm, n[3], ws;
    int i;
    if (!p || !position || !velocity || !quat_xyzw || !omega || !y) return PUCK_ERR_ARGUMENT;
    for (i = 0; i < 3; ++i)
        if (!isfinite(position[i]) || !isfinite(velocity[i]) || !isfinite(omega[i])) return PUCK_ERR_STATE;
    for (i = 0; i < 4; ++i)
        if (!isfinite(quat_xyzw[i])) return PUCK_ERR_STATE;
    norm = sqrt(quat_xyzw[0] * quat_xyzw[0] + quat_xyzw[1] * quat_xyzw[1] + quat_xyzw[2] * quat_xyzw[2] +
                quat_xyzw[3] * quat_xyzw[3]);
    if (!(norm >= 1e-9)) return PUCK_ERR_STATE;
    for (i = 0; i < 4; ++i) q[i] = quat_xyzw[i] / norm;
    /* third column of the rotation matrix of q */
    n[0] = 2.0 * (q[0] * q[2] + q[3] * q[1]);
    n[1] = 2.0 * (q[1] * q[2] - q[3] * q[0]);
    n[2] = q[3] * q[3] - q[0] * q[0] - q[1] * q[1] + q[2] * q[2];
    ws = omega[0] * n[0] + omega[1] * n[1] + omega[2] * n[2];
    for (i = 0; i < 3; ++i) {
        y[i] = position[i];
        y[3 + i] = velocity[i];
        y[10 + i] = p->ix * (omega[i] - ws * n[i]) + p->iz * ws * n[i];
    }
    for (i = 0; i < 4; ++i) y[6 + i] = q[i];
    y[13] = 0.0;
    return PUCK_OK;
}

double puck_rim_clearance(const puck_params *p, const double y[PUCK_NSTATE])
{
    double px = y[6], py = y[7], pz = y[8], pw = y[9];
    double nz = (pw * pw - px * px - py * py + pz * pz) / (px * px + py * py + pz * pz + pw * pw);
    nz = nz < -1.0 ? -1.0 : nz > 1.0 ? 1.0 : nz;
    return y[2] - 0.5 * p->thickness * fabs(nz) - p->radius * sqrt(1.0 - nz * nz);
}

/* ---------------------------------------------------------------- stops on the Hermite interpolant */

/* Cubic Hermite through (t0, a0, d0), (t1, a1, d1): c0 s^3 + c1 s^2 + c2 s + c3, s = t - t0. */
static void hermite_coef(double h, double a0, double a1, double d0, double d1, double c[4])
{
    double slope = (a1 - a0) / h;
    double t = (d0 + d1 - 2.0 * slope) / h;
    c[0] = t / h;
    c[1] = (slope - d0) / h - t;
    c[2] = d0;
    c[3] = a0;
}

static void hermite_state(double t0, double t1, const double *y0, const double *y1, const double *f0,
                          const double *f1, double t, double *out)
{
    double h = t1 - t0, s = t - t0, c[4];
    int k;
    for (k = 0; k < PUCK_NSTATE; ++k) {
        hermite_coef(h, y0[k], y1[k], f0[k], f1[k], c);
        out[k] = ((c[0] * s + c[1]) * s + c[2]) * s + c[3];
    }
}

/* Time in [t0, t1] where one component's interpolant reaches level (integrate._hermite_root). */
static double hermite_root(double t0, double t1, double a0, double a1, double d0, double d1, double level)
{
    double c[4], h = t1 - t0, lo = 0.0, hi, s, sign;
    int it;
    hermite_coef(h, a0, a1, d0, d1, c);
    c[3] -= level;
    hi = h;
    s = -c[3] / ((a1 - a0) != 0.0 ? (a1 - a0) / h : 1.0);
    s = s < 0.0 ? 0.0 : s > h ? h : s;
    sign = sgn(a1 - a0);
    for (it = 0; it < 60; ++it) {
        double g = ((c[0] * s + c[1]) * s + c[2]) * s + c[3];
        double dg = (3.0 * c[0] * s + 2.0 * c[1]) * s + c[2];
        double s_new;
        int done;
        if (sign * g < 0.0) lo = s; else hi = s;
        s_new = dg != 0.0 ? s - g / dg : s;
        if (s_new < lo || s_new > hi || !isfinite(s_new)) s_new = 0.5 * (lo + hi);
        done = fabs(s_new - s) <= 1e-12 * h;
        s = s_new;
        if (done) break;
    }
    return t0 + s;
}

/* Time in [t0, t1] where the rim clearance reaches zero: Illinois regula falsi (integrate._rim_root). */
static double rim_root(const puck_params *p, double t0, double t1, const double *y0, const double *y1,
                       const double *f0, const double *f1)
{
    double h = t1 - t0, lo = 0.0, hi = h, s = h, tmp[PUCK_NSTATE];
    double g_lo = puck_rim_clearance(p, y0), g_hi = puck_rim_clearance(p, y1);
    int side = 0, it;
    for (it = 0; it < 100; ++it) {
        double denom = g_hi - g_lo, g;
        int above;
        s = denom != 0.0 ? (lo * g_hi - hi * g_lo) / denom : 0.5 * (lo + hi);
        s = s < lo ? lo : s > hi ? hi : s;
        hermite_state(t0, t1, y0, y1, f0, f1, t0 + s, tmp);
        g = puck_rim_clearance(p, tmp);
        above = g > 0.0;
        if (above && side == 1) g_hi = 0.5 * g_hi;
        if (!above && side == -1) g_lo = 0.5 * g_lo;
        if (above) {
            lo = s;
            g_lo = g;
        } else {
            hi = s;
            g_hi = g;
        }
        side = above ? 1 : -1;
        if (hi - lo <= 1e-12 * h || fabs(g) <= 1e-12) break;
    }
    return t0 + s;
}

/* ---------------------------------------------------------------- DOP853 with scipy's step control */

typedef struct {
    double t, t_bound, h_abs;
    double y[PUCK_NSTATE], f[PUCK_NSTATE];
    double rtol[PUCK_NSTATE], atol[PUCK_NSTATE];
    double K[13][PUCK_NSTATE];
    long evaluations;
} dop853;

static void tolerances(double rtol, double *rt, double *at)
{
    double ro = ORIENT_RTOL_FACTOR * rtol < 1e-3 ? ORIENT_RTOL_FACTOR * rtol : 1e-3;
    double ap = rtol * 1e-4 < 1e-9 ? rtol * 1e-4 : 1e-9;
    int k;
    for (k = 0; k < 6; ++k) {
        rt[k] = rtol;
        at[k] = ap;
    }
    for (k = 6; k < 10; ++k) {
        rt[k] = ro;
        at[k] = ro / 10.0;
    }
    for (k = 10; k < 13; ++k) {
        rt[k] = rtol;
        at[k] = ro * 1e-4;
    }
    rt[13] = ro;
    at[13] = ro * 10.0;
}

/* One accepted step (scipy RungeKutta._step_impl + rk_step); 0 on success, else an error code. */
static int dop853_step(const puck_params *p, dop853 *s)
{
    const double t = s->t;
    const double min_step = 10.0 * fabs(nextafter(t, INFINITY) - t);
    double h_abs = s->h_abs < min_step ? min_step : s->h_abs;
    double y_new[PUCK_NSTATE], tmp[PUCK_NSTATE], t_new;
    double (*K)[PUCK_NSTATE] = s->K;
    const double *y = s->y;
    int rejected = 0, k;
    for (;;) {
        double h, e5 = 0.0, e3 = 0.0, err;
        if (h_abs < min_step) return PUCK_ERR_STEP_TOO_SMALL;
        h = h_abs;
        t_new = t + h;
        if (t_new - s->t_bound > 0.0) t_new = s->t_bound;
        h = t_new - t;
        h_abs = fabs(h);
        /* The stages with DOP853's non-zero coefficients, summed in stage order per component. */
        for (k = 0; k < PUCK_NSTATE; ++k) K[0][k] = s->f[k];
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[1][0]) * h;
        puck_derivative(p, t + DOP_C[1] * h, tmp, K[1]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[2][0] + K[1][k] * DOP_A[2][1]) * h;
        puck_derivative(p, t + DOP_C[2] * h, tmp, K[2]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[3][0] + K[2][k] * DOP_A[3][2]) * h;
        puck_derivative(p, t + DOP_C[3] * h, tmp, K[3]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[4][0] + K[2][k] * DOP_A[4][2] + K[3][k] * DOP_A[4][3]) * h;
        puck_derivative(p, t + DOP_C[4] * h, tmp, K[4]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[5][0] + K[3][k] * DOP_A[5][3] + K[4][k] * DOP_A[5][4]) * h;
        puck_derivative(p, t + DOP_C[5] * h, tmp, K[5]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[6][0] + K[3][k] * DOP_A[6][3] + K[4][k] * DOP_A[6][4] + K[5][k] * DOP_A[6][5]) * h;
        puck_derivative(p, t + DOP_C[6] * h, tmp, K[6]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[7][0] + K[3][k] * DOP_A[7][3] + K[4][k] * DOP_A[7][4] + K[5][k] * DOP_A[7][5] + K[6][k] * DOP_A[7][6]) * h;
        puck_derivative(p, t + DOP_C[7] * h, tmp, K[7]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[8][0] + K[3][k] * DOP_A[8][3] + K[4][k] * DOP_A[8][4] + K[5][k] * DOP_A[8][5] + K[6][k] * DOP_A[8][6] + K[7][k] * DOP_A[8][7]) * h;
        puck_derivative(p, t + DOP_C[8] * h, tmp, K[8]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[9][0] + K[3][k] * DOP_A[9][3] + K[4][k] * DOP_A[9][4] + K[5][k] * DOP_A[9][5] + K[6][k] * DOP_A[9][6] + K[7][k] * DOP_A[9][7] + K[8][k] * DOP_A[9][8]) * h;
        puck_derivative(p, t + DOP_C[9] * h, tmp, K[9]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[10][0] + K[3][k] * DOP_A[10][3] + K[4][k] * DOP_A[10][4] + K[5][k] * DOP_A[10][5] + K[6][k] * DOP_A[10][6] + K[7][k] * DOP_A[10][7] + K[8][k] * DOP_A[10][8] + K[9][k] * DOP_A[10][9]) * h;
        puck_derivative(p, t + DOP_C[10] * h, tmp, K[10]);
        for (k = 0; k < PUCK_NSTATE; ++k) tmp[k] = y[k] + (K[0][k] * DOP_A[11][0] + K[3][k] * DOP_A[11][3] + K[4][k] * DOP_A[11][4] + K[5][k] * DOP_A[11][5] + K[6][k] * DOP_A[11][6] + K[7][k] * DOP_A[11][7] + K[8][k] * DOP_A[11][8] + K[9][k] * DOP_A[11][9] + K[10][k] * DOP_A[11][10]) * h;
        puck_derivative(p, t + DOP_C[11] * h, tmp, K[11]);
        for (k = 0; k < PUCK_NSTATE; ++k) y_new[k] = y[k] + h * (K[0][k] * DOP_B[0] + K[5][k] * DOP_B[5] + K[6][k] * DOP_B[6] + K[7][k] * DOP_B[7] + K[8][k] * DOP_B[8] + K[9][k] * DOP_B[9] + K[10][k] * DOP_B[10] + K[11][k] * DOP_B[11]);
        puck_derivative(p, t + h, y_new, K[12]);
        s->evaluations += 12;
        for (k = 0; k < PUCK_NSTATE; ++k) {
            double ay = fabs(y[k]), an = fabs(y_new[k]);
            double sc = s->atol[k] + (ay > an ? ay : an) * s->rtol[k];
            double u5 = (K[0][k] * DOP_E5[0] + K[5][k] * DOP_E5[5] + K[6][k] * DOP_E5[6] + K[7][k] * DOP_E5[7] + K[8][k] * DOP_E5[8] + K[9][k] * DOP_E5[9] + K[10][k] * DOP_E5[10] + K[11][k] * DOP_E5[11]) / sc;
            double u3 = (K[0][k] * DOP_E3[0] + K[5][k] * DOP_E3[5] + K[6][k] * DOP_E3[6] + K[7][k] * DOP_E3[7] + K[8][k] * DOP_E3[8] + K[9][k] * DOP_E3[9] + K[10][k] * DOP_E3[10] + K[11][k] * DOP_E3[11]) / sc;
            e5 += u5 * u5;
            e3 += u3 * u3;
        }
        e5 = sqrt(e5);
        e5 *= e5;
        e3 = sqrt(e3);
        e3 *= e3;
        if (e5 == 0.0 && e3 == 0.0) err = 0.0;
        else err = fabs(h) * e5 / sqrt((e5 + 0.01 * e3) * PUCK_NSTATE);
        if (err < 1.0) {
            double factor;
            if (err == 0.0) factor = MAX_FACTOR;
            else {
                factor = SAFETY * pow(err, ERROR_EXPONENT);
                if (factor > MAX_FACTOR) factor = MAX_FACTOR;
            }
            if (rejected && factor > 1.0) factor = 1.0;
            h_abs *= factor;
            break;
        } else {
            double factor = SAFETY * pow(err, ERROR_EXPONENT);
            h_abs *= factor > MIN_FACTOR ? factor : MIN_FACTOR;
            rejected = 1;
        }
    }
    s->t = t_new;
    for (k = 0; k < PUCK_NSTATE; ++k) {
        s->y[k] = y_new[k];
        s->f[k] = K[12][k];
    }
    s->h_abs = h_abs;
    return PUCK_OK;
}

/* ---------------------------------------------------------------- flights */

void puck_stop_default(puck_stop *s)
{
    if (!s) return;
    s->use_plane = 0;
    s->plane_y = 0.0;
    s->t_end = 10.0;
    s->rtol = 1e-5;
    s->max_steps = MAX_STEPS_DEFAULT;
    s->first_step = 0.0;
    s->record = NULL;
    s->record_capacity = 0;
}

static void finish(puck_result *out, double t, const double *y, int code)
{
    int k;
    out->t = t;
    for (k = 0; k < PUCK_NSTATE; ++k) out->y[k] = y[k];
    out->stopped_by = code;
}

static void record(const puck_stop *stop, puck_result *out, double t, const double *y, const double *f)
{
    double *r;
    int k;
    if (!stop->record) return;
    if (out->n_records >= stop->record_capacity) {
        out->records_truncated = 1;
        return;
    }
    r = stop->record + PUCK_RECORD_SIZE * out->n_records;
    r[0] = t;
    for (k = 0; k < PUCK_NSTATE; ++k) {
        r[1 + k] = y[k];
        r[1 + PUCK_NSTATE + k] = f[k];
    }
    out->n_records += 1;
}

static int state_finite(const double *y)
{
    int k;
    for (k = 0; k < PUCK_NSTATE; ++k)
        if (!isfinite(y[k])) return 0;
    return 1;
}

int puck_fly(const puck_params *p, const double y0[PUCK_NSTATE], double t0, const puck_stop *stop,
             puck_result *out)
{
    dop853 s;
    double reach, first, y_prev[PUCK_NSTATE], f_prev[PUCK_NSTATE], t_prev;
    int armed, k, rc;
    if (!p || !y0 || !stop || !out || !p->prepared) return PUCK_ERR_ARGUMENT;
    out->steps = 0;
    out->evaluations = 0;
    out->n_records = 0;
    out->records_truncated = 0;
    out->last_step = 0.0;
    finish(out, NAN, y0, PUCK_STOP_TIME);
    if (!isfinite(t0) || !isfinite(stop->t_end) || !(stop->t_end > t0) || !(stop->rtol > 0.0) ||
        stop->max_steps < 1 || (stop->use_plane && !isfinite(stop->plane_y)))
        return PUCK_ERR_ARGUMENT;
    if (!state_finite(y0)) return PUCK_ERR_STATE;
    if (stop->use_plane && y0[1] >= stop->plane_y) {
        finish(out, t0, y0, PUCK_STOP_PLANE);
        return PUCK_OK;
    }
    if (y0[2] <= 0.0) {
        finish(out, t0, y0, PUCK_STOP_ICE);
        return PUCK_OK;
    }
    reach = hypot(p->radius, 0.5 * p->thickness);
    armed = puck_rim_clearance(p, y0) > 0.0;
    s.t = t0;
    s.t_bound = stop->t_end;
    first = stop->first_step > 0.0 ? stop->first_step : FIRST_STEP;
    s.h_abs = first < stop->t_end - t0 ? first : stop->t_end - t0;
    tolerances(stop->rtol, s.rtol, s.atol);
    for (k = 0; k < PUCK_NSTATE; ++k) s.y[k] = y0[k];
    puck_derivative(p, t0, s.y, s.f);
    s.evaluations = 1;
    t_prev = t0;
    for (k = 0; k < PUCK_NSTATE; ++k) {
        y_prev[k] = s.y[k];
        f_prev[k] = s.f[k];
    }
    record(stop, out, t_prev, y_prev, f_prev);
    while (!(s.t - s.t_bound >= 0.0)) {
        double ev_t = INFINITY, yn, zn;
        int ev_code = 0, near_ice;
        rc = dop853_step(p, &s);
        out->evaluations = s.evaluations;
        out->last_step = s.h_abs;
        if (rc) {
            finish(out, s.t, s.y, PUCK_STOP_TIME);
            return rc;
        }
        out->steps += 1;
        if (out->steps >= stop->max_steps) {
            finish(out, s.t, s.y, PUCK_STOP_TIME);
            return PUCK_ERR_MAX_STEPS;
        }
        record(stop, out, s.t, s.y, s.f);
        yn = s.y[1];
        zn = s.y[2];
        near_ice = zn <= reach;
        if (!near_ice) armed = 1;
        if (near_ice || (stop->use_plane && yn >= stop->plane_y)) {
            if (stop->use_plane && y_prev[1] < stop->plane_y && yn >= stop->plane_y) {
                double tc = hermite_root(t_prev, s.t, y_prev[1], yn, f_prev[1], s.f[1], stop->plane_y);
                if (tc < ev_t) {
                    ev_t = tc;
                    ev_code = PUCK_STOP_PLANE;
                }
            }
            if (near_ice) {
                double g_new;
                if (y_prev[2] > 0.0 && zn <= 0.0) {
                    double tc = hermite_root(t_prev, s.t, y_prev[2], zn, f_prev[2], s.f[2], 0.0);
                    if (tc < ev_t) {
                        ev_t = tc;
                        ev_code = PUCK_STOP_ICE;
                    }
                }
                g_new = puck_rim_clearance(p, s.y);
                if (armed && g_new <= 0.0) {
                    double tc = rim_root(p, t_prev, s.t, y_prev, s.y, f_prev, s.f);
                    if (tc < ev_t) {
                        ev_t = tc;
                        ev_code = PUCK_STOP_ICE;
                    }
                }
                if (g_new > 0.0) armed = 1;
            }
            if (isfinite(ev_t)) {
                double ys[PUCK_NSTATE];
                hermite_state(t_prev, s.t, y_prev, s.y, f_prev, s.f, ev_t, ys);
                finish(out, ev_t, ys, ev_code);
                return PUCK_OK;
            }
        }
        t_prev = s.t;
        for (k = 0; k < PUCK_NSTATE; ++k) {
            y_prev[k] = s.y[k];
            f_prev[k] = s.f[k];
        }
    }
    finish(out, s.t, s.y, PUCK_STOP_TIME);
    return PUCK_OK;
}

int puck_advance(const puck_params *p, const double y[PUCK_NSTATE], double t0, double t1, int use_plane,
                 double plane_y, double rtol, puck_result *out)
{
    puck_stop s;
    puck_stop_default(&s);
    s.use_plane = use_plane;
    s.plane_y = plane_y;
    s.t_end = t1;
    s.rtol = rtol;
    return puck_fly(p, y, t0, &s, out);
}
