/*
 * A dense dual active-set QP solver (Goldfarb and Idnani's dual method) for the QPs of the SQP,
 * which solvers/sqp.py hands over factored (H = L L', y = L' d):
 *
 *     min 1/2 y'y + f'y   s.t.   bl <= M y <= bu   (row by row; rows flagged as in DAQP)
 *
 * - Rows are scaled to unit norm; the working set W is kept with the Cholesky factor R of its
 *   Gram matrix N_W N_W' (added by a column, removed by Givens rotations).
 * - Start: the equality rows, then the warm rows (DQP_ACTIVE, side by DQP_LOWER), skipping rows
 *   that depend on those already in, each by its new Cholesky pivot (dqp_pivot); then every
 *   inequality row with a negative multiplier is dropped, in rounds, until the working set is
 *   dual feasible (dropping only the most negative one a round was measured 1 % slower).
 * - Iteration: the most violated row p (scaled violation > primal_tol) enters, by partial steps
 *   that drop a blocking row when one of W's multipliers reaches zero; no blocking row and no
 *   primal progress (p depends on W) proves the QP infeasible.
 * - Soft rows (DQP_SOFT) get a slack s each with the penalty s^2 / (2 rho_soft) on the scaled
 *   row (DAQP's formulation, so that its elastic steps carry over): a variable t = s / sqrt(rho)
 *   with unit weight, which is kept implicit. At the optimum t is nonzero only on a working
 *   row j, where t_j = sqrt(rho) sg_j u_j; so the Gram matrix gains rho on a soft row's diagonal,
 *   a soft working row's value is a_j'y - rho sg_j u_j, and everything else works in y alone.
 * - Output: y, and the multipliers lam of the original (unscaled) rows, positive for an active
 *   upper bound and negative for an active lower one (DAQP's convention).
 *
 * tests/test_kernels.py checks solutions, multipliers and flags against DAQP on random QPs.
 * Cost per iteration: one pass over M (the violations) and O(|W| n) for the projection; the
 * hot loops are compiled for AVX2 as well, chosen at run time.
 */
#include "_dualqp.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define DQP_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#define DQP_REASSOC __attribute__((optimize("associative-math", "no-signed-zeros", "no-trapping-math")))
#else
#define DQP_CLONES
#define DQP_REASSOC
#endif

#define DQP_DEPENDENT 1e-10 /* squared norm of a row's part outside span(W): below = dependent */
#define DQP_BLOCKING 1e-12  /* a multiplier direction below this does not block */

typedef struct {
    int n, m;        /* variables, rows */
    int cap;         /* largest working set: n plus the soft rows */
    double rho;      /* soft rows' slack weight */
    double *A;       /* m x n scaled rows, row-major */
    double *At;      /* the same, column-major (n x m), for the violations */
    double *nrm;     /* row norms */
    double *bu, *bl; /* scaled bounds, +-INFINITY when absent */
    double *x;       /* y, n */
    double *fN;      /* f, n */
    double *R;       /* Cholesky factor of the Gram matrix, column j at R + j cap, rows 0..j */
    double *u;       /* multipliers of the scaled working rows */
    double *g, *w, *r, *z, *v;
    int *W;  /* working rows (2 cap: the second half is scratch) */
    int *sg; /* +1: upper bound active, -1: lower (2 cap, likewise) */
    int *eq; /* row is an equality */
    int *soft;
    int *inW;
    int nw;
} Dqp;

DQP_CLONES DQP_REASSOC static double dqp_dot(const double *a, const double *b, int n) {
    double s = 0.0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

/* v = A x over all rows, four columns of At at a time */
DQP_CLONES static void dqp_rows_times_x(const Dqp *q) {
    const int m = q->m, N = q->n;
    double *v = q->v;
    for (int i = 0; i < m; i++) v[i] = 0.0;
    int k = 0;
    for (; k + 4 <= N; k += 4) {
        const double *c0 = q->At + (size_t)k * m, *c1 = c0 + m, *c2 = c1 + m, *c3 = c2 + m;
        const double x0 = q->x[k], x1 = q->x[k + 1], x2 = q->x[k + 2], x3 = q->x[k + 3];
        for (int i = 0; i < m; i++) v[i] += x0 * c0[i] + x1 * c1[i] + x2 * c2[i] + x3 * c3[i];
    }
    for (; k < N; k++) {
        const double *c = q->At + (size_t)k * m;
        const double xk = q->x[k];
        for (int i = 0; i < m; i++) v[i] += xk * c[i];
    }
}

/* For row p (side sgn): g = N_W n, w = R^-T g, r = R^-1 w (= G^-1 N_W n) and, when asked, z =
 * n - N_W' r (the part of n outside span(N_W)): its y part in q->z, |z|^2 (slacks included)
 * returned (else 0). */
/* g = N_W a (side sgn) and w = R^-T g: one vectorised dot a row (four rows at a time in one pass
 * over a came out slower: the compiler vectorises across the four sums, with shuffles) */
DQP_CLONES static void dqp_gw(Dqp *q, const double *a, int sgn) {
    const int nw = q->nw, n = q->n, cap = q->cap;
    for (int j = 0; j < nw; j++) q->g[j] = (double)(sgn * q->sg[j]) * dqp_dot(q->A + (size_t)q->W[j] * n, a, n);
    for (int j = 0; j < nw; j++) {
        const double *Rj = q->R + (size_t)j * cap;
        q->w[j] = (q->g[j] - dqp_dot(Rj, q->w, j)) / Rj[j];
    }
}

DQP_CLONES static double dqp_project(Dqp *q, int p, int sgn, int want_z) {
    const int nw = q->nw, n = q->n, cap = q->cap;
    const double *a = q->A + (size_t)p * n;
    dqp_gw(q, a, sgn);
    double *t = q->r;
    for (int j = 0; j < nw; j++) t[j] = q->w[j];
    for (int j = nw - 1; j >= 0; j--) { /* back substitution by columns */
        const double *Rj = q->R + (size_t)j * cap;
        const double rj = t[j] / Rj[j];
        t[j] = rj;
        for (int i = 0; i < j; i++) t[i] -= Rj[i] * rj;
    }
    if (!want_z) return 0.0;
    for (int k = 0; k < n; k++) q->z[k] = sgn * a[k];
    double slack = q->soft[p] ? q->rho : 0.0; /* |z|^2 of the implicit slack parts */
    for (int j = 0; j < nw; j++)
        if (q->soft[q->W[j]]) slack += q->rho * q->r[j] * q->r[j];
    int j = 0;
    for (; j + 4 <= nw; j += 4) { /* z -= N_W' (sg r), four rows at a time (one pass over z) */
        const double *a0 = q->A + (size_t)q->W[j] * n, *a1 = q->A + (size_t)q->W[j + 1] * n;
        const double *a2 = q->A + (size_t)q->W[j + 2] * n, *a3 = q->A + (size_t)q->W[j + 3] * n;
        const double c0 = q->sg[j] * q->r[j], c1 = q->sg[j + 1] * q->r[j + 1];
        const double c2 = q->sg[j + 2] * q->r[j + 2], c3 = q->sg[j + 3] * q->r[j + 3];
        for (int k = 0; k < n; k++) q->z[k] -= c0 * a0[k] + c1 * a1[k] + c2 * a2[k] + c3 * a3[k];
    }
    for (; j < nw; j++) {
        const double *aj = q->A + (size_t)q->W[j] * n;
        const double c = q->sg[j] * q->r[j];
        for (int k = 0; k < n; k++) q->z[k] -= c * aj[k];
    }
    return dqp_dot(q->z, q->z, n) + slack;
}

/* For row p (side sgn): g = N_W n and w = R^-T g only, and returned the new pivot squared of the
 * Gram factor, |n|^2 (+ rho for a soft row) - |w|^2 (= |z|^2 of dqp_project, slacks included):
 * all that appending p needs, without r and z (the warm start appends a row at a time) */
DQP_CLONES static double dqp_pivot(Dqp *q, int p, int sgn) {
    const int n = q->n;
    const double *a = q->A + (size_t)p * n;
    dqp_gw(q, a, sgn);
    return dqp_dot(a, a, n) + (q->soft[p] ? q->rho : 0.0) - dqp_dot(q->w, q->w, q->nw);
}

/* W += row p (side sgn), with w from dqp_project and zz = |z|^2 its new pivot squared */
static void dqp_append(Dqp *q, int p, int sgn, double zz) {
    const int j = q->nw;
    double *Rj = q->R + (size_t)j * q->cap;
    for (int i = 0; i < j; i++) Rj[i] = q->w[i];
    Rj[j] = sqrt(zz);
    q->W[j] = p;
    q->sg[j] = sgn;
    q->inW[p] = 1;
    q->nw++;
}

/* W -= slot k: the later columns shift left, Givens rotations restore the triangle */
static void dqp_drop(Dqp *q, int k) {
    const int cap = q->cap;
    q->inW[q->W[k]] = 0;
    for (int j = k; j < q->nw - 1; j++) {
        memcpy(q->R + (size_t)j * cap, q->R + (size_t)(j + 1) * cap, sizeof(double) * (size_t)(j + 2));
        q->W[j] = q->W[j + 1];
        q->sg[j] = q->sg[j + 1];
        q->u[j] = q->u[j + 1];
    }
    q->nw--;
    for (int j = k; j < q->nw; j++) {
        double *Rj = q->R + (size_t)j * cap;
        const double a = Rj[j], b = Rj[j + 1], h = hypot(a, b);
        const double c = a / h, s = b / h;
        Rj[j] = h;
        Rj[j + 1] = 0.0;
        for (int i = j + 1; i < q->nw; i++) {
            double *Ri = q->R + (size_t)i * cap;
            const double t1 = Ri[j], t2 = Ri[j + 1];
            Ri[j] = c * t1 + s * t2;
            Ri[j + 1] = -s * t1 + c * t2;
        }
    }
}

/* R afresh from the working rows (the updates' rounding errors grow where soft rows make the
 * Gram matrix ill-conditioned); a row found dependent on those before it leaves W */
static void dqp_refactor(Dqp *q) {
    const int nw = q->nw;
    int *rows = q->W + q->cap, *sides = q->sg + q->cap; /* the scratch halves of W and sg */
    for (int j = 0; j < nw; j++) rows[j] = q->W[j], sides[j] = q->sg[j];
    for (int j = 0; j < nw; j++) q->inW[rows[j]] = 0;
    q->nw = 0;
    for (int j = 0; j < nw; j++) {
        const double zz = dqp_project(q, rows[j], sides[j], 1);
        if (zz < DQP_DEPENDENT) continue;
        dqp_append(q, rows[j], sides[j], zz);
    }
}

/* the working set's multipliers from its KKT system: u = -G^-1 (b_W + N_W f) */
static void dqp_multipliers(Dqp *q) {
    const int nw = q->nw, n = q->n, cap = q->cap;
    for (int j = 0; j < nw; j++) {
        const int p = q->W[j];
        const double b = q->sg[j] > 0 ? q->bu[p] : -q->bl[p];
        q->g[j] = -(b + q->sg[j] * dqp_dot(q->A + (size_t)p * n, q->fN, n));
    }
    for (int j = 0; j < nw; j++) {
        const double *Rj = q->R + (size_t)j * cap;
        q->w[j] = (q->g[j] - dqp_dot(Rj, q->w, j)) / Rj[j];
    }
    for (int j = 0; j < nw; j++) q->u[j] = q->w[j];
    for (int j = nw - 1; j >= 0; j--) {
        const double *Rj = q->R + (size_t)j * cap;
        const double uj = q->u[j] / Rj[j];
        q->u[j] = uj;
        for (int i = 0; i < j; i++) q->u[i] -= Rj[i] * uj;
    }
}

/* whether x lies on the working rows' bounds (to primal_tol): the updates' rounding drifts */
static int dqp_working_rows_met(const Dqp *q, double tol) {
    for (int j = 0; j < q->nw; j++) {
        const int p = q->W[j];
        const double b = q->sg[j] > 0 ? q->bu[p] : q->bl[p];
        const double val = q->v[p] - (q->soft[p] ? q->rho * q->sg[j] * q->u[j] : 0.0);
        if (fabs(val - b) > tol) return 0;
    }
    return 1;
}

/* the multipliers afresh; while an inequality's is negative, the most negative row leaves W */
static void dqp_dual_feasible(Dqp *q) {
    for (;;) {
        dqp_multipliers(q);
        int dropped = 0;
        for (int j = q->nw - 1; j >= 0; j--) /* every negative one at once, from the back */
            if (!q->eq[q->W[j]] && q->u[j] < -DQP_BLOCKING) {
                dqp_drop(q, j);
                dropped++;
            }
        if (!dropped) return;
    }
}

/* x = -f - N_W' u */
static void dqp_primal(Dqp *q) {
    const int N = q->n;
    for (int k = 0; k < N; k++) q->x[k] = -q->fN[k];
    for (int j = 0; j < q->nw; j++) {
        const double *a = q->A + (size_t)q->W[j] * N;
        const double c = q->sg[j] * q->u[j];
        for (int k = 0; k < N; k++) q->x[k] -= c * a[k];
    }
}

/* the scaled rows from M, given by rows (Mt == NULL: M row-major, m x n) or by columns (Mt,
 * column k at Mt + k ld, as the transform leaves it) */
DQP_CLONES static void dqp_rows_from(Dqp *q, const double *M, const double *Mt, int ld) {
    const int n = q->n, m = q->m;
    if (!Mt) {
        for (int i = 0; i < m; i++) {
            const double *a = M + (size_t)i * n;
            double *ai = q->A + (size_t)i * n;
            double s = sqrt(dqp_dot(a, a, n));
            if (!(s > 1e-14)) s = 1.0; /* a zero row stays zero: its bounds decide alone */
            q->nrm[i] = s;
            const double inv = 1.0 / s;
            for (int k = 0; k < n; k++) ai[k] = a[k] * inv;
        }
        for (int i = 0; i < m; i++)
            for (int k = 0; k < n; k++) q->At[(size_t)k * m + i] = q->A[(size_t)i * n + k];
        return;
    }
    double *ss = q->v; /* scratch: the rows' squared norms */
    for (int i = 0; i < m; i++) ss[i] = 0.0;
    for (int k = 0; k < n; k++) {
        const double *c = Mt + (size_t)k * ld;
        for (int i = 0; i < m; i++) ss[i] += c[i] * c[i];
    }
    for (int i = 0; i < m; i++) {
        const double s = sqrt(ss[i]);
        q->nrm[i] = s > 1e-14 ? s : 1.0;
        ss[i] = 1.0 / q->nrm[i];
    }
    for (int k = 0; k < n; k++) {
        const double *c = Mt + (size_t)k * ld;
        double *ck = q->At + (size_t)k * m;
        for (int i = 0; i < m; i++) ck[i] = c[i] * ss[i];
    }
    for (int k = 0; k < n; k++)
        for (int i = 0; i < m; i++) q->A[(size_t)i * n + k] = q->At[(size_t)k * m + i];
}

static int dqp_run(int n, int m, const double *M, const double *Mt, int ld, const double *f, const double *bu,
                   const double *bl, const int *sense, double rho_soft, double primal_tol, int max_iter, double *y,
                   double *lam, int *iterations);

int dqp_solve(int n, int m, const double *M, const double *f, const double *bu, const double *bl,
              const int *sense, double rho_soft, double primal_tol, int max_iter, double *y, double *lam,
              int *iterations) {
    return dqp_run(n, m, M, NULL, 0, f, bu, bl, sense, rho_soft, primal_tol, max_iter, y, lam, iterations);
}

int dqp_solve_cols(int n, int m, const double *Mt, int ld, const double *f, const double *bu, const double *bl,
                   const int *sense, double rho_soft, double primal_tol, int max_iter, double *y, double *lam,
                   int *iterations) {
    return dqp_run(n, m, NULL, Mt, ld, f, bu, bl, sense, rho_soft, primal_tol, max_iter, y, lam, iterations);
}

/* q's arrays in mem (doubles) and imem (ints), sized for at most cap working rows */
static void dqp_bind(Dqp *q, double *mem, int *imem, int n, int m, int cap) {
    q->n = n;
    q->m = m;
    double *pp = mem;
    q->A = pp, pp += (size_t)m * n;
    q->At = pp, pp += (size_t)m * n;
    q->nrm = pp, pp += m;
    q->bu = pp, pp += m;
    q->bl = pp, pp += m;
    q->v = pp, pp += m;
    q->x = pp, pp += n;
    q->fN = pp, pp += n;
    q->z = pp, pp += n;
    q->R = pp, pp += (size_t)cap * cap;
    q->u = pp, pp += cap;
    q->g = pp, pp += cap;
    q->w = pp, pp += cap;
    q->r = pp, pp += cap;
    q->eq = imem;
    q->soft = imem + m;
    q->inW = imem + 2 * (size_t)m;
    q->W = imem + 3 * (size_t)m;
    q->sg = q->W + 2 * (size_t)cap;
}

static size_t dqp_doubles(int n, int m, int cap) {
    return 2 * (size_t)m * n + 4 * (size_t)m + 3 * (size_t)n + (size_t)cap * cap + 5 * (size_t)cap + 1;
}

static size_t dqp_ints(int m, int cap) { return 3 * (size_t)m + 4 * (size_t)cap + 1; }

static int dqp_core(Dqp *q, int rows_ready, const double *M, const double *Mt, int ld, const double *f,
                    const double *bu, const double *bl, const int *sense, double rho_soft, double primal_tol,
                    int max_iter, double *y, double *lam, int *iterations);

static int dqp_run(int n, int m, const double *M, const double *Mt, int ld, const double *f, const double *bu,
                   const double *bl, const int *sense, double rho_soft, double primal_tol, int max_iter, double *y,
                   double *lam, int *iterations) {
    int nsoft = 0;
    for (int i = 0; i < m; i++) nsoft += (sense[i] & DQP_SOFT) ? 1 : 0;
    const int cap = n + nsoft > 0 ? n + nsoft : 1;
    double *mem = (double *)malloc(dqp_doubles(n, m, cap) * sizeof(double));
    int *imem = (int *)malloc(dqp_ints(m, cap) * sizeof(int));
    if (!mem || !imem) {
        free(mem);
        free(imem);
        return DQP_NO_MEMORY;
    }
    Dqp Q;
    dqp_bind(&Q, mem, imem, n, m, cap);
    const int flag = dqp_core(&Q, 0, M, Mt, ld, f, bu, bl, sense, rho_soft, primal_tol, max_iter, y, lam, iterations);
    free(mem);
    free(imem);
    return flag;
}

int dqp_work_init(DqpWork *w, int n, int m) {
    w->n = n, w->m = m, w->cap = n + m > 0 ? n + m : 1, w->rows_ready = 0;
    w->mem = (double *)malloc(dqp_doubles(n, m, w->cap) * sizeof(double));
    w->imem = (int *)malloc(dqp_ints(m, w->cap) * sizeof(int));
    if (!w->mem || !w->imem) {
        dqp_work_free(w);
        return DQP_NO_MEMORY;
    }
    return 0;
}

void dqp_work_free(DqpWork *w) {
    free(w->mem);
    free(w->imem);
    w->mem = NULL, w->imem = NULL;
}

int dqp_work_solve_cols(DqpWork *w, const double *Mt, int ld, const double *f, const double *bu, const double *bl,
                        const int *sense, double rho_soft, double primal_tol, int max_iter, double *y, double *lam,
                        int *iterations) {
    Dqp Q;
    dqp_bind(&Q, w->mem, w->imem, w->n, w->m, w->cap);
    const int flag = dqp_core(&Q, w->rows_ready, NULL, Mt, ld, f, bu, bl, sense, rho_soft, primal_tol, max_iter, y,
                              lam, iterations);
    w->rows_ready = 1;
    return flag;
}

static int dqp_core(Dqp *q, int rows_ready, const double *M, const double *Mt, int ld, const double *f,
                    const double *bu, const double *bl, const int *sense, double rho_soft, double primal_tol,
                    int max_iter, double *y, double *lam, int *iterations) {
    const int n = q->n, m = q->m;
    int nsoft = 0;
    for (int i = 0; i < m; i++) nsoft += (sense[i] & DQP_SOFT) ? 1 : 0;
    q->cap = n + nsoft > 0 ? n + nsoft : 1;
    q->rho = rho_soft;
    q->nw = 0;
    memset(q->inW, 0, (size_t)m * sizeof(int));
    if (!rows_ready) dqp_rows_from(q, M, Mt, ld);
    for (int i = 0; i < m; i++) {
        const double s = q->nrm[i];
        q->bu[i] = bu[i] >= 1e29 ? INFINITY : bu[i] / s;
        q->bl[i] = bl[i] <= -1e29 ? -INFINITY : bl[i] / s;
        q->eq[i] = (sense[i] & DQP_IMMUTABLE) && (sense[i] & DQP_ACTIVE);
        q->soft[i] = (sense[i] & DQP_SOFT) != 0;
    }
    for (int k = 0; k < n; k++) q->fN[k] = f[k];

    /* the starting working set: equalities first, then the warm rows */
    for (int pass = 0; pass < 2; pass++) {
        for (int i = 0; i < m && q->nw < q->cap; i++) {
            const int warm = !q->eq[i] && (sense[i] & DQP_ACTIVE);
            if (!(pass == 0 ? q->eq[i] : warm)) continue;
            const int sgn = (warm && (sense[i] & DQP_LOWER)) ? -1 : 1;
            if (warm && !isfinite(sgn > 0 ? q->bu[i] : q->bl[i])) continue;
            const double zz = dqp_pivot(q, i, sgn);
            if (zz < DQP_DEPENDENT) continue;
            dqp_append(q, i, sgn, zz);
        }
    }
    dqp_dual_feasible(q);
    dqp_primal(q);

    int flag = DQP_OPTIMAL, it = 0, refined = 0, fresh = 0;
    for (;;) {
        dqp_rows_times_x(q);
        int p = -1, sgn = 0;
        double worst = primal_tol;
        for (int i = 0; i < m; i++) { /* a row out of W has no slack: its value is a'y */
            const double eu = q->v[i] - q->bu[i], el = q->bl[i] - q->v[i];
            const double e = q->inW[i] ? -INFINITY : (eu >= el ? eu : el);
            if (e > worst) worst = e, p = i;
        }
        if (p >= 0) sgn = q->v[p] - q->bu[p] >= q->bl[p] - q->v[p] ? 1 : -1;
        if (p < 0) {
            if (refined >= 2 || dqp_working_rows_met(q, primal_tol)) break; /* primal feasible: optimal */
            /* x has drifted off a working row (soft rows make the Gram matrix ill-conditioned):
             * R, the multipliers (dual feasible) and x afresh from the working rows, and look
             * again (twice at most: on the SQP's QPs the drift is harmless, and more rounds
             * could cycle) */
            refined++;
            dqp_refactor(q);
            dqp_dual_feasible(q);
            dqp_primal(q);
            continue;
        }
        const double *ap = q->A + (size_t)p * n;
        const double bp = sgn > 0 ? q->bu[p] : -q->bl[p];
        const double own = q->soft[p] ? q->rho : 0.0; /* p's slack: its value drops by rho up */
        double up = 0.0;
        for (;;) { /* partial steps until p enters */
            if (++it > max_iter) {
                flag = DQP_ITERATION_LIMIT;
                goto out;
            }
            const double zz = dqp_project(q, p, sgn, 1);
            const double sp = sgn * dqp_dot(ap, q->x, n) - own * up - bp;
            /* p outside span(W) moves x toward it; a full W spans everything */
            const double t_primal = (q->nw < q->cap && zz > DQP_DEPENDENT * 1e-2) ? sp / zz : INFINITY;
            double t_dual = INFINITY;
            int kb = -1;
            for (int j = 0; j < q->nw; j++) {
                if (q->eq[q->W[j]] || q->r[j] <= DQP_BLOCKING) continue;
                const double tj = q->u[j] / q->r[j];
                if (tj < t_dual) t_dual = tj, kb = j;
            }
            const double t = t_primal < t_dual ? t_primal : t_dual;
            if (!isfinite(t)) {
                if (fresh || nsoft == 0) {
                    flag = DQP_INFEASIBLE; /* proved with a fresh factor: no row can give way */
                    goto out;
                }
                /* the proof is rounding-sensitive where soft rows make the Gram matrix
                 * ill-conditioned: once per solve, go on from a fresh factor and multipliers */
                fresh = 1;
                dqp_refactor(q);
                dqp_dual_feasible(q);
                dqp_primal(q);
                break;
            }
            for (int k = 0; k < n; k++) q->x[k] -= t * q->z[k];
            for (int j = 0; j < q->nw; j++) q->u[j] -= t * q->r[j];
            up += t;
            if (t_primal <= t_dual) {
                dqp_append(q, p, sgn, zz);
                q->u[q->nw - 1] = up;
                break;
            }
            q->u[kb] = 0.0;
            dqp_drop(q, kb);
        }
    }
out:
    for (int k = 0; k < n; k++) y[k] = q->x[k];
    for (int i = 0; i < m; i++) lam[i] = 0.0;
    for (int j = 0; j < q->nw; j++) {
        const int p = q->W[j];
        lam[p] = q->sg[j] * q->u[j] / q->nrm[p];
        /* a soft row gave way: its slack rho u is beyond the tolerance */
        if (flag == DQP_OPTIMAL && q->soft[p] && fabs(q->rho * q->u[j]) > primal_tol) flag = DQP_SOFT_OPTIMAL;
    }
    *iterations = it;
    return flag;
}
