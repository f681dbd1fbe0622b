
/* ------------------------------------------------------------------------------------------------
 * FMI 2.0 Model Exchange and Co-Simulation interface of model '@MODEL@' (written by modelgen; the
 * functions above are CasADi-generated: the static equilibrium's pieces and the scales).
 *
 * The model functions are those of the modelgen integration kernel (@K@.c): the scaled right-hand
 * side, outputs and switching functions, and its RK4 loop with the contact changes located
 * (@K@_mg_advance). The FMU's states are SI (x_i = L x_bar_i, rates L omega_h x_bar_i); model time
 * is tau = omega_h t, the excitation phase s = Omega t.
 * ---------------------------------------------------------------------------------------------- */

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <float.h>
#include "fmi2Functions.h"

#define FMU_GUID "@GUID@"
#define NX @NX@
#define ND @ND@
#define NP @NP@
#define NOUT @NOUT@
#define NSW @NSW@
#define NCOORD @NCOORD@
#define NMESH @NMESH@
#define HAS_HALF @HAS_HALF@
#define NVR @NVR@
#define FSZ_ARG @FSZ_ARG@
#define FSZ_RES @FSZ_RES@
#define FSZ_IW @FSZ_IW@
#define FSZ_W @FSZ_W@
#define TWO_PI 6.283185307179586

enum { R_STATE, R_DERIVATIVE, R_OUTPUT, R_PARAMETER, R_FREQUENCY, R_CALCULATED, R_FIXED, R_STATIC_FORCE,
       I_STEPS, B_EVENTS, I_FIXED, S_FIXED };

/* role and index of every value reference (see modelgen/fmu/variables.py) */
static const int vr_role[NVR] = {@VR_ROLE@};
static const int vr_index[NVR] = {@VR_INDEX@};
static const double p_start[NP] = {@P_START@};
static const double fixed_real[] = {@FIXED_REAL@};
static const int fixed_integer[] = {@FIXED_INTEGER@};
static const char *fixed_string[] = {@FIXED_STRING@};
static const char *vr_name[NVR] = {@VR_NAME@};

typedef int (*casadi_fn)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

/* in @K@.c */
int @K@_out(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);
#if NSW > 0
int @K@_switch(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);
#endif
int @K@_mg_advance(const casadi_real *p, casadi_real *x, casadi_real s0, casadi_real ds, long n_steps, int events,
                   long sample_every, casadi_real *samples, int *info);

typedef struct {
    fmi2CallbackFunctions cb;
    char name[256];
    fmi2Type type;
    int logging;
    double p[NP];        /* the parameter vector of the generated functions (p[0] is set per call) */
    double f_hz;         /* mesh frequency, Omega = 2 pi f_hz */
    double x[NX];        /* SI state */
    double time;
    int steps;
    int events;
    int initialized;
    double static_force;
} Instance;

/* The kernel functions need more work space than the ones above; one buffer serves both. */
#define WORK_ARG (FSZ_ARG > 16 ? FSZ_ARG : 16)
#define WORK_RES (FSZ_RES > 16 ? FSZ_RES : 16)

static void call(casadi_fn f, const casadi_real **arg, casadi_real **res) {
    casadi_int iw[FSZ_IW > 0 ? FSZ_IW : 1];
    casadi_real w[FSZ_W > 0 ? FSZ_W : 1];
    f(arg, res, iw, w, 0);
}

static void logmsg(Instance *m, fmi2Status status, const char *format, ...) {
    char text[1024];
    va_list args;
    if (!m->cb.logger) return;
    if (status == fmi2OK && !m->logging) return;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    m->cb.logger(m->cb.componentEnvironment, m->name, status,
                 status == fmi2Error ? "logStatusError" : "logStatusWarning", "%s", text);
}

/* omega_h and L at the current parameters */
static void scales(const Instance *m, double *omega_h, double *length) {
    casadi_real sc[2];
    const casadi_real *arg[WORK_ARG];
    casadi_real *res[WORK_RES];
    arg[0] = m->p; res[0] = sc;
    call(@F@_scales, arg, res);
    *omega_h = sc[0];
    *length = sc[1];
}

/* scaled parameters (p[0] = Omega / omega_h) and state */
static void scaled(const Instance *m, double *pb, double *xb, double *omega_h, double *length) {
    scales(m, omega_h, length);
    for (int i = 0; i < NP; ++i) pb[i] = m->p[i];
    pb[0] = TWO_PI * m->f_hz / *omega_h;
    for (int i = 0; i < NX; ++i) xb[i] = m->x[i] / (i < ND ? *length : *length * *omega_h);
}

static void derivatives(Instance *m, double *dx) {
    double pb[NP], xb[NX], fb[NX], omega_h, length, t;
    const casadi_real *arg[WORK_ARG];
    casadi_real *res[WORK_RES];
    scaled(m, pb, xb, &omega_h, &length);
    t = omega_h * m->time;
    arg[0] = &t; arg[1] = xb; arg[2] = pb; res[0] = fb;
    call(@F@_rhs, arg, res);
    for (int i = 0; i < NX; ++i) dx[i] = fb[i] * (i < ND ? length * omega_h : length * omega_h * omega_h);
}

static void outputs(Instance *m, double *y) {
    double pb[NP], xb[NX], omega_h, length, t;
    const casadi_real *arg[WORK_ARG];
    casadi_real *res[WORK_RES];
    scaled(m, pb, xb, &omega_h, &length);
    t = omega_h * m->time;
    arg[0] = &t; arg[1] = xb; arg[2] = pb; res[0] = y;
    call(@K@_out, arg, res);
}

static void indicators(Instance *m, double *z) {
#if NSW > 0
    double pb[NP], xb[NX], omega_h, length;
    const casadi_real *arg[WORK_ARG];
    casadi_real *res[WORK_RES];
    scaled(m, pb, xb, &omega_h, &length);
    arg[0] = xb; arg[1] = pb; res[0] = z;
    call(@K@_switch, arg, res);
#else
    (void)m; (void)z;
#endif
}

/* ------------------------------------------------------------------ static equilibrium
 * The algorithm of modelgen/equilibrium.py on the time-averaged model (scaled form, Omega = 0): the
 * in-contact linear solution, each mesh moved out of its gap by its half backlash (least squares over
 * the named coordinates), then Newton with the in-contact stiffness where the Jacobian is singular. */

/* Solve A x = b (A n x n column-major, overwritten; b overwritten by x); 1 if singular to tolerance tol. */
static int lu_solve(int n, double *A, double *b, double tol) {
    for (int k = 0; k < n; ++k) {
        int piv = k;
        for (int i = k + 1; i < n; ++i)
            if (fabs(A[i + k * n]) > fabs(A[piv + k * n])) piv = i;
        if (!(fabs(A[piv + k * n]) > tol)) return 1;
        if (piv != k) {
            for (int j = 0; j < n; ++j) { double t = A[k + j * n]; A[k + j * n] = A[piv + j * n]; A[piv + j * n] = t; }
            double t = b[k]; b[k] = b[piv]; b[piv] = t;
        }
        for (int i = k + 1; i < n; ++i) {
            double l = A[i + k * n] / A[k + k * n];
            if (l == 0) continue;
            for (int j = k + 1; j < n; ++j) A[i + j * n] -= l * A[k + j * n];
            b[i] -= l * b[k];
        }
    }
    for (int k = n - 1; k >= 0; --k) {
        double s = b[k];
        for (int j = k + 1; j < n; ++j) s -= A[k + j * n] * b[j];
        b[k] = s / A[k + k * n];
    }
    return 0;
}

static double max_abs(const double *v, int n) {
    double m = 0;
    for (int i = 0; i < n; ++i) if (fabs(v[i]) > m) m = fabs(v[i]);
    return m;
}

#if HAS_HALF
/* Least squares min |A x - b| by Householder QR (A rows x n column-major, full column rank; both overwritten). */
static int least_squares(int rows, int n, double *A, double *b, double *x) {
    double diag[ND];
    for (int k = 0; k < n; ++k) {
        double norm = 0;
        for (int i = k; i < rows; ++i) norm += A[i + k * rows] * A[i + k * rows];
        norm = sqrt(norm);
        if (norm == 0) return 1;
        double alpha = A[k + k * rows] > 0 ? -norm : norm;
        A[k + k * rows] -= alpha;
        double vv = 0;
        for (int i = k; i < rows; ++i) vv += A[i + k * rows] * A[i + k * rows];
        for (int j = k + 1; j < n; ++j) {
            double s = 0;
            for (int i = k; i < rows; ++i) s += A[i + k * rows] * A[i + j * rows];
            s *= 2 / vv;
            for (int i = k; i < rows; ++i) A[i + j * rows] -= s * A[i + k * rows];
        }
        double s = 0;
        for (int i = k; i < rows; ++i) s += A[i + k * rows] * b[i];
        s *= 2 / vv;
        for (int i = k; i < rows; ++i) b[i] -= s * A[i + k * rows];
        diag[k] = alpha;
    }
    for (int k = n - 1; k >= 0; --k) {
        double s = b[k];
        for (int j = k + 1; j < n; ++j) s -= A[k + j * rows] * x[j];
        x[k] = s / diag[k];
    }
    return 0;
}
#endif

/* y: scaled static coordinates; forces: elastic mesh forces there. Returns 0 or a message. */
static const char *static_equilibrium(const Instance *m, double *y, double *forces) {
    double p[NP], a0[ND], K[ND * ND], a[ND], J[ND * ND], A[ND * ND], step[ND];
    const casadi_real *arg[WORK_ARG];
    casadi_real *res[WORK_RES];
    double c[NCOORD > 0 ? NCOORD : 1], w[NCOORD > 0 ? NCOORD : 1], R[NCOORD > 0 ? NCOORD * ND : 1];
    double fe[NMESH > 0 ? NMESH : 1];
    for (int i = 0; i < NP; ++i) p[i] = m->p[i];
    p[0] = 0;
    arg[0] = p; res[0] = a0; res[1] = K;
    call(@F@_linear, arg, res);
    for (int i = 0; i < ND * ND; ++i) A[i] = K[i];
    for (int i = 0; i < ND; ++i) y[i] = -a0[i];
    if (lu_solve(ND, A, y, 1e-300)) return "the in-contact stiffness is singular (the train is not restrained)";
#if HAS_HALF
    {
        double zero[ND], base[NCOORD > 0 ? NCOORD : 1], goal[NCOORD > 0 ? NCOORD : 1];
        for (int i = 0; i < ND; ++i) zero[i] = 0;
        arg[0] = zero; arg[1] = p; res[0] = base; res[1] = w; res[2] = R; res[3] = fe;
        call(@F@_coordinates, arg, res);
        arg[0] = y; arg[1] = p; res[0] = c; res[1] = w; res[2] = R; res[3] = fe;
        call(@F@_coordinates, arg, res);
        for (int i = 0; i < NCOORD; ++i) {
            double sign = c[i] > 0 ? 1 : c[i] < 0 ? -1 : 0;
            goal[i] = c[i] + sign * w[i] - base[i];
        }
        if (least_squares(NCOORD, ND, R, goal, y)) return "the named coordinates do not determine the state";
    }
#endif
    int converged = 0;
    for (int it = 1; it <= 50; ++it) {
        arg[0] = y; arg[1] = p; res[0] = a; res[1] = J;
        call(@F@_mean, arg, res);
        if (!(max_abs(a, ND) < INFINITY) || a[0] != a[0]) return "non-finite residual in Newton's iteration";
        double scale = max_abs(J, ND * ND);
        for (int i = 0; i < ND * ND; ++i) A[i] = J[i];
        for (int i = 0; i < ND; ++i) step[i] = -a[i];
        if (lu_solve(ND, A, step, ND * DBL_EPSILON * scale)) {  /* singular (a mesh in its gap): in-contact stiffness */
            for (int i = 0; i < ND * ND; ++i) A[i] = K[i];
            for (int i = 0; i < ND; ++i) step[i] = -a[i];
            if (lu_solve(ND, A, step, 1e-300)) return "the in-contact stiffness is singular";
        }
        for (int i = 0; i < ND; ++i) y[i] += step[i];
        double ymax = max_abs(y, ND);
        if (max_abs(step, ND) <= 1e-12 * (ymax > 1 ? ymax : 1)) { converged = 1; break; }
    }
    if (!converged) return "Newton did not converge in 50 iterations";
    arg[0] = y; arg[1] = p; res[0] = a; res[1] = J;
    call(@F@_mean, arg, res);
    double a0max = max_abs(a0, ND);
    if (max_abs(a, ND) > 1e-8 * (a0max > 1 ? a0max : 1)) return "no equilibrium found (is the train restrained?)";
    arg[0] = y; arg[1] = p; res[0] = c; res[1] = w; res[2] = R; res[3] = forces;
    call(@F@_coordinates, arg, res);
    return 0;
}

static void start_at_rest(Instance *m) {
    double y[ND], forces[NMESH > 0 ? NMESH : 1], omega_h, length;
    const char *problem = static_equilibrium(m, y, forces);
    scales(m, &omega_h, &length);
    for (int i = 0; i < NX; ++i) m->x[i] = 0;
    m->static_force = NAN;
    if (problem) {
        logmsg(m, fmi2Warning, "static equilibrium: %s; the states start at zero", problem);
        return;
    }
    for (int i = 0; i < ND; ++i) m->x[i] = y[i] * length;
    double total = 0;
    for (int k = 0; k < NMESH; ++k) total += forces[k];
    m->static_force = NMESH > 0 ? total / NMESH : NAN;
}

/* ------------------------------------------------------------------ instance */

static void defaults(Instance *m) {
    for (int i = 0; i < NP; ++i) m->p[i] = p_start[i];
    m->f_hz = @F_START@;
    m->steps = @STEPS_START@;
    m->events = 1;
    m->time = 0;
    m->initialized = 0;
    m->static_force = NAN;
    for (int i = 0; i < NX; ++i) m->x[i] = 0;
}

static int bad_vr(Instance *m, fmi2ValueReference vr, const char *type) {
    if (vr >= NVR) {
        logmsg(m, fmi2Error, "no variable has value reference %u", (unsigned)vr);
        return 1;
    }
    int role = vr_role[vr];
    int is_real = role <= R_STATIC_FORCE, is_int = role == I_STEPS || role == I_FIXED;
    int ok = type[0] == 'R' ? is_real : type[0] == 'I' ? is_int : type[0] == 'B' ? role == B_EVENTS : role == S_FIXED;
    if (!ok) logmsg(m, fmi2Error, "%s is not a %s variable", vr_name[vr], type);
    return !ok;
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)n; (void)categories;
    ((Instance *)c)->logging = on;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean logging) {
    (void)location; (void)visible;
    if (!guid || strcmp(guid, FMU_GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "the GUID %s is not this FMU's (%s)", guid ? guid : "(null)", FMU_GUID);
        return NULL;
    }
    Instance *m = (Instance *)calloc(1, sizeof(Instance));
    if (!m) return NULL;
    if (functions) m->cb = *functions;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "@MI@");
    m->type = type;
    m->logging = logging;
    defaults(m);
    return m;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { free(c); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Instance *)c)->time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    start_at_rest(m);
    m->initialized = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    defaults((Instance *)c);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *m = (Instance *)c;
    double dx[NX], y[NOUT > 0 ? NOUT : 1];
    int have_dx = 0, have_y = 0;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "Real")) return fmi2Error;
        int i = vr_index[vr[k]];
        switch (vr_role[vr[k]]) {
        case R_STATE: value[k] = m->x[i]; break;
        case R_DERIVATIVE:
            if (!have_dx) { derivatives(m, dx); have_dx = 1; }
            value[k] = dx[i];
            break;
        case R_OUTPUT:
            if (!have_y) { outputs(m, y); have_y = 1; }
            value[k] = y[i];
            break;
        case R_PARAMETER: case R_CALCULATED: value[k] = m->p[i]; break;
        case R_FREQUENCY: value[k] = m->f_hz; break;
        case R_FIXED: value[k] = fixed_real[i]; break;
        case R_STATIC_FORCE: value[k] = m->static_force; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "Real")) return fmi2Error;
        int i = vr_index[vr[k]];
        switch (vr_role[vr[k]]) {
        case R_PARAMETER: m->p[i] = value[k]; break;
        case R_FREQUENCY:
            if (!(value[k] > 0) || !(value[k] < INFINITY)) {
                logmsg(m, fmi2Error, "f_mesh_hz must be positive, got %g", value[k]);
                return fmi2Error;
            }
            m->f_hz = value[k];
            break;
        case R_FIXED:
            if (value[k] != fixed_real[i]) {
                logmsg(m, fmi2Error, "%s is fixed at export (%g): export again with --set %s=%g", vr_name[vr[k]],
                       fixed_real[i], vr_name[vr[k]], value[k]);
                return fmi2Error;
            }
            break;
        case R_STATE:
            if (m->initialized) { m->x[i] = value[k]; break; }
            /* fall through: before initialization the states are calculated (the static equilibrium) */
        default:
            logmsg(m, fmi2Error, "%s cannot be set", vr_name[vr[k]]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "Integer")) return fmi2Error;
        value[k] = vr_role[vr[k]] == I_STEPS ? m->steps : fixed_integer[vr_index[vr[k]]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
    Instance *m = (Instance *)c;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "Integer")) return fmi2Error;
        if (vr_role[vr[k]] == I_STEPS) {
            if (value[k] < 1) {
                logmsg(m, fmi2Error, "steps_per_period must be at least 1, got %d", value[k]);
                return fmi2Error;
            }
            m->steps = value[k];
        } else if (value[k] != fixed_integer[vr_index[vr[k]]]) {
            logmsg(m, fmi2Error, "%s is structural, fixed at export (%d): export again with --set %s=%d",
                   vr_name[vr[k]], fixed_integer[vr_index[vr[k]]], vr_name[vr[k]], value[k]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[]) {
    Instance *m = (Instance *)c;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "Boolean")) return fmi2Error;
        value[k] = m->events;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
    Instance *m = (Instance *)c;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "Boolean")) return fmi2Error;
        m->events = value[k] != 0;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[]) {
    Instance *m = (Instance *)c;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "String")) return fmi2Error;
        value[k] = fixed_string[vr_index[vr[k]]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
    Instance *m = (Instance *)c;
    for (size_t k = 0; k < nvr; ++k) {
        if (bad_vr(m, vr[k], "String")) return fmi2Error;
        const char *fixed = fixed_string[vr_index[vr[k]]];
        if (!value[k] || strcmp(value[k], fixed) != 0) {
            logmsg(m, fmi2Error, "%s is structural, fixed at export (%s): export again with --set %s=%s",
                   vr_name[vr[k]], fixed, vr_name[vr[k]], value[k] ? value[k] : "");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *copy = *state ? (Instance *)*state : (Instance *)malloc(sizeof(Instance));
    if (!copy) return fmi2Error;
    memcpy(copy, c, sizeof(Instance));
    *state = copy;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    if (!state) return fmi2Error;
    memcpy(c, state, sizeof(Instance));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)state; (void)size;
    logmsg((Instance *)c, fmi2Error, "the FMU state cannot be serialized");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    (void)state; (void)bytes; (void)size;
    logmsg((Instance *)c, fmi2Error, "the FMU state cannot be serialized");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state) {
    (void)bytes; (void)size; (void)state;
    logmsg((Instance *)c, fmi2Error, "the FMU state cannot be serialized");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[], size_t nu,
                                                    const fmi2ValueReference known[], size_t nk,
                                                    const fmi2Real dknown[], fmi2Real dunknown[]) {
    (void)unknown; (void)nu; (void)known; (void)nk; (void)dknown; (void)dunknown;
    logmsg((Instance *)c, fmi2Error, "directional derivatives are not provided");
    return fmi2Error;
}

/* ------------------------------------------------------------------ Model Exchange */

FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    /* the contact changes are kinks (or jumps) of the right-hand side: no discrete state changes */
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enterEventMode,
                                                   fmi2Boolean *terminateSimulation) {
    (void)c; (void)noSetPrior;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ((Instance *)c)->time = time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (nx != NX) { logmsg(m, fmi2Error, "the FMU has %d states, got %u", NX, (unsigned)nx); return fmi2Error; }
    for (int i = 0; i < NX; ++i) m->x[i] = x[i];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Instance *m = (Instance *)c;
    if (nx != NX) { logmsg(m, fmi2Error, "the FMU has %d states, got %u", NX, (unsigned)nx); return fmi2Error; }
    derivatives(m, dx);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t ni) {
    Instance *m = (Instance *)c;
    if (ni != NSW) { logmsg(m, fmi2Error, "the FMU has %d event indicators, got %u", NSW, (unsigned)ni); return fmi2Error; }
    indicators(m, z);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (nx != NX) { logmsg(m, fmi2Error, "the FMU has %d states, got %u", NX, (unsigned)nx); return fmi2Error; }
    for (int i = 0; i < NX; ++i) x[i] = m->x[i];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominal[], size_t nx) {
    Instance *m = (Instance *)c;
    double omega_h, length;
    if (nx != NX) { logmsg(m, fmi2Error, "the FMU has %d states, got %u", NX, (unsigned)nx); return fmi2Error; }
    scales(m, &omega_h, &length);
    for (int i = 0; i < NX; ++i) nominal[i] = i < ND ? length : length * omega_h;
    return fmi2OK;
}

/* ------------------------------------------------------------------ Co-Simulation */

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    logmsg((Instance *)c, fmi2Error, "input derivatives are not used (canInterpolateInputs=false)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    logmsg((Instance *)c, fmi2Error, "output derivatives are not provided (maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

/* RK4 steps of 2 pi / steps_per_period in the phase s = Omega t from s = Omega t0, the last one shortened to end
 * at t0 + h; the inputs are held over the step. */
FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t0, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *m = (Instance *)c;
    double pb[NP], xb[NX], omega_h, length;
    int info[3] = {0, 0, 0};
    (void)noSetPrior;
    if (!(h >= 0)) { logmsg(m, fmi2Error, "the communication step must not be negative, got %g", h); return fmi2Error; }
    scaled(m, pb, xb, &omega_h, &length);
    double omega = TWO_PI * m->f_hz, ds = TWO_PI / m->steps;
    double total = omega * h, s0 = omega * t0;
    long n = (long)floor(total / ds + 1e-9);
    double rest = total - n * ds;
    int code = n > 0 ? @K@_mg_advance(pb, xb, s0, ds, n, m->events, 0, 0, info) : 0;
    if (!code && rest > 1e-9 * ds) code = @K@_mg_advance(pb, xb, s0 + n * ds, rest, 1, m->events, 0, 0, info);
    if (code) {
        const char *what = code == 1 ? "a contact change could not be located"
                         : code == 2 ? "too many contact changes within one step (use more steps_per_period)"
                         : "non-finite state (NaN or overflow)";
        logmsg(m, fmi2Error, "doStep at t = %g s: %s", t0, what);
        return fmi2Error;
    }
    for (int i = 0; i < NX; ++i) m->x[i] = xb[i] * (i < ND ? length : length * omega_h);
    m->time = t0 + h;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *m = (Instance *)c;
    if (s == fmi2LastSuccessfulTime) { *value = m->time; return fmi2OK; }
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
