/* The planar chain on a cart in closed form (absolute angles), in the precision REAL.
 *
 * Included by engine.c once per precision, with REAL, R(x) (a literal of that precision),
 * SFX(name) (the function names of that precision) and the maths functions SIN, COS, TANH,
 * SQRT, FABS defined.  The model is tripend_pin.native.closed_form's (and the report's
 * eqs. 1.2-1.10): for link i with k_i = m_i a_i + l_i mu_i,
 *
 *   M_00 = m_total, M_0i = -k_i cos th_i, M_ii = diag_i, M_ij = L_ij cos(th_i - th_j),
 *   b_0  = sum_i k_i sin(th_i) w_i^2 + d_0 v_0 + c_0 s(v_0),
 *   b_i  = sum_{j != i} L_ij sin(th_i - th_j) w_j^2 - g k_i sin th_i
 *          + d_i r_i - d_{i+1} r_{i+1} + c_i s(r_i) - c_{i+1} s(r_{i+1}),
 *
 * r_i = w_i - w_{i-1} (w_{-1} = 0), s(v) = tanh(v / v_eps), and M a + b = e_0 F.
 *
 * The parameter vector P (doubles): n, m_total, g, d_0, c_0, v_eps, then k (n), diag (n),
 * d (n), c (n) and L (n x n, row-major).
 */

typedef struct {
    int n;
    REAL m_total, g, d0, c0, v_eps;
    REAL k[TP_MAXN], diag[TP_MAXN], d[TP_MAXN], c[TP_MAXN], L[TP_MAXN][TP_MAXN];
} SFX(chain);

static int SFX(chain_load)(const double *P, SFX(chain) *ch)
{
    int n = (int)P[0], i, j;
    if (n < 1 || n > TP_MAXN || (double)n != P[0]) return -1;
    ch->n = n;
    ch->m_total = (REAL)P[1];
    ch->g = (REAL)P[2];
    ch->d0 = (REAL)P[3];
    ch->c0 = (REAL)P[4];
    ch->v_eps = (REAL)P[5];
    for (i = 0; i < n; ++i) {
        ch->k[i] = (REAL)P[6 + i];
        ch->diag[i] = (REAL)P[6 + n + i];
        ch->d[i] = (REAL)P[6 + 2 * n + i];
        ch->c[i] = (REAL)P[6 + 3 * n + i];
        for (j = 0; j < n; ++j) ch->L[i][j] = (REAL)P[6 + 4 * n + i * n + j];
    }
    return 0;
}

/* Cholesky factor of the n x n symmetric matrix A in place (lower triangle); -1 if not positive definite. */
static int SFX(chol)(int n, REAL A[TP_MAXN][TP_MAXN])
{
    int i, j, m;
    for (j = 0; j < n; ++j) {
        REAL s = A[j][j];
        for (m = 0; m < j; ++m) s -= A[j][m] * A[j][m];
        if (!(s > R(0.0))) return -1;
        A[j][j] = SQRT(s);
        for (i = j + 1; i < n; ++i) {
            REAL t = A[i][j];
            for (m = 0; m < j; ++m) t -= A[i][m] * A[j][m];
            A[i][j] = t / A[j][j];
        }
    }
    return 0;
}

/* Solve (L L^T) x = b in place with the factor of chol. */
static void SFX(chol_solve)(int n, REAL A[TP_MAXN][TP_MAXN], REAL *b)
{
    int i, m;
    for (i = 0; i < n; ++i) {
        REAL s = b[i];
        for (m = 0; m < i; ++m) s -= A[i][m] * b[m];
        b[i] = s / A[i][i];
    }
    for (i = n - 1; i >= 0; --i) {
        REAL s = b[i];
        for (m = i + 1; m < n; ++m) s -= A[m][i] * b[m];
        b[i] = s / A[i][i];
    }
}

/* The links' mass matrix Mll, the cart column M0 and the links' bias b (module comment). */
static void SFX(chain_terms)(const SFX(chain) *ch, const REAL *th, const REAL *w, REAL Mll[TP_MAXN][TP_MAXN],
                             REAL *M0, REAL *b)
{
    int n = ch->n, i, j;
    REAL sn[TP_MAXN], cs[TP_MAXN], rel[TP_MAXN], sg[TP_MAXN];
    for (i = 0; i < n; ++i) {
        sn[i] = SIN(th[i]);
        cs[i] = COS(th[i]);
        rel[i] = w[i] - (i > 0 ? w[i - 1] : R(0.0));
        sg[i] = ch->c[i] != R(0.0) ? TANH(rel[i] / ch->v_eps) : R(0.0);
    }
    for (i = 0; i < n; ++i) {
        REAL bi = -ch->g * ch->k[i] * sn[i];
        M0[i] = -ch->k[i] * cs[i];
        Mll[i][i] = ch->diag[i];
        for (j = 0; j < n; ++j) {
            if (j == i) continue;
            /* sin(th_i - th_j), cos(th_i - th_j) from the angle-difference identities */
            REAL sij = sn[i] * cs[j] - cs[i] * sn[j], cij = cs[i] * cs[j] + sn[i] * sn[j];
            Mll[i][j] = ch->L[i][j] * cij;
            bi += ch->L[i][j] * sij * w[j] * w[j];
        }
        bi += ch->d[i] * rel[i] + ch->c[i] * sg[i];
        if (i + 1 < n) bi -= ch->d[i + 1] * rel[i + 1] + ch->c[i + 1] * sg[i + 1];
        b[i] = bi;
    }
}

/* Link accelerations for the cart acceleration u: Mll a = -(M0 u + b).  0, or -1 (singular). */
static int SFX(link_acc)(const SFX(chain) *ch, const REAL *th, const REAL *w, REAL u, REAL *acc)
{
    REAL Mll[TP_MAXN][TP_MAXN], M0[TP_MAXN], b[TP_MAXN];
    int i, n = ch->n;
    SFX(chain_terms)(ch, th, w, Mll, M0, b);
    if (SFX(chol)(n, Mll)) {  /* a non-finite state: NaN out, as Pinocchio gives */
        for (i = 0; i < n; ++i) acc[i] = (REAL)NAN;
        return -1;
    }
    for (i = 0; i < n; ++i) acc[i] = -(M0[i] * u + b[i]);
    SFX(chol_solve)(n, Mll, acc);
    return 0;
}

/* Link accelerations, their Jacobian J (n x 2n, row-major: d/dth then d/dw) and d acc / du.
 * With r(th, w, u, a) = Mll a + M0 u + b = 0, J = -Mll^-1 dr/d(th, w) and du = -Mll^-1 M0. */
static int SFX(link_jac)(const SFX(chain) *ch, const REAL *th, const REAL *w, REAL u, REAL *acc, REAL *J, REAL *du)
{
    REAL Mll[TP_MAXN][TP_MAXN], M0[TP_MAXN], b[TP_MAXN], col[TP_MAXN];
    REAL sn[TP_MAXN], cs[TP_MAXN], rel[TP_MAXN], ds[TP_MAXN];
    int i, j, n = ch->n;
    SFX(chain_terms)(ch, th, w, Mll, M0, b);
    if (SFX(chol)(n, Mll)) {  /* a non-finite state: NaN out, as Pinocchio gives */
        for (i = 0; i < n; ++i) {
            acc[i] = du[i] = (REAL)NAN;
            for (j = 0; j < 2 * n; ++j) J[i * 2 * n + j] = (REAL)NAN;
        }
        return -1;
    }
    for (i = 0; i < n; ++i) acc[i] = -(M0[i] * u + b[i]);
    SFX(chol_solve)(n, Mll, acc);
    for (i = 0; i < n; ++i) {
        sn[i] = SIN(th[i]);
        cs[i] = COS(th[i]);
        rel[i] = w[i] - (i > 0 ? w[i - 1] : R(0.0));
        if (ch->c[i] != R(0.0)) {
            REAL s = TANH(rel[i] / ch->v_eps);
            ds[i] = ch->c[i] * (R(1.0) - s * s) / ch->v_eps;  /* d(c_i s(r_i)) / d r_i */
        } else {
            ds[i] = R(0.0);
        }
    }
    /* columns of dr/dth_j */
    for (j = 0; j < n; ++j) {
        for (i = 0; i < n; ++i) col[i] = R(0.0);
        for (i = 0; i < n; ++i) {
            REAL sij = sn[i] * cs[j] - cs[i] * sn[j], cij = cs[i] * cs[j] + sn[i] * sn[j];
            if (i == j) continue;
            /* d/dth_j of L_ij cos(th_i - th_j) a_j + L_ij sin(th_i - th_j) w_j^2 (row i != j) */
            col[i] += ch->L[i][j] * (sij * acc[j] - cij * w[j] * w[j]);
            /* d/dth_j of row j's L_ji cos(th_j - th_i) a_i + L_ji sin(th_j - th_i) w_i^2 (th_j - th_i = -(th_i - th_j)) */
            col[j] += ch->L[j][i] * (sij * acc[i] + cij * w[i] * w[i]);
        }
        col[j] += ch->k[j] * sn[j] * u - ch->g * ch->k[j] * cs[j];
        for (i = 0; i < n; ++i) col[i] = -col[i];
        SFX(chol_solve)(n, Mll, col);
        for (i = 0; i < n; ++i) J[i * 2 * n + j] = col[i];
    }
    /* columns of dr/dw_j */
    for (j = 0; j < n; ++j) {
        for (i = 0; i < n; ++i) col[i] = R(0.0);
        for (i = 0; i < n; ++i) {
            if (i == j) continue;
            col[i] += R(2.0) * ch->L[i][j] * (sn[i] * cs[j] - cs[i] * sn[j]) * w[j];
        }
        /* damping and friction: row j has d_j r_j (r_j = w_j - w_{j-1}) and -d_{j+1} r_{j+1} (r_{j+1} = w_{j+1} - w_j) */
        col[j] += ch->d[j] + ds[j];
        if (j + 1 < n) {
            col[j] += ch->d[j + 1] + ds[j + 1];
            col[j + 1] -= ch->d[j + 1] + ds[j + 1];
        }
        if (j > 0) col[j - 1] -= ch->d[j] + ds[j];
        for (i = 0; i < n; ++i) col[i] = -col[i];
        SFX(chol_solve)(n, Mll, col);
        for (i = 0; i < n; ++i) J[i * 2 * n + n + j] = col[i];
    }
    for (i = 0; i < n; ++i) du[i] = -M0[i];
    SFX(chol_solve)(n, Mll, du);
    return 0;
}

#ifdef TP_FORCE_FUNCTIONS
/* The whole model with the cart force F: M a + b = e_0 F, x = [x_c, th, v_c, w]; a of size n + 1.
 * Solved by eliminating the links: with a_l = -Mll^-1 (M0 u + b_l) affine in u = a_0,
 * the cart row gives u.  0, or -1 (singular). */
static int SFX(forward_force)(const SFX(chain) *ch, const REAL *x, REAL F, REAL *a)
{
    REAL Mll[TP_MAXN][TP_MAXN], M0[TP_MAXN], b[TP_MAXN], p[TP_MAXN], q[TP_MAXN];
    int i, n = ch->n;
    const REAL *th = x + 1, *w = x + n + 2;
    REAL v0 = x[n + 1], b0 = ch->d0 * v0, m_eff = ch->m_total, rhs;
    SFX(chain_terms)(ch, th, w, Mll, M0, b);
    if (SFX(chol)(n, Mll)) {  /* a non-finite state: NaN out, as Pinocchio gives */
        for (i = 0; i <= n; ++i) a[i] = (REAL)NAN;
        return -1;
    }
    for (i = 0; i < n; ++i) {
        REAL wi = w[i];
        b0 += ch->k[i] * SIN(th[i]) * wi * wi;
        p[i] = -M0[i];  /* a_l = p u + q */
        q[i] = -b[i];
    }
    if (ch->c0 != R(0.0)) b0 += ch->c0 * TANH(v0 / ch->v_eps);
    SFX(chol_solve)(n, Mll, p);
    SFX(chol_solve)(n, Mll, q);
    rhs = F - b0;
    for (i = 0; i < n; ++i) {
        m_eff += M0[i] * p[i];
        rhs -= M0[i] * q[i];
    }
    a[0] = rhs / m_eff;
    for (i = 0; i < n; ++i) a[i + 1] = p[i] * a[0] + q[i];
    return 0;
}

/* The cart force realising the cart acceleration u (the cart row after the links' rows). */
static REAL SFX(cart_force)(const SFX(chain) *ch, const REAL *x, REAL u, int *status)
{
    REAL acc[TP_MAXN], Mll[TP_MAXN][TP_MAXN], M0[TP_MAXN], b[TP_MAXN];
    int i, n = ch->n;
    const REAL *th = x + 1, *w = x + n + 2;
    REAL v0 = x[n + 1], F = ch->m_total * u + ch->d0 * v0;
    *status = SFX(link_acc)(ch, th, w, u, acc);
    SFX(chain_terms)(ch, th, w, Mll, M0, b);
    for (i = 0; i < n; ++i) F += M0[i] * acc[i] + ch->k[i] * SIN(th[i]) * w[i] * w[i];
    if (ch->c0 != R(0.0)) F += ch->c0 * TANH(v0 / ch->v_eps);
    return F;
}
#endif /* TP_FORCE_FUNCTIONS */
