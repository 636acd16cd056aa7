/* tripend-pin's native engine: the planar chain on a cart in closed form and DOP853 on it,
 * in double and in x87 extended (long double) precision.  Built at run time by
 * tripend_pin.native.build and called through ctypes by tripend_pin.native.engine;
 * every function checks its sizes and returns a status instead of failing. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define TP_MAXN 16          /* links */
#define TP_MAXK 256         /* series terms and series parameters */
#define TP_MAXY_DENSE 1024  /* states whose dense output lives on the stack */
#define TP_LINKS 0
#define TP_FULL 1
#define TP_VARIATIONAL 2

typedef struct {
    int K;                  /* terms */
    const double *omega;    /* (K,) angular frequencies [rad/s] */
    const double *amp;      /* (K,) acceleration amplitudes [m/s^2] */
    int sine;               /* 1: sin, 0: cos */
    int k;                  /* parameters */
    const double *G;        /* (K, k) d amp / d p, row-major (TP_VARIATIONAL only) */
} tp_series;

/* ---- double */
#define REAL double
#define SFX(name) name##_d
#define R(x) x
#define SIN sin
#define COS cos
#define TANH tanh
#define SQRT sqrt
#define FABS fabs
#define POW pow
#define NEXTAFTER nextafter
#define TP_HUGE HUGE_VAL
#define TP_FORCE_FUNCTIONS
#include "chain_core.inc"
#include "dop853.inc"
#undef REAL
#undef SFX
#undef R
#undef SIN
#undef COS
#undef TANH
#undef SQRT
#undef FABS
#undef POW
#undef NEXTAFTER
#undef TP_HUGE
#undef TP_FORCE_FUNCTIONS

/* ---- long double (x87 extended on x86-64; the same as double where the platform has no wider type) */
#define REAL long double
#define SFX(name) name##_x
#define R(x) x##L
#define SIN sinl
#define COS cosl
#define TANH tanhl
#define SQRT sqrtl
#define FABS fabsl
#define POW powl
#define NEXTAFTER nextafterl
#define TP_HUGE HUGE_VALL
#include "chain_core.inc"
#include "dop853.inc"

/* ---- the exported functions (double in, double out) */

int tp_version(void) { return 1; }

int tp_limits(int *out) { out[0] = TP_MAXN; out[1] = TP_MAXK; return 0; }

int tp_mantissa_bits(void) { return LDBL_MANT_DIG; }  /* 64 on x86-64, 113 on aarch64 Linux, 53 on macOS arm64 */

int tp_link_acc(const double *P, const double *th, const double *w, double u, double *acc)
{
    chain_d ch;
    if (chain_load_d(P, &ch)) return -4;
    return link_acc_d(&ch, th, w, u, acc);
}

int tp_link_jac(const double *P, const double *th, const double *w, double u, double *acc, double *J, double *du)
{
    chain_d ch;
    if (chain_load_d(P, &ch)) return -4;
    return link_jac_d(&ch, th, w, u, acc, J, du);
}

int tp_forward_force(const double *P, const double *x, double F, double *a)
{
    chain_d ch;
    if (chain_load_d(P, &ch)) return -4;
    return forward_force_d(&ch, x, F, a);
}

int tp_cart_force(const double *P, const double *x, double u, double *F)
{
    chain_d ch;
    int status;
    if (chain_load_d(P, &ch)) return -4;
    *F = cart_force_d(&ch, x, u, &status);
    return status;
}

/* See dop853.inc.  extended: 1 integrates in long double.  Returns its status, -4 for bad sizes. */
int tp_integrate(const double *P, int K, const double *omega, const double *amp, int sine, int k, const double *G,
                 int mode, int extended, double t0, double t1, const double *y0, double rtol, double atol,
                 const double *t_eval, int n_eval, double *y_eval, double *y_end, double blowup, long *stats)
{
    tp_series s;
    int n, ny;
    if (K < 0 || K > TP_MAXK || k < 0 || k > TP_MAXK || (mode == TP_VARIATIONAL && G == NULL && k > 0)) return -4;
    s.K = K; s.omega = omega; s.amp = amp; s.sine = sine; s.k = k; s.G = G;
    n = (int)P[0];
    if (n < 1 || n > TP_MAXN) return -4;
    ny = mode == TP_LINKS ? 2 * n : mode == TP_FULL ? 2 * n + 2 : mode == TP_VARIATIONAL ? 2 * n + 2 * n * (2 * n + k) : -1;
    if (ny < 0) return -4;
    if (extended) {
        problem_x pb;
        if (chain_load_x(P, &pb.ch)) return -4;
        pb.s = &s; pb.mode = mode;
        return integrate_x(&pb, ny, t0, t1, y0, rtol, atol, t_eval, n_eval, y_eval, y_end, blowup, stats);
    } else {
        problem_d pb;
        if (chain_load_d(P, &pb.ch)) return -4;
        pb.s = &s; pb.mode = mode;
        return integrate_d(&pb, ny, t0, t1, y0, rtol, atol, t_eval, n_eval, y_eval, y_end, blowup, stats);
    }
}

/* Link accelerations at m states (Y: m x 2n rows [th, w]; U: m), optionally with the Jacobians
 * J (m x n x 2n) and du (m x n); the first failing row's index + 1 as a negative status. */
int tp_link_batch(const double *P, int m, const double *Y, const double *U, double *acc, double *J, double *du)
{
    chain_d ch;
    int r, n, first = 0;
    if (chain_load_d(P, &ch)) return -4;
    n = ch.n;
    for (r = 0; r < m; ++r) {
        const double *y = Y + (size_t)r * 2 * n;
        int status = J ? link_jac_d(&ch, y, y + n, U[r], acc + (size_t)r * n, J + (size_t)r * n * 2 * n,
                                    du + (size_t)r * n)
                       : link_acc_d(&ch, y, y + n, U[r], acc + (size_t)r * n);
        if (status && !first) first = -(r + 1);  /* that row is NaN; the others are computed */
    }
    return first;
}
#include "plant.inc"
