/* puck_core: the puck's 6-DOF flight in portable C99 (libm only).
 *
 * The same equations as puckapp/physics/dynamics.py (state layout, gyroscopic term, Magnus, wind),
 * the same symmetric PCHIP coefficient tables as puckapp/physics/coefficients.py, and the same
 * integrator as puckapp/physics/integrate.py: DOP853 with scipy's step control and tolerances, and the
 * exact target-plane and ice stops on the cubic Hermite interpolant of each step. The numpy code is the
 * reference the tests compare against (tests/physics/test_native.py).
 *
 * No globals, no mutable static state, no malloc: every function works only on what it is given, so
 * any number of instances may run in one process and on any threads.
 *
 * State (14 doubles), see dynamics.py:
 *   0-2 r (m, global)   3-5 v (m/s)   6-9 p frame quaternion (x, y, z, w; its third axis is the face
 *   normal)   10-12 H angular momentum about the centre (kg m^2/s, global)   13 psi spin phase (rad).
 */
#ifndef PUCK_CORE_H
#define PUCK_CORE_H

#ifdef __cplusplus
extern "C" {
#endif

#define PUCK_CORE_API_VERSION 1
#define PUCK_NSTATE 14
/* Rows of a user coefficient table (alpha_deg from 0 up to 45..90). */
#define PUCK_MAX_ROWS 256
/* Knots of the mirrored table (-90..90 deg and two beyond each end). */
#define PUCK_MAX_KNOTS (2 * (PUCK_MAX_ROWS + 3) - 1)
/* Doubles per recorded step: t, y[14], f[14] (f = dy/dt at t). */
#define PUCK_RECORD_SIZE 29

/* Stop reasons (same codes as integrate.STOP_CODES). */
#define PUCK_STOP_PLANE 0
#define PUCK_STOP_ICE 1
#define PUCK_STOP_TIME 2

/* Return codes. */
#define PUCK_OK 0
#define PUCK_ERR_ARGUMENT 1       /* a NULL pointer, a bad count, t1 <= t0, ... */
#define PUCK_ERR_PARAMS 2         /* a model parameter out of range (puck_params_prepare) */
#define PUCK_ERR_TABLE 3          /* a coefficient table that coefficients.py would refuse */
#define PUCK_ERR_STATE 4          /* a non-finite state or a zero quaternion */
#define PUCK_ERR_MAX_STEPS 5      /* more than stop->max_steps integrator steps */
#define PUCK_ERR_STEP_TOO_SMALL 6 /* the step size fell below 10 ulp of t (scipy's "failed") */

/* Everything the model takes besides the state. Fill with puck_params_default, change fields,
 * optionally puck_params_set_table, then puck_params_prepare (validates, fills the derived part). */
typedef struct {
    /* puck */
    double mass;      /* kg (0.170) */
    double radius;    /* m (0.0381) */
    double thickness; /* m (0.0254) */
    /* air and switches */
    double rho;       /* kg/m^3, (0, 5] (1.29) */
    double gravity;   /* m/s^2 (9.81) */
    int aero;         /* 0: ballistic (no force but gravity, no torque) (1) */
    int magnus;       /* 1: Magnus force on (0); active only when magnus_k > 0 */
    double magnus_k;  /* C_Y = k r|w|/V (0.17) */
    double cd_scale, cl_scale, cm_scale; /* >= 0 (1, 1, 1) */
    double wind[3];   /* m/s, global (0, 0, 0) */
    double spin_decay; /* C_N, N m s (3e-6) */
    /* coefficient table: set by puck_params_default / puck_params_set_table, do not edit */
    int n_rows;
    double rows[4][PUCK_MAX_ROWS]; /* alpha_deg, cd, cl, cm as given */
    int n_knots;
    double knot[PUCK_MAX_KNOTS];
    double coef[PUCK_MAX_KNOTS][12]; /* per interval: cd, cl, cm cubic powers 3..0 in (alpha - knot) */
    /* derived: set by puck_params_prepare */
    double ix, iz, qa, chord;
    double inv_ix, inv_iz, inv_mass;
    int prepared;
} puck_params;

/* When to stop, and the deterministic computation budget (no wall clock anywhere). */
typedef struct {
    int use_plane;     /* 1: stop when the centre of mass crosses y = plane_y */
    double plane_y;    /* m */
    double t_end;      /* s: stop "time" here (integrate.Stop.t_bound: time, or max_time 10 s) */
    double rtol;       /* relative tolerance of position/velocity/H (1e-5; see integrate._tolerances) */
    long max_steps;    /* integrator steps allowed (200000) */
    double first_step; /* s; <= 0 means 0.005 (integrate.FIRST_STEP); clipped to t_end - t0 */
    double *record;    /* optional: PUCK_RECORD_SIZE doubles per accepted step (start included) */
    long record_capacity; /* records that fit in `record` */
} puck_stop;

/* How a flight (or an advance) ended. */
typedef struct {
    double t;                 /* s */
    double y[PUCK_NSTATE];    /* state at t */
    int stopped_by;           /* PUCK_STOP_PLANE / ICE / TIME */
    long steps;               /* accepted integrator steps */
    long evaluations;         /* derivative evaluations */
    long n_records;           /* records written (<= record_capacity) */
    int records_truncated;    /* 1 if more steps were taken than record_capacity - 1 */
    double last_step;         /* the step size the integrator would take next (restart hint) */
} puck_result;

/* Version of this API (PUCK_CORE_API_VERSION), for a binding to check the library it loaded. */
int puck_api_version(void);

/* sizeof(puck_params), sizeof(puck_stop), sizeof(puck_result) for which = 0, 1, 2 (a binding checks its
 * mirror of the structs against them); -1 for another which. */
long puck_struct_size(int which);

/* A short English sentence for a return code (static string, never NULL). */
const char *puck_strerror(int code);

/* Defaults of ModelParams() with the shipped table (physics/data/default_coefficients.csv);
 * leaves p prepared. */
void puck_params_default(puck_params *p);

/* Set the coefficient table from n rows (as load_table_csv reads them) and the spin decay C_N;
 * validates as coefficients.py does and builds the mirrored PCHIP. Marks p unprepared. */
int puck_params_set_table(puck_params *p, int n, const double *alpha_deg, const double *cd,
                          const double *cl, const double *cm, double spin_decay);

/* Validate the fields (as ModelParams/Puck do) and compute the derived ones. Call after any change. */
int puck_params_prepare(puck_params *p);

/* C_D, C_L, C_M at alpha_deg in [-90, 90] (out[3]). */
void puck_coefficients(const puck_params *p, double alpha_deg, double out[3]);

/* dy/dt at (t, y): dynamics.Derivative. p must be prepared. */
void puck_derivative(const puck_params *p, double t, const double y[PUCK_NSTATE], double dydt[PUCK_NSTATE]);

/* The 14-state from a launch: position, velocity (m/s), body->global quaternion (x, y, z, w; any
 * non-zero norm), angular velocity (rad/s, global): integrate.initial_state (no range checks). */
int puck_initial_state(const puck_params *p, const double position[3], const double velocity[3],
                       const double quat_xyzw[4], const double omega[3], double y[PUCK_NSTATE]);

/* Rim clearance: z - (h/2)|n_z| - r sqrt(1 - n_z^2); <= 0 means the rim touches the ice. */
double puck_rim_clearance(const puck_params *p, const double y[PUCK_NSTATE]);

/* A stop with the defaults of integrate.Stop(): no plane, t_end 10 s, rtol 1e-5, 200000 steps. */
void puck_stop_default(puck_stop *s);

/* Fly one state from t0 until it stops (integrate._fly_chunk for one shot): the target plane, the
 * ice (centre at z = 0, or the rim once it has cleared the ice), or stop->t_end. */
int puck_fly(const puck_params *p, const double y0[PUCK_NSTATE], double t0, const puck_stop *stop,
             puck_result *out);

/* Advance one state from t0 to t1, stopping early at the ice, or at the plane if use_plane
 * (integrate.advance_state; the integrator restarts at t0 with the first step). The co-simulation step. */
int puck_advance(const puck_params *p, const double y[PUCK_NSTATE], double t0, double t1, int use_plane,
                 double plane_y, double rtol, puck_result *out);

/* Batch (puck_batch.c; needs pthreads where n_threads != 1): fly n states (y0: n rows of 14, row-major)
 * from t = 0, each on its own, on n_threads threads (<= 0: all processors). The results do not depend
 * on n_threads. Outputs: t_out[n], y_out[n * 14], stopped_by[n], status[n] (PUCK_OK or the code of
 * that shot). Returns PUCK_OK if every shot flew, else the first failing shot's code. stop->record is
 * ignored. */
int puck_fly_batch(const puck_params *p, long n, const double *y0, const puck_stop *stop, int n_threads,
                   double *t_out, double *y_out, int *stopped_by, int *status);

#ifdef __cplusplus
}
#endif

#endif /* PUCK_CORE_H */
