/* Stand-alone use of the C that modelgen generated for model '@MODEL@'.
 *
 * Integrates the dimensionless equations with fixed-step RK4 for a few mesh
 * periods at one mesh frequency, starting from rest, and prints the state at
 * the end of every period. No Python is needed: `make && ./simulate 1000 20`.
 *
 * usage: simulate [mesh_frequency_hz [periods [steps_per_period]]]
 */
#include <stdio.h>
#include <stdlib.h>
#include <math.h>

#include "@PREFIX@.h"
#include "model_info.h"

static casadi_real work_w[4096];
static casadi_int work_iw[256];

/* Evaluate the scaled right-hand side xdot = f(t, x, p). */
static void rhs(double t, const double *x, const double *p, double *xdot) {
    const casadi_real *arg[3] = {&t, x, p};
    casadi_real *res[1] = {xdot};
    if (@PREFIX@_rhs(arg, res, work_iw, work_w, 0) != 0) {
        fprintf(stderr, "rhs evaluation failed\n");
        exit(1);
    }
}

/* omega_h and the length scale L for the parameters p. */
static void scales(const double *p, double *out) {
    const casadi_real *arg[1] = {p};
    casadi_real *res[1] = {out};
    @PREFIX@_scales(arg, res, work_iw, work_w, 0);
}

static void outputs(double t, const double *x, const double *p, double *out) {
    const casadi_real *arg[3] = {&t, x, p};
    casadi_real *res[1] = {out};
    @PREFIX@_outputs(arg, res, work_iw, work_w, 0);
}

int main(int argc, char **argv) {
    double f_mesh = argc > 1 ? atof(argv[1]) : 1000.0;
    int periods = argc > 2 ? atoi(argv[2]) : 20;
    int steps = argc > 3 ? atoi(argv[3]) : 200;
    if (f_mesh <= 0 || periods <= 0 || steps < 20) {
        fprintf(stderr, "usage: simulate [mesh_frequency_hz > 0 [periods > 0 [steps_per_period >= 20]]]\n");
        return 2;
    }
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    int (*work[3])(casadi_int *, casadi_int *, casadi_int *, casadi_int *) = {
        @PREFIX@_rhs_work, @PREFIX@_outputs_work, @PREFIX@_scales_work};
    for (int i = 0; i < 3; ++i) {
        work[i](&sz_arg, &sz_res, &sz_iw, &sz_w);
        if (sz_w > 4096 || sz_iw > 256) {
            fprintf(stderr, "work arrays too small\n");
            return 1;
        }
    }

    double p[MODEL_N_PARAMS], sc[2];
    for (int i = 0; i < MODEL_N_PARAMS; ++i) p[i] = model_parameter_defaults[i];
    scales(p, sc);
    p[0] = 2.0 * M_PI * f_mesh / sc[0]; /* Omega / omega_h */
    double period = 2.0 * M_PI / p[0], h = period / steps, t = 0.0;

    double x[MODEL_N_STATES] = {0}, k1[MODEL_N_STATES], k2[MODEL_N_STATES], k3[MODEL_N_STATES],
           k4[MODEL_N_STATES], tmp[MODEL_N_STATES], out[MODEL_N_OUTPUTS];
    printf("# model %s, mesh frequency %g Hz, omega_h = %g rad/s, L = %g m\n", "@MODEL@", f_mesh, sc[0], sc[1]);
    printf("# period");
    for (int i = 0; i < MODEL_N_STATES; ++i) printf(" %s", model_state_names[i]);
    printf("  (dimensionless)  max %s/L over the period\n", "@WATCH_NAME@");
    for (int n = 1; n <= periods; ++n) {
        double watch_max = -INFINITY;
        for (int s = 0; s < steps; ++s) {
            rhs(t, x, p, k1);
            for (int i = 0; i < MODEL_N_STATES; ++i) tmp[i] = x[i] + 0.5 * h * k1[i];
            rhs(t + 0.5 * h, tmp, p, k2);
            for (int i = 0; i < MODEL_N_STATES; ++i) tmp[i] = x[i] + 0.5 * h * k2[i];
            rhs(t + 0.5 * h, tmp, p, k3);
            for (int i = 0; i < MODEL_N_STATES; ++i) tmp[i] = x[i] + h * k3[i];
            rhs(t + h, tmp, p, k4);
            for (int i = 0; i < MODEL_N_STATES; ++i) x[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
            t += h;
            outputs(t, x, p, out);
            if (out[@WATCH_INDEX@] / sc[1] > watch_max) watch_max = out[@WATCH_INDEX@] / sc[1];
        }
        printf("%d", n);
        for (int i = 0; i < MODEL_N_STATES; ++i) printf(" %.9g", x[i]);
        printf("  %.9g\n", watch_max);
    }
    return 0;
}
