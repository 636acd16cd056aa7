/* DOP853 (dop853_tableau.h) on the chain driven by a trigonometric cart-acceleration series,
 * in the precision REAL (see chain_core.inc for the macros).
 *
 * The step-size control is the one of scipy.integrate.solve_ivp's DOP853 (safety 0.9, factors
 * within [0.2, 10], no increase right after a rejection, the combined 5th/3rd-order error norm,
 * the same first-step heuristic), so that a design solved through this file and one solved
 * through scipy take the same steps up to round-off.  Output at requested times comes from the
 * method's dense output of order 7 and does not change the steps.
 *
 * The input is u(t) = sum_j amp_j trig(omega_j t) (trig = sin or cos); its derivative with respect
 * to the series parameters is sum_j trig(omega_j t) G_jq.  The modes (state layout):
 *   TP_LINKS        y = [th (n), w (n)]
 *   TP_FULL         y = [x_c, th (n), v_c, w (n)]
 *   TP_VARIATIONAL  y = [th, w (N = 2n), W (N x (N + k), row-major)], W' = F_y W + [0 | F_p]
 */

typedef struct {
    SFX(chain) ch;
    const tp_series *s;
    int mode;
} SFX(problem);

static int SFX(rhs)(const SFX(problem) *pb, REAL t, const REAL *y, REAL *dy)
{
    const SFX(chain) *ch = &pb->ch;
    const tp_series *s = pb->s;
    int n = ch->n, N = 2 * n, j, i, q;
    REAL trig[TP_MAXK], u = R(0.0);
    for (j = 0; j < s->K; ++j) {
        REAL arg = (REAL)s->omega[j] * t;
        trig[j] = s->sine ? SIN(arg) : COS(arg);
        u += (REAL)s->amp[j] * trig[j];
    }
    if (pb->mode == TP_FULL) {
        dy[0] = y[n + 1];
        for (i = 0; i < n; ++i) dy[1 + i] = y[n + 2 + i];
        dy[n + 1] = u;
        return SFX(link_acc)(ch, y + 1, y + n + 2, u, dy + n + 2);
    }
    for (i = 0; i < n; ++i) dy[i] = y[n + i];
    if (pb->mode == TP_LINKS) return SFX(link_acc)(ch, y, y + n, u, dy + n);
    {
        REAL J[TP_MAXN * 2 * TP_MAXN], du[TP_MAXN], dudp[TP_MAXK];
        int k = s->k, cols = N + k;
        const REAL *W = y + N;
        REAL *dW = dy + N;
        if (SFX(link_jac)(ch, y, y + n, u, dy + n, J, du)) return -1;
        for (q = 0; q < k; ++q) {
            REAL g = R(0.0);
            for (j = 0; j < s->K; ++j) g += trig[j] * (REAL)s->G[j * k + q];
            dudp[q] = g;
        }
        for (i = 0; i < n; ++i)
            for (q = 0; q < cols; ++q) dW[i * cols + q] = W[(n + i) * cols + q];
        for (i = 0; i < n; ++i) {
            for (q = 0; q < cols; ++q) {
                REAL acc = R(0.0);
                for (j = 0; j < N; ++j) acc += J[i * N + j] * W[j * cols + q];
                if (q >= N) acc += du[i] * dudp[q - N];
                dW[(n + i) * cols + q] = acc;
            }
        }
    }
    return 0;
}

#define TB(name) SFX(dop_##name)
#include "dop853_tableau.h"
#undef TB

/* RMS norm of x / scale (scipy's norm). */
static REAL SFX(rms)(int m, const REAL *x, const REAL *scale)
{
    REAL acc = R(0.0);
    int i;
    for (i = 0; i < m; ++i) {
        REAL v = x[i] / scale[i];
        acc += v * v;
    }
    return SQRT(acc / (REAL)m);
}

/* Integrate from t0 to t1 (either direction).  y_eval (n_eval x ny) receives the states at the
 * times t_eval (ordered in the direction of integration, within [t0, t1]), y_end the last state.
 * blowup > 0 stops when max |y| exceeds it (status 1).  stats: [evaluations, accepted steps,
 * rejected steps].  Returns 0 (reached t1), 1 (blow-up stop), -1 (step too small), -2 (the
 * model's mass matrix is singular), -3 (out of memory). */
static int SFX(integrate)(const SFX(problem) *pb, int ny, double t0_, double t1_, const double *y0,
                          double rtol_, double atol_, const double *t_eval, int n_eval, double *y_eval,
                          double *y_end, double blowup, long *stats)
{
    REAL t0 = (REAL)t0_, t1 = (REAL)t1_, rtol = (REAL)rtol_, atol = (REAL)atol_;
    REAL dir = t1 >= t0 ? R(1.0) : R(-1.0), t = t0, h_abs, h, t_new;
    REAL *buf = (REAL *)malloc(sizeof(REAL) * (size_t)ny * (DOP_EXTENDED + 4));
    REAL *K, *y, *y_new, *tmp, *scale;
    int status = 0, i, s, j, ie = 0, rejected;
    long nfev = 0, nacc = 0, nrej = 0;
    const REAL err_exp = R(-1.0) / R(8.0);
    if (!buf) return -3;
    K = buf;                           /* 16 stages */
    y = buf + (size_t)ny * DOP_EXTENDED;
    y_new = y + ny;
    tmp = y_new + ny;
    scale = tmp + ny;
    for (i = 0; i < ny; ++i) y[i] = (REAL)y0[i];
    if (SFX(rhs)(pb, t, y, K)) { status = -2; goto done; }
    ++nfev;
    /* first step (scipy's select_initial_step with the error estimator's order 7) */
    {
        REAL d0, d1, d2, h0, h1, span = FABS(t1 - t0);
        for (i = 0; i < ny; ++i) scale[i] = atol + FABS(y[i]) * rtol;
        d0 = SFX(rms)(ny, y, scale);
        d1 = SFX(rms)(ny, K, scale);
        h0 = (d0 < R(1e-5) || d1 < R(1e-5)) ? R(1e-6) : R(0.01) * d0 / d1;
        if (h0 > span) h0 = span;
        for (i = 0; i < ny; ++i) tmp[i] = y[i] + h0 * dir * K[i];
        if (SFX(rhs)(pb, t + h0 * dir, tmp, K + ny)) { status = -2; goto done; }
        ++nfev;
        for (i = 0; i < ny; ++i) tmp[i] = K[ny + i] - K[i];
        d2 = h0 > R(0.0) ? SFX(rms)(ny, tmp, scale) / h0 : R(0.0);
        if (d1 <= R(1e-15) && d2 <= R(1e-15)) h1 = h0 * R(1e-3) > R(1e-6) ? h0 * R(1e-3) : R(1e-6);
        else h1 = POW(R(0.01) / (d1 > d2 ? d1 : d2), R(1.0) / R(8.0));
        h_abs = R(100.0) * h0;
        if (h1 < h_abs) h_abs = h1;
        if (span < h_abs) h_abs = span;
    }
    while (dir * (t - t1) < R(0.0)) {
        REAL min_step = R(10.0) * FABS(NEXTAFTER(t, dir * TP_HUGE) - t), err;
        if (h_abs < min_step) h_abs = min_step;
        rejected = 0;
        for (;;) {
            if (h_abs < min_step) { status = -1; goto done; }
            t_new = t + h_abs * dir;
            if (dir * (t_new - t1) > R(0.0)) t_new = t1;
            h = t_new - t;
            h_abs = FABS(h);
            for (s = 1; s < DOP_STAGES; ++s) {
                for (i = 0; i < ny; ++i) {
                    REAL acc = R(0.0);
                    for (j = 0; j < s; ++j) acc += K[j * ny + i] * SFX(dop_A)[s][j];
                    tmp[i] = y[i] + acc * h;
                }
                if (SFX(rhs)(pb, t + SFX(dop_C)[s] * h, tmp, K + s * ny)) { status = -2; goto done; }
            }
            for (i = 0; i < ny; ++i) {
                REAL acc = R(0.0);
                for (j = 0; j < DOP_STAGES; ++j) acc += K[j * ny + i] * SFX(dop_A)[DOP_STAGES][j];
                y_new[i] = y[i] + h * acc;
            }
            if (SFX(rhs)(pb, t + h, y_new, K + DOP_STAGES * ny)) { status = -2; goto done; }
            nfev += DOP_STAGES;
            {
                REAL n5 = R(0.0), n3 = R(0.0);
                for (i = 0; i < ny; ++i) {
                    REAL a5 = R(0.0), a3 = R(0.0), m = FABS(y[i]) > FABS(y_new[i]) ? FABS(y[i]) : FABS(y_new[i]);
                    scale[i] = atol + m * rtol;
                    for (j = 0; j <= DOP_STAGES; ++j) {
                        a5 += K[j * ny + i] * SFX(dop_E5)[j];
                        a3 += K[j * ny + i] * SFX(dop_E3)[j];
                    }
                    a5 /= scale[i];
                    a3 /= scale[i];
                    n5 += a5 * a5;
                    n3 += a3 * a3;
                }
                if (n5 == R(0.0) && n3 == R(0.0)) err = R(0.0);
                else err = FABS(h) * n5 / SQRT((n5 + R(0.01) * n3) * (REAL)ny);
            }
            if (err < R(1.0)) {
                REAL factor = err == R(0.0) ? R(10.0) : R(0.9) * POW(err, err_exp);
                if (factor > R(10.0)) factor = R(10.0);
                if (rejected && factor > R(1.0)) factor = R(1.0);
                h_abs *= factor;
                break;
            }
            {
                REAL factor = R(0.9) * POW(err, err_exp);
                if (!(factor > R(0.2))) factor = R(0.2);  /* also when err is NaN */
                h_abs *= factor;
            }
            rejected = 1;
            ++nrej;
        }
        ++nacc;
        /* dense output on (t, t_new] */
        if (ie < n_eval && dir * ((REAL)t_eval[ie] - t_new) <= R(0.0)) {
            REAL F[7 * TP_MAXY_DENSE];
            REAL *Fp = ny <= TP_MAXY_DENSE ? F : NULL;
            REAL *Fh = Fp ? Fp : (REAL *)malloc(sizeof(REAL) * 7 * (size_t)ny);
            if (!Fh) { status = -3; goto done; }
            for (s = DOP_STAGES + 1; s < DOP_EXTENDED; ++s) {
                for (i = 0; i < ny; ++i) {
                    REAL acc = R(0.0);
                    for (j = 0; j < s; ++j) acc += K[j * ny + i] * SFX(dop_A)[s][j];
                    tmp[i] = y[i] + acc * h;
                }
                if (SFX(rhs)(pb, t + SFX(dop_C)[s] * h, tmp, K + s * ny)) {
                    if (!Fp) free(Fh);
                    status = -2;
                    goto done;
                }
            }
            nfev += DOP_EXTENDED - DOP_STAGES - 1;
            for (i = 0; i < ny; ++i) {
                REAL dly = y_new[i] - y[i], f_old = K[i];
                Fh[i] = dly;
                Fh[ny + i] = h * f_old - dly;
                Fh[2 * ny + i] = R(2.0) * dly - h * (K[DOP_STAGES * ny + i] + f_old);
                for (s = 0; s < 4; ++s) {
                    REAL acc = R(0.0);
                    for (j = 0; j < DOP_EXTENDED; ++j) acc += K[j * ny + i] * SFX(dop_D)[s][j];
                    Fh[(3 + s) * ny + i] = h * acc;
                }
            }
            while (ie < n_eval && dir * ((REAL)t_eval[ie] - t_new) <= R(0.0)) {
                REAL x = ((REAL)t_eval[ie] - t) / h;
                for (i = 0; i < ny; ++i) {
                    REAL v = R(0.0);
                    for (s = 6; s >= 0; --s) {
                        v += Fh[s * ny + i];
                        v *= ((6 - s) % 2 == 0) ? x : R(1.0) - x;
                    }
                    y_eval[(size_t)ie * ny + i] = (double)(y[i] + v);
                }
                ++ie;
            }
            if (!Fp) free(Fh);
        }
        t = t_new;
        for (i = 0; i < ny; ++i) {
            y[i] = y_new[i];
            K[i] = K[DOP_STAGES * ny + i];
        }
        if (blowup > 0.0) {
            REAL big = R(0.0);
            for (i = 0; i < ny; ++i) if (FABS(y[i]) > big) big = FABS(y[i]);
            if (!(big <= (REAL)blowup)) { status = 1; goto done; }
        }
    }
done:
    if (buf) {
        for (i = 0; i < ny; ++i) y_end[i] = (double)y[i];
    }
    if (stats) {
        stats[0] = nfev;
        stats[1] = nacc;
        stats[2] = nrej;
        stats[3] = ie;
    }
    free(buf);
    return status;
}
