/* Hand-written RK4 of the seed model (double-mesh-helical, case I), the limit proxy for the generated kernel.
 *
 * Written from the equations that `modelgen derive double-mesh-helical` prints (physical coordinates, Table 1
 * defaults), not from generated code: the state is modelgen's independent set u1, u2, z1, z2, u3 and their
 * rates (SI units); u4 follows from the stated dependency. Fixed RK4 steps, N per mesh period.
 *
 * usage: handwritten_rk4 n_frequencies periods steps_per_period
 * prints: seconds per RK4 step, then the final state (to compare with the generated kernel).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef struct {
    double r1, r2, Ja1, Ja2, Jb1, Jb2, m1, m2, km, ku, kz, w, T1, TL, kappa, cb, sb;
    double c1, c2, c3, c4, cz1, cz2, Omega;
} params;

static double dead_zone(double u, double w) { return u > w ? u - w : (u < -w ? u + w : 0.0); }

static void rhs(const params *P, double t, const double *x, double *dx) {
    const double u1 = x[0], u2 = x[1], z1 = x[2], z2 = x[3], u3 = x[4];
    const double v1 = x[5], v2 = x[6], w1 = x[7], w2 = x[8], v3 = x[9];
    /* dependency: u1 - u2 = cos(beta) (u3 + u4) + 2 sin(beta) (z1 - z2) */
    const double u4 = (u1 - u2 - 2 * P->sb * (z1 - z2)) / P->cb - u3;
    const double v4 = (v1 - v2 - 2 * P->sb * (w1 - w2)) / P->cb - v3;
    const double k1 = P->km * (1 + P->kappa * sin(P->Omega * t));
    const double k2 = P->km * (1 + P->kappa * sin(P->Omega * t));
    const double F1 = k1 * dead_zone(u1, P->w) + P->c1 * v1;   /* mesh forces along the line of action */
    const double F2 = k2 * dead_zone(u2, P->w) + P->c2 * v2;
    const double S3 = P->ku * u3 + P->c3 * v3;                  /* shaft forces on the twists */
    const double S4 = P->ku * u4 + P->c4 * v4;
    const double aa1 = (P->T1 - P->r1 * P->cb * F1 - P->r1 * S3) / P->Ja1;   /* J theta'' = ... */
    const double aa2 = (-P->r1 * P->cb * F2 + P->r1 * S3) / P->Ja2;
    const double ab1 = (P->TL - P->r2 * P->cb * F1 - P->r2 * S4) / P->Jb1;
    const double ab2 = (-P->r2 * P->cb * F2 + P->r2 * S4) / P->Jb2;
    const double az1 = (-P->cz1 * w1 - P->kz * z1 - P->sb * F1 + P->sb * F2) / P->m1;
    const double az2 = (-P->cz2 * w2 - P->kz * z2 + P->sb * F1 - P->sb * F2) / P->m2;
    dx[0] = v1; dx[1] = v2; dx[2] = w1; dx[3] = w2; dx[4] = v3;
    dx[5] = P->cb * (P->r1 * aa1 + P->r2 * ab1) + P->sb * (az1 - az2);
    dx[6] = P->cb * (P->r1 * aa2 + P->r2 * ab2) - P->sb * (az1 - az2);
    dx[7] = az1;
    dx[8] = az2;
    dx[9] = P->r1 * (aa1 - aa2);
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: handwritten_rk4 n_frequencies periods steps_per_period\n");
        return 2;
    }
    const int nf = atoi(argv[1]), periods = atoi(argv[2]), N = atoi(argv[3]);
    params P = {.r1 = 0.1, .r2 = 0.1, .Ja1 = 0.09, .Ja2 = 0.09, .Jb1 = 0.09, .Jb2 = 0.09, .m1 = 36, .m2 = 36,
                .km = 5e8, .ku = 1e9, .kz = 1e9, .w = 8e-5, .T1 = 100, .kappa = 0.2};
    const double zeta = 0.05, beta = 15 * M_PI / 180;
    P.TL = P.T1 * P.r2 / P.r1;
    P.cb = cos(beta);
    P.sb = sin(beta);
    /* c = 2 zeta sqrt(k m_eff), the effective masses as derive prints them */
    P.c1 = 2 * zeta * sqrt(P.km * P.Ja1 * P.Jb1 / (P.Ja1 * P.r2 * P.r2 + P.Jb1 * P.r1 * P.r1));
    P.c2 = 2 * zeta * sqrt(P.km * P.Ja2 * P.Jb2 / (P.Ja2 * P.r2 * P.r2 + P.Jb2 * P.r1 * P.r1));
    P.c3 = 2 * zeta * sqrt(P.ku * P.Ja1 * P.Ja2 / ((P.Ja1 + P.Ja2) * P.r1 * P.r1));
    P.c4 = 2 * zeta * sqrt(P.ku * P.Jb1 * P.Jb2 / ((P.Jb1 + P.Jb2) * P.r2 * P.r2));
    P.cz1 = 2 * zeta * sqrt(P.kz * P.m1);
    P.cz2 = 2 * zeta * sqrt(P.kz * P.m2);
    const double omega_h = sqrt(P.km * P.r1 * P.r1 / (2 * P.Ja1));
    double x[10] = {1.01 * P.w, 1.01 * P.w, 0, 0, 0, 0, 0, 0, 0, 0}, k1[10], k2[10], k3[10], k4[10], y[10];
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (int j = 0; j < nf; ++j) {
        P.Omega = omega_h * (0.3 + 3.6 * j / nf);   /* the same frequencies as the generated-kernel timing */
        const double h = 2 * M_PI / (P.Omega * N);
        for (int k = 0; k < periods; ++k) {
            double t = 0;
            for (int s = 0; s < N; ++s) {
                rhs(&P, t, x, k1);
                for (int i = 0; i < 10; ++i) y[i] = x[i] + 0.5 * h * k1[i];
                rhs(&P, t + 0.5 * h, y, k2);
                for (int i = 0; i < 10; ++i) y[i] = x[i] + 0.5 * h * k2[i];
                rhs(&P, t + 0.5 * h, y, k3);
                for (int i = 0; i < 10; ++i) y[i] = x[i] + h * k3[i];
                rhs(&P, t + h, y, k4);
                for (int i = 0; i < 10; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
                t += h;
            }
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    const double seconds = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
    printf("%.6e", seconds / ((double)nf * periods * N));
    for (int i = 0; i < 10; ++i) printf(" %.15e", x[i]);
    printf("\n");
    return 0;
}
