/* The compiled pieces of the closed loop and of the rig pipeline, in double precision, on the chain
 * of chain_core.inc:
 *
 *   tp_plant_steps   classical RK4 steps of the whole model with the command held (the cart force,
 *                    or the cart acceleration the links follow), the guards of the simulator;
 *   tp_schedule_law  the TV-LQR feedback law of tripend_pin.control.schedule, operation for
 *                    operation (the same floating-point result), and the model's cart force for it;
 *   tp_bem_newton    Newton's method on a balance equilibrium of the CEIC cascade
 *                    (tripend_pin.control.bem), in absolute angles;
 *   tp_top_response  the top link's acceleration as an affine function of the cart force;
 *   tp_taylor_step   the EKF's prediction with the cart acceleration held;
 *   tp_riccati_backward  the RK4 of the differential Riccati equation (tripend_pin.control.riccati);
 *   tp_momentum_signals  the identification's momentum regressors at every sample of a record.
 *
 * Included at the end of engine.c, after both precisions: it uses the double functions (_d) and
 * the plain double maths functions (the macros SIN, COS, ... name the long double ones here).
 * Every exported function checks its sizes and returns a status. */

#define TP_PLANT_FORCE 0
#define TP_PLANT_ACCELERATION 1
#define TP_MAXQ (TP_MAXN + 1)

/* The whole model's accelerations a = [x_c'', th''] (n + 1) in the state x = [x_c, th, x_c', th']
 * with the command c held and the generalised force e (absolute coordinates, n + 1; NULL: none):
 * kind TP_PLANT_FORCE solves M a + b = e_0 c + e (c the cart force, *F = c; with da_dF (n + 1; NULL:
 * not wanted) also d a / d c = M^-1 e_0); kind TP_PLANT_ACCELERATION imposes a_0 = c, the links' rows
 * give the link accelerations and the cart row the force *F realising c.  0, or -1 (singular: a
 * state with NaN or inf). */
static int plant_acc_d(const chain_d *ch, const double *x, int kind, double c, const double *e, double *a,
                       double *F, double *da_dF)
{
    double Mll[TP_MAXN][TP_MAXN], M0[TP_MAXN], b[TP_MAXN], p[TP_MAXN], q[TP_MAXN];
    int i, n = ch->n;
    const double *th = x + 1, *w = x + n + 2;
    double v0 = x[n + 1], b0 = ch->d0 * v0;
    chain_terms_d(ch, th, w, Mll, M0, b);
    if (chol_d(n, Mll)) return -1;
    for (i = 0; i < n; ++i) b0 += ch->k[i] * sin(th[i]) * w[i] * w[i];
    if (ch->c0 != 0.0) b0 += ch->c0 * tanh(v0 / ch->v_eps);
    if (e) {
        b0 -= e[0];
        for (i = 0; i < n; ++i) b[i] -= e[i + 1];
    }
    if (kind == TP_PLANT_FORCE) {
        /* eliminate the links: a_l = p a_0 + q, then the cart row gives a_0 (forward_force_d) */
        double m_eff = ch->m_total, rhs = c - b0;
        for (i = 0; i < n; ++i) {
            p[i] = -M0[i];
            q[i] = -b[i];
        }
        chol_solve_d(n, Mll, p);
        chol_solve_d(n, Mll, q);
        for (i = 0; i < n; ++i) {
            m_eff += M0[i] * p[i];
            rhs -= M0[i] * q[i];
        }
        a[0] = rhs / m_eff;
        for (i = 0; i < n; ++i) a[i + 1] = p[i] * a[0] + q[i];
        *F = c;
        if (da_dF) {
            da_dF[0] = 1.0 / m_eff;
            for (i = 0; i < n; ++i) da_dF[i + 1] = p[i] / m_eff;
        }
    } else {
        double f = ch->m_total * c + b0;
        for (i = 0; i < n; ++i) q[i] = -(M0[i] * c + b[i]);
        chol_solve_d(n, Mll, q);
        a[0] = c;
        for (i = 0; i < n; ++i) {
            a[i + 1] = q[i];
            f += M0[i] * q[i];
        }
        *F = f;
    }
    return 0;
}

/* The simulator's guards on a state (tripend_pin.simulate): 1 not finite, 2 a velocity above
 * guard[0], 3 |x_c| above guard[1], else 0. */
static int plant_guard_d(int nq, const double *x, const double *guard)
{
    int j;
    double vmax = 0.0;
    for (j = 0; j < 2 * nq; ++j)
        if (!isfinite(x[j])) return 1;
    for (j = nq; j < 2 * nq; ++j)
        if (fabs(x[j]) > vmax) vmax = fabs(x[j]);
    if (vmax > guard[0]) return 2;
    if (fabs(x[0]) > guard[1]) return 3;
    return 0;
}

/* `steps` classical RK4 steps of size h of the whole model from x (2 nq) with the command held
 * (plant_acc_d's kind, c, e), written for the second-order form as tripend_pin.simulate's _rk4:
 *
 *   q+ = q + h v + h^2/6 (a1 + a2 + a3),   v+ = v + h/6 (a1 + 2 a2 + 2 a3 + a4).
 *
 * x_out (2 nq) gets the end state, a_first (nq + 1) the accelerations at x and the cart force
 * there (the command for the force input).  steps = 0 evaluates a_first only (x_out = x).
 * guard (2 values, NULL: none) checks the end state (plant_guard_d).  Returns 0, the guard's code,
 * -1 (a singular stage: x_out is NaN) or -4 (bad arguments). */
int tp_plant_steps(const double *P, const double *x, int kind, double c, const double *e, double h, int steps,
                   double *x_out, double *a_first, const double *guard)
{
    chain_d ch;
    double y[2 * TP_MAXQ], a1[TP_MAXQ], a2[TP_MAXQ], a3[TP_MAXQ], a4[TP_MAXQ], hv2[TP_MAXQ], q2[TP_MAXQ];
    double F, h2, hh2, w0, w1, w2;
    int nq, j, s, status = 0;
    if (chain_load_d(P, &ch) || steps < 0 || (kind != TP_PLANT_FORCE && kind != TP_PLANT_ACCELERATION)) return -4;
    nq = ch.n + 1;
    for (j = 0; j < 2 * nq; ++j) x_out[j] = x[j];
    h2 = 0.5 * h;
    hh2 = h2 * h2;
    w0 = h * h / 6.0;
    w1 = h / 6.0;
    w2 = h / 3.0;
    for (s = 0; s < steps || s == 0; ++s) {
        double *q = x_out, *v = x_out + nq;
        if (plant_acc_d(&ch, x_out, kind, c, e, a1, &F, NULL)) { status = -1; break; }
        if (s == 0) {
            for (j = 0; j < nq; ++j) a_first[j] = a1[j];
            a_first[nq] = F;
            if (steps == 0) break;
        }
        for (j = 0; j < nq; ++j) {
            hv2[j] = h2 * v[j];
            q2[j] = q[j] + hv2[j];
            y[j] = q2[j];
            y[nq + j] = v[j] + h2 * a1[j];
        }
        if (plant_acc_d(&ch, y, kind, c, e, a2, &F, NULL)) { status = -1; break; }
        for (j = 0; j < nq; ++j) {
            y[j] = q2[j] + hh2 * a1[j];
            y[nq + j] = v[j] + h2 * a2[j];
        }
        if (plant_acc_d(&ch, y, kind, c, e, a3, &F, NULL)) { status = -1; break; }
        for (j = 0; j < nq; ++j) {
            q2[j] += hv2[j];  /* q + h v */
            y[j] = q2[j] + (h * h2) * a2[j];
            y[nq + j] = v[j] + h * a3[j];
        }
        if (plant_acc_d(&ch, y, kind, c, e, a4, &F, NULL)) { status = -1; break; }
        for (j = 0; j < nq; ++j) {
            q[j] = q2[j] + (w0 * a1[j] + w0 * a2[j] + w0 * a3[j]);
            v[j] = v[j] + (w1 * a1[j] + w2 * a2[j] + w2 * a3[j] + w1 * a4[j]);
        }
    }
    if (status) {
        for (j = 0; j < 2 * nq; ++j) x_out[j] = NAN;
        if (steps == 0 || s == 0) for (j = 0; j <= nq; ++j) a_first[j] = NAN;
        return status;
    }
    return guard ? plant_guard_d(nq, x_out, guard) : 0;
}

/* ---- the TV-LQR law */

/* Python's float modulo (floored, the sign of the divisor), as the code generator writes it. */
static double plant_py_mod(double a, double b)
{
    double m = fmod(a, b);
    if (m != 0.0) {
        if ((b < 0.0) != (m < 0.0)) m += b;
    } else {
        m = copysign(0.0, b);
    }
    return m;
}

/* tripend_pin.state.wrap_angle: -((pi - v) % 2 pi - pi) */
static double plant_wrap(double v)
{
    const double pi = 3.141592653589793, two_pi = 6.283185307179586;
    return -(plant_py_mod(pi - v, two_pi) - pi);
}

/* GainSchedule.acceleration at (t, x): spec = [step, t_start, duration, periodic, last, n_links],
 * table (last + 1 intervals x 4 x W, W = 2 nx + 1 columns [x*, u*, K], highest power first),
 * offset (nx).  out[0] = u; with P (the controller's chain; NULL: none) also out[1], the cart force
 * realising u on it (cart_force_d).  0, -1 (singular) or -4 (bad sizes). */
int tp_schedule_law(const double *spec, const double *table, const double *offset, const double *P, double t,
                    const double *x, double *out)
{
    double step = spec[0], tau = t - spec[1], duration = spec[2], k = 0.0, s, s2, s3, acc = 0.0;
    double r[2 * (2 * TP_MAXQ) + 1];
    long i, last = (long)spec[4];
    int j, n_links = (int)spec[5], nx = 2 * (n_links + 1), W = 2 * nx + 1, status = 0;
    const double *row;
    if (n_links < 1 || n_links > TP_MAXN || last < 0) return -4;
    if (spec[3] != 0.0) {
        k = floor(tau / duration);
        tau = tau - k * duration;
    } else {
        /* min(max(tau, 0.0), duration) with Python's rules (the first argument unless the second wins) */
        if (0.0 > tau) tau = 0.0;
        if (duration < tau) tau = duration;
    }
    i = (long)(tau / step);
    if (i < 0) i = 0;
    if (i > last) i = last;
    s = tau - (double)i * step;
    s2 = s * s;
    s3 = s2 * s;
    row = table + (size_t)i * 4 * W;
    for (j = 0; j < W; ++j) r[j] = s3 * row[j] + s2 * row[W + j] + s * row[2 * W + j] + row[3 * W + j];
    for (j = 0; j < nx; ++j) {
        double e = x[j] - (k != 0.0 ? r[j] + k * offset[j] : r[j]);
        if (j >= 1 && j <= n_links) e = plant_wrap(e);
        acc += r[nx + 1 + j] * e;
    }
    out[0] = r[nx] - acc;
    if (P) {
        chain_d ch;
        if (chain_load_d(P, &ch) || ch.n != n_links) return -4;
        out[1] = cart_force_d(&ch, x, out[0], &status);
    }
    return status;
}

/* ---- the CEIC's balance equilibria and its top-level force */

/* The BEM equations of level i (tripend_pin.control.bem's F, absolute angles, no Coulomb friction)
 * at the unknowns y = (a[:i], tau, q[i+1:]) (nq) for the state (q, v) and the virtual acceleration
 * w of q_i; with J (nq x nq, row-major; NULL: none) also dF/dy.  ch has its Coulomb terms zeroed. */
static void bem_equations_d(const chain_d *ch, int level, const double *y, const double *q, const double *v,
                            double w, double *F, double *J)
{
    double Mll[TP_MAXN][TP_MAXN], M0[TP_MAXN], b[TP_MAXN], th[TP_MAXN], wl[TP_MAXN], sn[TP_MAXN], cs[TP_MAXN];
    double a[TP_MAXQ] = {0.0}, v0, tau = y[level];
    int n = ch->n, nq = n + 1, i, j;
    for (j = 0; j < nq; ++j) a[j] = j < level ? y[j] : (j == level ? w : 0.0);
    for (i = 0; i < n; ++i) {
        th[i] = i + 1 <= level ? q[i + 1] : y[i + 1];
        wl[i] = i + 1 <= level ? v[i + 1] : 0.0;
        sn[i] = sin(th[i]);
        cs[i] = cos(th[i]);
    }
    v0 = v[0];
    chain_terms_d(ch, th, wl, Mll, M0, b);
    F[0] = ch->m_total * a[0] + ch->d0 * v0 - tau;
    for (i = 0; i < n; ++i) {
        double fi = M0[i] * a[0] + b[i];
        F[0] += M0[i] * a[i + 1] + ch->k[i] * sn[i] * wl[i] * wl[i];
        for (j = 0; j < n; ++j) fi += Mll[i][j] * a[j + 1];
        F[i + 1] = fi;
    }
    if (!J) return;
    for (j = 0; j < nq; ++j) {
        if (j < level) {  /* dF / d a_j: column j of M */
            J[0 * nq + j] = j == 0 ? ch->m_total : M0[j - 1];
            for (i = 0; i < n; ++i) J[(i + 1) * nq + j] = j == 0 ? M0[i] : Mll[i][j - 1];
        } else if (j == level) {  /* dF / d tau = -e_0 */
            for (i = 0; i < nq; ++i) J[i * nq + j] = i == 0 ? -1.0 : 0.0;
        } else {  /* dF / d th_l, l = j - 1 (link_jac_d's columns, with the cart acceleration a_0) */
            int l = j - 1;
            double col[TP_MAXN];
            for (i = 0; i < n; ++i) col[i] = 0.0;
            for (i = 0; i < n; ++i) {
                double sil = sn[i] * cs[l] - cs[i] * sn[l], cil = cs[i] * cs[l] + sn[i] * sn[l];
                if (i == l) continue;
                col[i] += ch->L[i][l] * (sil * a[l + 1] - cil * wl[l] * wl[l]);
                col[l] += ch->L[l][i] * (sil * a[i + 1] + cil * wl[i] * wl[i]);
            }
            col[l] += ch->k[l] * sn[l] * a[0] - ch->g * ch->k[l] * cs[l];
            J[0 * nq + j] = ch->k[l] * (sn[l] * a[l + 1] + cs[l] * wl[l] * wl[l]);
            for (i = 0; i < n; ++i) J[(i + 1) * nq + j] = col[i];
        }
    }
}

/* Solve the m x m system A s = f in place (Gaussian elimination, partial pivoting); -1 if singular. */
static int plant_solve(int m, double *A, double *f)
{
    int i, j, r, p;
    for (j = 0; j < m; ++j) {
        p = j;
        for (r = j + 1; r < m; ++r)
            if (fabs(A[r * m + j]) > fabs(A[p * m + j])) p = r;
        if (!(A[p * m + j] != 0.0)) return -1;
        if (p != j) {
            double t;
            for (i = 0; i < m; ++i) {
                t = A[j * m + i]; A[j * m + i] = A[p * m + i]; A[p * m + i] = t;
            }
            t = f[j]; f[j] = f[p]; f[p] = t;
        }
        for (r = j + 1; r < m; ++r) {
            double l = A[r * m + j] / A[j * m + j];
            for (i = j; i < m; ++i) A[r * m + i] -= l * A[j * m + i];
            f[r] -= l * f[j];
        }
    }
    for (j = m - 1; j >= 0; --j) {
        double s = f[j];
        for (i = j + 1; i < m; ++i) s -= A[j * m + i] * f[i];
        f[j] = s / A[j * m + j];
    }
    return 0;
}

/* Newton's method on the BEM of `level` from y0 (nq), as BEMSolver._newton: stop when
 * max |F| <= tol (and F is not NaN), at most max_iter steps.  y_out (nq) gets the last iterate
 * (y0 when it converged at once), *res its max |F|.  Returns the iterations, -1 when it did not
 * converge (a singular Jacobian, max_iter reached, NaN) or -4 (bad arguments). */
int tp_bem_newton(const double *P, int level, const double *y0, const double *q, const double *v, double w,
                  double tol, int max_iter, double *y_out, double *res)
{
    chain_d ch;
    double F[TP_MAXQ], J[TP_MAXQ * TP_MAXQ], r, sum;
    int nq, j, it = 0;
    if (chain_load_d(P, &ch)) return -4;
    nq = ch.n + 1;
    if (level < 0 || level >= ch.n || max_iter < 0) return -4;
    ch.c0 = 0.0;  /* the equilibria of tripend_pin.control.bem have no Coulomb friction */
    for (j = 0; j < ch.n; ++j) ch.c[j] = 0.0;
    for (j = 0; j < nq; ++j) y_out[j] = y0[j];
    for (;;) {
        bem_equations_d(&ch, level, y_out, q, v, w, F, J);
        r = 0.0;
        sum = 0.0;
        for (j = 0; j < nq; ++j) {
            if (fabs(F[j]) > r) r = fabs(F[j]);
            sum += F[j];
        }
        if (r <= tol && sum == sum) {
            *res = r;
            return it;
        }
        *res = sum == sum ? r : NAN;
        if (it == max_iter || plant_solve(nq, J, F)) return -1;
        for (j = 0; j < nq; ++j) y_out[j] -= F[j];
        ++it;
    }
}

/* The top link's response to the cart force in the state x (with the chain's damping and Coulomb
 * friction): theta_n'' = a_free + b tau, out = [a_free, b] (the acceleration at tau = 0 and
 * d theta_n'' / d tau), for the force of the CEIC's top level, tau = (w_top - a_free) / b
 * (tripend_pin.control.ceic).  0, -1 (singular) or -4. */
int tp_top_response(const double *P, const double *x, double *out)
{
    chain_d ch;
    double a[TP_MAXQ], da[TP_MAXQ], F;
    if (chain_load_d(P, &ch)) return -4;
    if (plant_acc_d(&ch, x, TP_PLANT_FORCE, 0.0, NULL, a, &F, da)) return -1;
    out[0] = a[ch.n];
    out[1] = da[ch.n];
    return 0;
}

/* ---- the EKF's prediction with the cart acceleration held */

/* tripend_pin.estimation.EKF's step for the cart-acceleration input: with f = [v, u, th''] and
 * A = d f / d x (the links' accelerations at the held u, link_jac_d), the second-order Taylor
 * step x_out = ((hA f) / 2 + f) h + x and its Jacobian F = (hA)^2 / 2 + hA + I (nx x nx,
 * row-major).  0, -1 (singular) or -4. */
int tp_taylor_step(const double *P, const double *x, double u, double h, double *x_out, double *F)
{
    chain_d ch;
    double J[TP_MAXN * 2 * TP_MAXN], acc[TP_MAXN], du[TP_MAXN], f[2 * TP_MAXQ];
    double hA[2 * TP_MAXQ][2 * TP_MAXQ];
    int n, nq, nx, i, j, k;
    if (chain_load_d(P, &ch)) return -4;
    n = ch.n;
    nq = n + 1;
    nx = 2 * nq;
    if (link_jac_d(&ch, x + 1, x + nq + 1, u, acc, J, du)) return -1;
    for (i = 0; i < nx; ++i)
        for (j = 0; j < nx; ++j) hA[i][j] = 0.0;
    for (i = 0; i < nq; ++i) {
        hA[i][nq + i] = h;
        f[i] = x[nq + i];
    }
    f[nq] = u;
    for (i = 0; i < n; ++i) {
        f[nq + 1 + i] = acc[i];
        for (j = 0; j < n; ++j) {
            hA[nq + 1 + i][1 + j] = h * J[i * 2 * n + j];
            hA[nq + 1 + i][nq + 1 + j] = h * J[i * 2 * n + n + j];
        }
    }
    for (i = 0; i < nx; ++i) {
        double s = 0.0;
        for (j = 0; j < nx; ++j) s += hA[i][j] * f[j];
        x_out[i] = (s * 0.5 + f[i]) * h + x[i];
        for (j = 0; j < nx; ++j) {
            double t = 0.0;
            for (k = 0; k < nx; ++k) t += hA[i][k] * hA[k][j];
            F[i * nx + j] = t * 0.5 + hA[i][j] + (i == j ? 1.0 : 0.0);
        }
    }
    return 0;
}

/* ---- the differential Riccati equation */

/* C = A B (m x m, row-major) */
static void plant_matmul(int m, const double *A, const double *B, double *C)
{
    int i, j, k;
    for (i = 0; i < m; ++i)
        for (j = 0; j < m; ++j) {
            double s = 0.0;
            for (k = 0; k < m; ++k) s += A[i * m + k] * B[k * m + j];
            C[i * m + j] = s;
        }
}

/* k = X A + (X A)^T - X S X + Q (tripend_pin.control.riccati's right-hand side, backward in time) */
static void plant_riccati_rhs(int m, const double *X, const double *A, const double *S, const double *Q, double *k,
                              double *w1, double *w2)
{
    int i, j;
    plant_matmul(m, X, A, w1);
    plant_matmul(m, X, S, w2);
    plant_matmul(m, w2, X, k);
    for (i = 0; i < m; ++i)
        for (j = 0; j < m; ++j) k[i * m + j] = w1[i * m + j] + w1[j * m + i] - k[i * m + j] + Q[i * m + j];
}

/* riccati_backward's RK4 over N steps of h from X_T at t = N h: A, S (2N + 1 matrices m x m at the
 * half steps, S = B R^-1 B^T), Q (m x m); out (N + 1 matrices) gets X(i h), symmetrised after every
 * step.  0, 1 (a NaN or inf appeared) or -4 (m too large). */
int tp_riccati_backward(int N, int m, const double *A, const double *S, const double *Q, double h,
                        const double *X_T, double *out)
{
    double X[2 * TP_MAXQ * 2 * TP_MAXQ], Y[2 * TP_MAXQ * 2 * TP_MAXQ], k1[2 * TP_MAXQ * 2 * TP_MAXQ];
    double k2[2 * TP_MAXQ * 2 * TP_MAXQ], k3[2 * TP_MAXQ * 2 * TP_MAXQ], k4[2 * TP_MAXQ * 2 * TP_MAXQ];
    double w1[2 * TP_MAXQ * 2 * TP_MAXQ], w2[2 * TP_MAXQ * 2 * TP_MAXQ];
    double h2 = 0.5 * h, h6 = h / 6.0;
    int i, e, mm = m * m, bad = 0;
    if (m < 1 || m > 2 * TP_MAXQ || N < 1) return -4;
    for (e = 0; e < mm; ++e) X[e] = X_T[e];
    memcpy(out + (size_t)N * mm, X, sizeof(double) * mm);
    for (i = N - 1; i >= 0; --i) {
        const double *A0 = A + (size_t)(2 * i) * mm, *S0 = S + (size_t)(2 * i) * mm;
        const double *A1 = A0 + mm, *S1 = S0 + mm, *A2 = A1 + mm, *S2 = S1 + mm;
        int r, c;
        plant_riccati_rhs(m, X, A2, S2, Q, k1, w1, w2);
        for (e = 0; e < mm; ++e) Y[e] = X[e] + h2 * k1[e];
        plant_riccati_rhs(m, Y, A1, S1, Q, k2, w1, w2);
        for (e = 0; e < mm; ++e) Y[e] = X[e] + h2 * k2[e];
        plant_riccati_rhs(m, Y, A1, S1, Q, k3, w1, w2);
        for (e = 0; e < mm; ++e) Y[e] = X[e] + h * k3[e];
        plant_riccati_rhs(m, Y, A0, S0, Q, k4, w1, w2);
        for (e = 0; e < mm; ++e) Y[e] = X[e] + h6 * (k1[e] + 2.0 * (k2[e] + k3[e]) + k4[e]);
        for (r = 0; r < m; ++r)
            for (c = 0; c < m; ++c) X[r * m + c] = 0.5 * (Y[r * m + c] + Y[c * m + r]);
        for (e = 0; e < mm; ++e)
            if (!isfinite(X[e])) bad = 1;
        memcpy(out + (size_t)i * mm, X, sizeof(double) * mm);
    }
    return bad;
}

/* ---- the identification's momentum regressors */

/* The link rows of the momentum form's regressors (tripend_pin.identification.regressors) at one
 * sample, in the base parameters (h_j, I_j) of the closed form: with the absolute angles
 * th = phi + L q_links and rates om = L v_links (v_0 = v[0]),
 *
 *   (M v)_i    = -h_i cos(th_i) v_0 + I_i om_i + sum_{j != i} l_min(i,j) h_max(i,j) cos(th_i - th_j) om_j,
 *   (C v + g)_i = sum_{j != i} l_min(i,j) h_max(i,j) sin(th_i - th_j) om_j^2 - g h_i sin(th_i),
 *
 * mapped to Pinocchio's relative rows (L^T) and base columns (sign per column).  mom (n x 2n) gets the
 * regressor of M(q) w (the momentum at the positions q with the velocity argument w), cor (n x 2n;
 * NULL: none) that of C(q, w) w + g(q). */
static void plant_momentum_rows(int n, const double *phi, const double *L, const double *l, double g,
                                const double *sign, const double *q, const double *w, double *mom, double *cor)
{
    double th[TP_MAXN], om[TP_MAXN], pa[TP_MAXN][2 * TP_MAXN], ca[TP_MAXN][2 * TP_MAXN];
    int i, j, r, c, m = 2 * n;
    for (i = 0; i < n; ++i) {
        double t = phi[i], o = 0.0;
        for (j = 0; j <= i; ++j) {
            t += L[i * n + j] * q[1 + j];
            o += L[i * n + j] * w[1 + j];
        }
        th[i] = t;
        om[i] = o;
    }
    for (i = 0; i < n; ++i) {
        double si = sin(th[i]), ci = cos(th[i]), ph = -ci * w[0], ch = -g * si;
        for (c = 0; c < m; ++c) pa[i][c] = ca[i][c] = 0.0;
        for (j = 0; j < n; ++j) {
            double sij, cij;
            if (j == i) continue;
            sij = sin(th[i] - th[j]);
            cij = cos(th[i] - th[j]);
            if (j < i) {  /* l_j h_i */
                ph += l[j] * cij * om[j];
                ch += l[j] * sij * om[j] * om[j];
            } else {      /* l_i h_j */
                pa[i][j] = l[i] * cij * om[j];
                ca[i][j] = l[i] * sij * om[j] * om[j];
            }
        }
        pa[i][i] = ph;
        ca[i][i] = ch;
        pa[i][n + i] = om[i];
    }
    for (r = 0; r < n; ++r)
        for (c = 0; c < m; ++c) {
            double sp = 0.0, sc = 0.0;
            for (i = r; i < n; ++i) {
                sp += L[i * n + r] * pa[i][c];
                sc += L[i * n + r] * ca[i][c];
            }
            mom[r * m + c] = sign[c] * sp;
            if (cor) cor[r * m + c] = sign[c] * sc;
        }
}

/* The four regressors of momentum_signals at N samples (Q, V, Qp = Q + eps V, Qm = Q - eps V: N x
 * nq, relative coordinates): P (momentum at Q), C (Coriolis and gravity at Q, V), D and Dm (momentum
 * at Qp and Qm), each N x n x 2n.  geometry = [n, g, phi (n), l (n), sign (2n), L (n x n)]. */
int tp_momentum_signals(const double *geometry, int N, const double *Q, const double *V, const double *Qp,
                        const double *Qm, double *P, double *C, double *D, double *Dm)
{
    int n = (int)geometry[0], nq, k, size;
    const double *phi = geometry + 2, *l = phi + n, *sign = l + n, *L = sign + 2 * n;
    double g = geometry[1];
    if (n < 1 || n > TP_MAXN || N < 0) return -4;
    nq = n + 1;
    size = n * 2 * n;
    for (k = 0; k < N; ++k) {
        const double *v = V + (size_t)k * nq;
        plant_momentum_rows(n, phi, L, l, g, sign, Q + (size_t)k * nq, v, P + (size_t)k * size, C + (size_t)k * size);
        plant_momentum_rows(n, phi, L, l, g, sign, Qp + (size_t)k * nq, v, D + (size_t)k * size, NULL);
        plant_momentum_rows(n, phi, L, l, g, sign, Qm + (size_t)k * nq, v, Dm + (size_t)k * size, NULL);
    }
    return 0;
}
