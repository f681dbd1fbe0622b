
/* ------------------------------------------------------------------------------------------------
 * modelgen integration kernel for model '@MODEL@' (written by modelgen; the functions above are
 * CasADi-generated). Fixed-step RK4 in the excitation phase s = Omega t (step ds = 2 pi / N per
 * period), with optional location of every switching instant (a clearance law's argument crossing
 * +-w) inside a step, the step restarted there; variational equations (the sensitivities carried
 * through the four stages of every step, with the saltation matrix at crossings of a discontinuous
 * right-hand side); batch
 * evaluation of the model functions for harmonic balance. No allocation, no global state.
 *
 * Status codes (info[0]): 0 ok, 1 a crossing that could not be located, 2 too many crossings in
 * one step, 3 non-finite state. info[1] = switching function, info[2] = grid step.
 * ---------------------------------------------------------------------------------------------- */

#define NX @NX@
#define NP @NP@
#define NC @NC@
#define NCM @NCM@
#define NCS @NCS@
#define NCSM @NCSM@
#define JNZ @JNZ@
#define NCB @NCB@
#define NSW @NSW@
#define NOUT @NOUT@
#define DISCONT @DISCONT@
#define SZ_ARG @SZ_ARG@
#define SZ_RES @SZ_RES@
#define SZ_IW @SZ_IW@
#define SZ_W @SZ_W@
#define NC_ALLOC (NC > 0 ? NC : 1)
#define NCM_ALLOC (NCM > 0 ? NCM : 1)
#define NSW_ALLOC (NSW > 0 ? NSW : 1)
#define NCB_ALLOC (NCB > 0 ? NCB : 1)
#define NCS_ALLOC (NCS > 0 ? NCS : 1)
#define NCSM_ALLOC (NCSM > 0 ? NCSM : 1)
#define NS (NX + 1)  /* a row of the sensitivities: d x_i / d x0 (NX columns), then d x_i / d lam */

/* the nonzeros of the stage Jacobian, in the order the stage functions write them */
static const int mg_jrow[JNZ > 0 ? JNZ : 1] = {
    @JROW@
};
static const int mg_jcol[JNZ > 0 ? JNZ : 1] = {
    @JCOL@
};

typedef struct {
    const casadi_real *p, *dp;
    casadi_real c[NC_ALLOC], cm[NCM_ALLOC];    /* hoisted coefficients of the plain and the mode-wise step */
    casadi_real cs[NCS_ALLOC], dcs[NCS_ALLOC];  /* those of the stage function, their derivative along dp */
    casadi_real csm[NCSM_ALLOC], dcsm[NCSM_ALLOC]; /* the same for the mode-wise stage */
    int events;
    int mode[NSW_ALLOC];                      /* sign of each switching function on the current piece */
    casadi_real ind[NSW_ALLOC];               /* indicators [s_i > 0] of the current piece */
    const casadi_real *arg[SZ_ARG];
    casadi_real *res[SZ_RES];
    casadi_int iw[SZ_IW];
    casadi_real w[SZ_W];
} mg_ctx;

static void mg_init(mg_ctx *k, const casadi_real *p, const casadi_real *dp, int events) {
    k->p = p;
    k->dp = dp;
    k->events = events && NSW > 0;
    k->arg[0] = p;
    k->res[0] = k->c; k->res[1] = k->cm; k->res[2] = k->cs; k->res[3] = k->csm;
    @P@_coef(k->arg, k->res, k->iw, k->w, 0);
    if (dp) {
        k->arg[0] = p; k->arg[1] = dp;
        k->res[0] = k->dcs; k->res[1] = k->dcsm;
        @P@_coef_dir(k->arg, k->res, k->iw, k->w, 0);
    }
}

static void mg_step(mg_ctx *k, casadi_real s, const casadi_real *x, casadi_real ds, casadi_real *out) {
    k->arg[0] = &s; k->arg[1] = x; k->arg[2] = &ds; k->arg[3] = k->c; k->arg[4] = k->p;
    k->res[0] = out;
    @P@_step(k->arg, k->res, k->iw, k->w, 0);
}

/* The same steps on the current smooth piece (clearance laws fixed by k->ind). */
static void mg_step_mode(mg_ctx *k, casadi_real s, const casadi_real *x, casadi_real ds, casadi_real *out) {
    k->arg[0] = &s; k->arg[1] = x; k->arg[2] = &ds; k->arg[3] = k->cm; k->arg[4] = k->p; k->arg[5] = k->ind;
    k->res[0] = out;
    @P@_step_mode(k->arg, k->res, k->iw, k->w, 0);
}

/* The right-hand side g at one stage (phase s, state x), the nonzeros of its Jacobian J and its derivative
 * G along (dp, dcs): on the current smooth piece if mode, else with the state-dependent laws. */
static void mg_stage(mg_ctx *k, int mode, casadi_real s, const casadi_real *x, casadi_real *g, casadi_real *J,
                     casadi_real *G) {
    k->arg[0] = &s; k->arg[1] = x; k->arg[3] = k->p; k->arg[5] = k->dp;
    k->res[0] = g; k->res[1] = J; k->res[2] = G;
    if (mode) {
        k->arg[2] = k->csm; k->arg[4] = k->dcsm; k->arg[6] = k->ind;
        @P@_stage_mode_var(k->arg, k->res, k->iw, k->w, 0);
    } else {
        k->arg[2] = k->cs; k->arg[4] = k->dcs;
        @P@_stage_var(k->arg, k->res, k->iw, k->w, 0);
    }
}

/* The sensitivities S (NX rows of NS, row-major) carried through the stages of the RK4 step of size h from
 * (s, x) into Se: P = J S_stage + [0 | G] at each stage, Se = S + h (P1 + 2 P2 + 2 P3 + P4) / 6. A product
 * costs the Jacobian's nonzeros times NS (one contiguous row update each). The step's end state comes from
 * mg_step / mg_step_mode, the functions that locate the contact changes, so that the flow with and without
 * sensitivities is the same to the bit. */
static void mg_var_step(mg_ctx *k, int mode, casadi_real s, const casadi_real *x, casadi_real h,
                        const casadi_real *S, casadi_real *Se) {
    static const casadi_real at[4] = {0, 0.5, 0.5, 1}, weight[4] = {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6};
    casadi_real g[NX], J[JNZ > 0 ? JNZ : 1], G[NX], xs[NX], Ss[NX * NS], P[NX * NS];
    for (int i = 0; i < NX; ++i) xs[i] = x[i];
    for (int i = 0; i < NX * NS; ++i) { Ss[i] = S[i]; Se[i] = S[i]; }
    for (int q = 0; q < 4; ++q) {
        mg_stage(k, mode, s + at[q] * h, xs, g, J, G);
        for (int i = 0; i < NX * NS; ++i) P[i] = 0;
        for (int e = 0; e < JNZ; ++e) {
            const casadi_real v = J[e], *from = Ss + mg_jcol[e] * NS;
            casadi_real *to = P + mg_jrow[e] * NS;
            for (int j = 0; j < NS; ++j) to[j] += v * from[j];
        }
        for (int i = 0; i < NX; ++i) P[i * NS + NX] += G[i];
        const casadi_real w = weight[q] * h, a = q < 3 ? at[q + 1] * h : 0;
        for (int i = 0; i < NX; ++i) xs[i] = x[i] + a * g[i];
        for (int i = 0; i < NX * NS; ++i) { Se[i] += w * P[i]; Ss[i] = S[i] + a * P[i]; }
    }
}

static void mg_switches(mg_ctx *k, const casadi_real *x, casadi_real *sw) {
#if NSW > 0
    k->arg[0] = x; k->arg[1] = k->p;
    k->res[0] = sw;
    @P@_switch(k->arg, k->res, k->iw, k->w, 0);
#else
    (void)k; (void)x; (void)sw;
#endif
}

static void mg_outputs(mg_ctx *k, casadi_real s, const casadi_real *x, casadi_real *y) {
    casadi_real t = s / k->p[0];
    k->arg[0] = &t; k->arg[1] = x; k->arg[2] = k->p;
    k->res[0] = y;
    @P@_out(k->arg, k->res, k->iw, k->w, 0);
}

static int mg_finite(const casadi_real *x, int n) {
    for (int i = 0; i < n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

static void mg_set_modes(mg_ctx *k, const casadi_real *x) {
#if NSW > 0
    casadi_real sw[NSW];
    mg_switches(k, x, sw);
    for (int i = 0; i < NSW; ++i) {
        k->mode[i] = sw[i] >= 0 ? 1 : -1;
        k->ind[i] = k->mode[i] > 0;
    }
#else
    (void)k; (void)x;
#endif
}

#if NSW > 0
/* Illinois iteration for the fraction th in (0, 1] of a step of size h at which switching function i
 * of the RK4 solution crosses zero; returns the end of the final bracket on the new side. */
static int mg_locate(mg_ctx *k, int i, casadi_real s, const casadi_real *x, casadi_real h, casadi_real fa,
                     casadi_real fb, casadi_real *theta, casadi_real *theta_old) {
    casadi_real a = 0, b = 1, xt[NX], sw[NSW];
    int side = 0;
    for (int it = 0; it < 200; ++it) {
        casadi_real th = (fb * a - fa * b) / (fb - fa);
        if (!(th > a && th < b)) th = 0.5 * (a + b);
        mg_step_mode(k, s, x, th * h, xt);
        mg_switches(k, xt, sw);
        casadi_real ft = sw[i];
        if (!isfinite(ft)) return 1;
        if (ft == 0 || (ft > 0) == (fb > 0)) {
            b = th; fb = ft;
            if (side == -1) fa *= 0.5;
            side = -1;
        } else {
            a = th; fa = ft;
            if (side == 1) fb *= 0.5;
            side = 1;
        }
        if (b - a <= 1e-13 || fb == 0) {
            *theta = b;
            *theta_old = a;
            return 0;
        }
    }
    return 1;
}
#endif

#if DISCONT
/* Saltation at a crossing of switching function i at state xb (the piece has changed to k->ind,
 * the old piece's indicators are ind_old). */
static void mg_saltation(mg_ctx *k, int i, casadi_real s, const casadi_real *ind_old, const casadi_real *xb,
                         casadi_real *S) {
    casadi_real fm[NX], fp[NX], grad[NSW * NX], ds_dlam[NSW], t = s / k->p[0];
    k->arg[0] = &t; k->arg[1] = xb; k->arg[2] = k->p; k->arg[3] = ind_old; k->res[0] = fm;
    @P@_rhs_mode(k->arg, k->res, k->iw, k->w, 0);
    k->arg[0] = &t; k->arg[1] = xb; k->arg[2] = k->p; k->arg[3] = k->ind; k->res[0] = fp;
    @P@_rhs_mode(k->arg, k->res, k->iw, k->w, 0);
    k->arg[0] = xb; k->arg[1] = k->p; k->res[0] = grad;
    @P@_switch_jac(k->arg, k->res, k->iw, k->w, 0);
    if (k->dp) {
        k->arg[0] = xb; k->arg[1] = k->p; k->arg[2] = k->dp; k->res[0] = ds_dlam;
        @P@_switch_dir(k->arg, k->res, k->iw, k->w, 0);
    } else {
        for (int j = 0; j < NSW; ++j) ds_dlam[j] = 0;
    }
    casadi_real denom = 0;
    for (int l = 0; l < NX; ++l) denom += grad[i + l * NSW] * fm[l];
    if (fabs(denom) < 1e-300) return; /* grazing: no transversal crossing, no jump */
    /* (f+ - f-) grad^T / (grad . f-): the same in model time and in phase (both scale with 1/Omega) */
    casadi_real jump[NX];
    for (int l = 0; l < NX; ++l) jump[l] = (fp[l] - fm[l]) / denom;
    casadi_real g[NS];  /* grad^T S, and the switching instant's own dependence on lam in the last column */
    for (int j = 0; j < NS; ++j) g[j] = j == NX ? ds_dlam[i] : 0;
    for (int l = 0; l < NX; ++l)
        for (int j = 0; j < NS; ++j) g[j] += grad[i + l * NSW] * S[l * NS + j];
    for (int l = 0; l < NX; ++l)
        for (int j = 0; j < NS; ++j) S[l * NS + j] += jump[l] * g[j];
}
#endif

/* One grid step of size ds from phase s; x is updated in place. With S (not NULL) the
 * sensitivities are carried along. Crossings of the switching functions are located and the
 * step is restarted at each one. */
static int mg_grid_step(mg_ctx *k, casadi_real s, casadi_real *x, casadi_real ds, casadi_real *S, int *info) {
    casadi_real xe[NX], Se[NX * NS];
    if (!k->events) {
        mg_step(k, s, x, ds, xe);
        if (S) {
            mg_var_step(k, 0, s, x, ds, S, Se);
            for (int i = 0; i < NX * NS; ++i) S[i] = Se[i];
        }
        for (int i = 0; i < NX; ++i) x[i] = xe[i];
        return 0;
    }
#if NSW > 0
    casadi_real rem = ds, sc = s, sw0[NSW], sw1[NSW];
    for (int restart = 0; restart <= 4 * NSW + 8; ++restart) {
        mg_step_mode(k, sc, x, rem, xe);
        mg_switches(k, xe, sw1);
        int crossed = 0;
        for (int i = 0; i < NSW; ++i)
            if (sw1[i] != 0 && (sw1[i] > 0 ? 1 : -1) != k->mode[i]) crossed = 1;
        if (!crossed) {
            if (S) {
                mg_var_step(k, 1, sc, x, rem, S, Se);
                for (int i = 0; i < NX * NS; ++i) S[i] = Se[i];
            }
            for (int i = 0; i < NX; ++i) x[i] = xe[i];
            return 0;
        }
        mg_switches(k, x, sw0);
        casadi_real first = 2;
        int which = -1;
        for (int i = 0; i < NSW; ++i) {
            if (sw1[i] == 0 || (sw1[i] > 0 ? 1 : -1) == k->mode[i]) continue;
            casadi_real th, th_old;
            /* at the start, s_i lies on its mode's side (or at zero, having just crossed) */
            casadi_real fa = sw0[i] * k->mode[i] > 0 ? sw0[i] : (k->mode[i] > 0 ? 1e-300 : -1e-300);
            if (mg_locate(k, i, sc, x, rem, fa, sw1[i], &th, &th_old)) {
                info[0] = 1; info[1] = i;
                return 1;
            }
            if (th < first) { first = th; which = i; }
        }
        casadi_real h = first * rem, xb[NX];
        mg_step_mode(k, sc, x, h, xb);
        if (S) {
            mg_var_step(k, 1, sc, x, h, S, Se);
            for (int i = 0; i < NX * NS; ++i) S[i] = Se[i];
        }
        for (int i = 0; i < NX; ++i) x[i] = xb[i];
#if DISCONT
        casadi_real ind_old[NSW];
        for (int i = 0; i < NSW; ++i) ind_old[i] = k->ind[i];
#endif
        k->mode[which] = -k->mode[which];
        mg_switches(k, x, sw0);
        for (int i = 0; i < NSW; ++i)  /* others that crossed at the same instant */
            if (i != which && sw0[i] != 0 && (sw0[i] > 0 ? 1 : -1) != k->mode[i]) k->mode[i] = -k->mode[i];
        for (int i = 0; i < NSW; ++i) k->ind[i] = k->mode[i] > 0;
#if DISCONT
        if (S) mg_saltation(k, which, sc + h, ind_old, x, S);
#endif
        sc += h;
        rem -= h;
        if (rem <= 1e-15 * ds) return 0;
    }
    info[0] = 2;
    return 2;
#else
    (void)info;
    return 0;
#endif
}


/* Advance n_steps grid steps; every sample_every steps (if > 0) store the state in samples. */
CASADI_SYMBOL_EXPORT int @P@_mg_advance(const casadi_real *p, casadi_real *x, casadi_real s0, casadi_real ds,
                                        long n_steps, int events, long sample_every, casadi_real *samples,
                                        int *info) {
    mg_ctx k;
    mg_init(&k, p, 0, events);
    info[0] = info[1] = info[2] = 0;
    if (k.events) mg_set_modes(&k, x);
    long stored = 0;
    for (long j = 0; j < n_steps; ++j) {
        if (mg_grid_step(&k, s0 + j * ds, x, ds, 0, info)) { info[2] = (int)j; return info[0]; }
        if (!mg_finite(x, NX)) { info[0] = 3; info[2] = (int)j; return 3; }
        if (sample_every > 0 && (j + 1) % sample_every == 0) {
            for (int i = 0; i < NX; ++i) samples[stored * NX + i] = x[i];
            ++stored;
        }
    }
    return 0;
}

/* Record the state (and outputs, if not NULL) at the n_steps + 1 grid points. */
CASADI_SYMBOL_EXPORT int @P@_mg_record(const casadi_real *p, casadi_real *x, casadi_real s0, casadi_real ds,
                                       long n_steps, int events, casadi_real *states, casadi_real *outputs,
                                       int *info) {
    mg_ctx k;
    mg_init(&k, p, 0, events);
    info[0] = info[1] = info[2] = 0;
    if (k.events) mg_set_modes(&k, x);
    for (long j = 0; j <= n_steps; ++j) {
        if (j > 0) {
            if (mg_grid_step(&k, s0 + (j - 1) * ds, x, ds, 0, info)) { info[2] = (int)j; return info[0]; }
            if (!mg_finite(x, NX)) { info[0] = 3; info[2] = (int)j; return 3; }
        }
        for (int i = 0; i < NX; ++i) states[j * NX + i] = x[i];
        if (outputs) mg_outputs(&k, s0 + j * ds, x, outputs + j * NOUT);
    }
    return 0;
}

/* Settle, then record per-output max, min, sum and sum of squares over the grid points of the
 * recorded steps (the first recorded point included) and the state every sample_every steps. */
CASADI_SYMBOL_EXPORT int @P@_mg_stats(const casadi_real *p, casadi_real *x, casadi_real ds, long settle_steps,
                                      long record_steps, int events, long sample_every, casadi_real *stats,
                                      casadi_real *samples, int *info) {
    mg_ctx k;
    casadi_real y[NOUT > 0 ? NOUT : 1];
    mg_init(&k, p, 0, events);
    info[0] = info[1] = info[2] = 0;
    if (k.events) mg_set_modes(&k, x);
    for (long j = 0; j < settle_steps; ++j) {
        if (mg_grid_step(&k, j * ds, x, ds, 0, info)) { info[2] = (int)j; return info[0]; }
        if (!mg_finite(x, NX)) { info[0] = 3; info[2] = (int)j; return 3; }
    }
    long stored = 0;
    casadi_real s0 = settle_steps * ds;
    for (long j = 0; j <= record_steps; ++j) {
        if (j > 0) {
            if (mg_grid_step(&k, s0 + (j - 1) * ds, x, ds, 0, info)) {
                info[2] = (int)(settle_steps + j);
                return info[0];
            }
            if (!mg_finite(x, NX)) { info[0] = 3; info[2] = (int)(settle_steps + j); return 3; }
            if (sample_every > 0 && j % sample_every == 0) {
                for (int i = 0; i < NX; ++i) samples[stored * NX + i] = x[i];
                ++stored;
            }
        }
        mg_outputs(&k, s0 + j * ds, x, y);
        for (int i = 0; i < NOUT; ++i) {
            if (j == 0 || y[i] > stats[i]) stats[i] = y[i];
            if (j == 0 || y[i] < stats[NOUT + i]) stats[NOUT + i] = y[i];
            if (j == 0) { stats[2 * NOUT + i] = 0; stats[3 * NOUT + i] = 0; }
            stats[2 * NOUT + i] += y[i];
            stats[3 * NOUT + i] += y[i] * y[i];
        }
    }
    return 0;
}

/* Advance n_steps with the variational equations: Phi = dx_end/dx0 and sig = dx_end/dlam along the
 * parameter direction dp (Phi column-major). */
CASADI_SYMBOL_EXPORT int @P@_mg_segment(const casadi_real *p, const casadi_real *dp, casadi_real *x,
                                        casadi_real s0, casadi_real ds, long n_steps, int events,
                                        casadi_real *Phi, casadi_real *sig, int *info) {
    mg_ctx k;
    mg_init(&k, p, dp, events);
    info[0] = info[1] = info[2] = 0;
    casadi_real S[NX * NS];
    for (int i = 0; i < NX * NS; ++i) S[i] = 0;
    for (int i = 0; i < NX; ++i) S[i * NS + i] = 1;
    if (k.events) mg_set_modes(&k, x);
    int code = 0;
    for (long j = 0; j < n_steps && !code; ++j) {
        if (mg_grid_step(&k, s0 + j * ds, x, ds, S, info)) { info[2] = (int)j; code = info[0]; }
        else if (!mg_finite(x, NX)) { info[0] = 3; info[2] = (int)j; code = 3; }
    }
    for (int i = 0; i < NX; ++i) {
        for (int j = 0; j < NX; ++j) Phi[i + j * NX] = S[i * NS + j];
        sig[i] = S[i * NS + NX];
    }
    return code;
}

/* The coefficients of the batch cores: what depends on the parameters (and on dp; NULL: none) alone. */
static void mg_batch_coef(const casadi_real *p, const casadi_real *dp, casadi_real *cb, const casadi_real **arg,
                          casadi_real **res, casadi_int *iw, casadi_real *w) {
    casadi_real zero[NP];
    for (int i = 0; i < NP; ++i) zero[i] = 0;
    arg[0] = p; arg[1] = dp ? dp : zero; res[0] = cb;
    @P@_batch_coef(arg, res, iw, w, 0);
}

/* Batch evaluation in model time t (harmonic balance): which = 0 rhs (M x NX), 1 jac_x (M x NX x NX,
 * each column-major), 2 directional derivative along (dt_j, dx_j, dp) (M x NX), 3 outputs (M x NOUT),
 * 4 switching functions (M x NSW), 5 their Jacobians (M x NSW x NX, each column-major); on the smooth
 * piece given by the indicators ind (M x NSW): 6 jac_x (M x NX x NX), 7 rhs (M x NX). */
CASADI_SYMBOL_EXPORT int @P@_mg_batch(int which, long M, const casadi_real *t, const casadi_real *X,
                                      const casadi_real *p, const casadi_real *dt, const casadi_real *dX,
                                      const casadi_real *dp, const casadi_real *ind, casadi_real *out) {
    const casadi_real *arg[SZ_ARG];
    casadi_real *res[SZ_RES];
    casadi_int iw[SZ_IW];
    casadi_real w[SZ_W];
    long width = which == 0 || which == 2 || which == 7 ? NX : which == 1 || which == 6 ? NX * NX
               : which == 3 ? NOUT : which == 4 ? NSW : NSW * NX;
    casadi_real cb[NCB_ALLOC];
    if (which <= 2) mg_batch_coef(p, which == 2 ? dp : 0, cb, arg, res, iw, w);  /* once, not per point */
    for (long j = 0; j < M; ++j) {
        res[0] = out + j * width;
        switch (which) {
        case 0: arg[0] = t + j; arg[1] = X + j * NX; arg[2] = p; arg[3] = cb; @P@_rhs_core(arg, res, iw, w, 0);
                break;
        case 1: arg[0] = t + j; arg[1] = X + j * NX; arg[2] = p; arg[3] = cb; @P@_jac_core(arg, res, iw, w, 0);
                break;
        case 2: arg[0] = t + j; arg[1] = X + j * NX; arg[2] = dt + j; arg[3] = dX + j * NX; arg[4] = p;
                arg[5] = dp; arg[6] = cb; @P@_fwd_core(arg, res, iw, w, 0); break;
        case 3: arg[0] = t + j; arg[1] = X + j * NX; arg[2] = p; @P@_out(arg, res, iw, w, 0); break;
#if NSW > 0
        case 4: arg[0] = X + j * NX; arg[1] = p; @P@_switch(arg, res, iw, w, 0); break;
        case 5: arg[0] = X + j * NX; arg[1] = p; @P@_switch_jac(arg, res, iw, w, 0); break;
        case 6: arg[0] = t + j; arg[1] = X + j * NX; arg[2] = p; arg[3] = ind + j * NSW;
                @P@_jac_mode(arg, res, iw, w, 0); break;
        case 7: arg[0] = t + j; arg[1] = X + j * NX; arg[2] = p; arg[3] = ind + j * NSW;
                @P@_rhs_mode(arg, res, iw, w, 0); break;
#endif
        default: return 1;
        }
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------------
 * Harmonic-balance residual with the Fourier integrals split at the contact changes (the algorithm of
 * modelgen/solvers/hb.py, which is the reference and the fallback; switching functions affine in the
 * state, s = s0 + G x with G NSW x NX row-major). Unknowns X: per coordinate i the coefficients
 * [a_0, a_1, b_1, ..., a_H, b_H] of the base frequency w, X[i * m + k], m = 2H + 1.
 *   R_i = w^2 D^2 C_i - (1/pi) int e(theta) g_i(theta / w, E C, w E D C, p) dtheta
 * On a piece between crossings a Gauss-Legendre rule of 8 ceil((0.35 K L + 12) / 8) nodes (rule_x[r - 1],
 * rule_w[r - 1]: nodes and weights of the rule with 8 r nodes, NULL if not computed yet); without crossings the
 * uniform rule of n_uniform nodes. grid_basis (n_grid x m) brackets the roots. Writes into out (one buffer,
 * laid out below) R (if want_residual), the nodes and weights and the sorted crossings with their switching
 * function (up to capacity each), counts = [nodes, crossings]. Returns 0, 1 a crossing that did not converge,
 * 2 capacity exceeded, 4 a piece needing a rule beyond the table, 5 a rule not computed yet (its node count
 * in counts[0]: the caller computes it and calls again).
 * ---------------------------------------------------------------------------------------------- */

static void mg_harmonics(casadi_real theta, int H, casadi_real *E) {
    casadi_real c1 = cos(theta), s1 = sin(theta), c = 1, s = 0;
    E[0] = 1;
    for (int k = 1; k <= H; ++k) {  /* (cos, sin)(k theta) by rotation: error about k ulp */
        casadi_real ck = c * c1 - s * s1;
        s = s * c1 + c * s1;
        c = ck;
        E[2 * k - 1] = c;
        E[2 * k] = s;
    }
}

CASADI_SYMBOL_EXPORT int @P@_mg_hb_residual(int H, casadi_real w, const casadi_real *X, const casadi_real *p,
                                            const casadi_real *s0, const casadi_real *G, int n_grid,
                                            const casadi_real *grid_basis, int n_uniform, int bandwidth,
                                            int n_rules, const casadi_real *const *rule_x,
                                            const casadi_real *const *rule_w, long capacity, int want_residual,
                                            casadi_real *out) {
    enum { n = NX / 2 };
    const int m = 2 * H + 1;
    const casadi_real two_pi = 6.283185307179586, inv_pi = 0.3183098861837907;
    /* out: R (n m) | counts (2) | nodes, weights, crossings, switches (capacity each) | DC (n m), E, coeff,
     * dcoeff (m each) */
    casadi_real *R = want_residual ? out : 0, *counts = out + n * m, *nodes = counts + 2;
    casadi_real *weights = nodes + capacity, *crossings = weights + capacity, *switches = crossings + capacity;
    casadi_real *DC = switches + capacity, *E = DC + n * m, *coeff = E + m, *dcoeff = coeff + m;
    const casadi_real *arg[SZ_ARG];
    casadi_real *res[SZ_RES];
    casadi_int iw[SZ_IW];
    casadi_real wk[SZ_W];
    casadi_real x[NX], f[NX], cb[NCB_ALLOC];
    long n_cross = 0;
    mg_batch_coef(p, 0, cb, arg, res, iw, wk);
    for (int i = 0; i < n; ++i) {
        DC[i * m] = 0;
        for (int k = 1; k <= H; ++k) {
            DC[i * m + 2 * k - 1] = k * X[i * m + 2 * k];
            DC[i * m + 2 * k] = -k * X[i * m + 2 * k - 1];
        }
    }
#if NSW > 0
    for (int j = 0; j < NSW; ++j) {
        for (int k = 0; k < m; ++k) {
            casadi_real v = 0;
            for (int i = 0; i < n; ++i) v += G[j * NX + i] * X[i * m + k] + w * G[j * NX + n + i] * DC[i * m + k];
            coeff[k] = v;
        }
        coeff[0] += s0[j];
        casadi_real amplitude = 0;
        for (int k = 1; k <= H; ++k) amplitude += sqrt(coeff[2 * k - 1] * coeff[2 * k - 1] + coeff[2 * k] * coeff[2 * k]);
        if (fabs(coeff[0]) > amplitude) continue;  /* |s - a_0| <= amplitude: no root */
        dcoeff[0] = 0;
        for (int k = 1; k <= H; ++k) {
            dcoeff[2 * k - 1] = k * coeff[2 * k];
            dcoeff[2 * k] = -k * coeff[2 * k - 1];
        }
        casadi_real step = two_pi / n_grid, first = 0, previous = 0;
        for (int g = 0; g <= n_grid; ++g) {
            casadi_real value = 0;
            if (g < n_grid) {
                for (int k = 0; k < m; ++k) value += grid_basis[(long)g * m + k] * coeff[k];
            } else {
                value = first;
            }
            if (g == 0) { first = previous = value; continue; }
            if ((previous >= 0) != (value >= 0)) {  /* a root in [a, a + step] (zero counts as positive) */
                casadi_real a = (g - 1) * step, b = a + step, fa = previous;
                int positive = fa >= 0, done = 0;
                casadi_real th = a + step * fa / (fa - value);
                for (int it = 0; it < 50 && !done; ++it) {
                    mg_harmonics(th, H, E);
                    casadi_real fv = 0, df = 0;
                    for (int k = 0; k < m; ++k) { fv += E[k] * coeff[k]; df += E[k] * dcoeff[k]; }
                    if ((fv >= 0) == positive) a = th; else b = th;
                    casadi_real next = df != 0 ? th - fv / df : 0.5 * (a + b);
                    if (!(next >= a && next <= b)) next = 0.5 * (a + b);  /* Newton left the bracket */
                    done = fabs(next - th) < 1e-7;  /* quadratic: the next iterate is good to ~1e-13 */
                    th = next;
                }
                if (!done) return 1;
                if (n_cross >= capacity) return 2;
                th = fmod(th, two_pi);
                if (th < 0) th += two_pi;
                long at = n_cross++;  /* insertion sort by phase */
                while (at > 0 && crossings[at - 1] > th) {
                    crossings[at] = crossings[at - 1];
                    switches[at] = switches[at - 1];
                    --at;
                }
                crossings[at] = th;
                switches[at] = (casadi_real)j;
            }
            previous = value;
        }
    }
#else
    (void)s0; (void)G; (void)n_grid; (void)grid_basis; (void)bandwidth; (void)n_rules; (void)rule_x; (void)rule_w;
    (void)dcoeff;
#endif
    counts[1] = (casadi_real)n_cross;
    if (R) {
        for (int i = 0; i < n; ++i)
            for (int k = 0; k < m; ++k) {
                int h = (k + 1) / 2;
                R[i * m + k] = -w * w * h * h * X[i * m + k];
            }
    }
    long n_nodes = 0;
    long pieces = n_cross > 0 ? n_cross : 1;
    for (long piece = 0; piece < pieces; ++piece) {
        casadi_real mid = 0, half = 0;
        const casadi_real *xi = 0, *wi = 0;
        long q;
        if (n_cross == 0) {
            q = n_uniform;
        } else {
            casadi_real lo = crossings[piece];
            casadi_real hi = piece + 1 < n_cross ? crossings[piece + 1] : crossings[0] + two_pi;
            mid = 0.5 * (lo + hi);
            half = 0.5 * (hi - lo);
            q = 8 * (long)ceil((0.35 * bandwidth * (hi - lo) + 12) / 8);
            if (q > 8L * n_rules) return 4;
            xi = rule_x[q / 8 - 1];
            wi = rule_w[q / 8 - 1];
            if (!xi || !wi) { counts[0] = (casadi_real)q; return 5; }  /* the caller computes this rule, calls again */
        }
        for (long j = 0; j < q; ++j) {
            casadi_real theta, weight;
            if (n_cross == 0) {
                theta = two_pi * j / n_uniform;
                weight = two_pi / n_uniform;
            } else {
                theta = mid + half * xi[j];
                weight = half * wi[j];
            }
            if (n_nodes >= capacity) return 2;
            nodes[n_nodes] = theta;
            weights[n_nodes] = weight;
            ++n_nodes;
            if (!R) continue;
            mg_harmonics(theta, H, E);
            for (int i = 0; i < n; ++i) {
                casadi_real y = 0, v = 0;
                for (int k = 0; k < m; ++k) { y += E[k] * X[i * m + k]; v += E[k] * DC[i * m + k]; }
                x[i] = y;
                x[n + i] = w * v;
            }
            casadi_real t = theta / w;
            arg[0] = &t; arg[1] = x; arg[2] = p; arg[3] = cb; res[0] = f;
            @P@_rhs_core(arg, res, iw, wk, 0);
            for (int i = 0; i < n; ++i) {  /* the projection (1/pi) int e g: 1/(2 pi) for the mean */
                casadi_real g = f[n + i] * weight * inv_pi;
                R[i * m] -= 0.5 * g;
                for (int k = 1; k < m; ++k) R[i * m + k] -= g * E[k];
            }
        }
    }
    counts[0] = (casadi_real)n_nodes;
    return 0;
}
