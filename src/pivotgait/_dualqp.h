/* A dense dual active-set QP solver for the SQP's factored QPs (see _dualqp.c). */
#ifndef PIVOTGAIT_DUALQP_H
#define PIVOTGAIT_DUALQP_H

/* Row flags, the same bits as DAQP's sense array (so that warm starts carry over). */
#define DQP_ACTIVE 1
#define DQP_LOWER 2
#define DQP_IMMUTABLE 4
#define DQP_SOFT 8

/* Exit flags (DAQP's numbering). */
#define DQP_OPTIMAL 1
#define DQP_SOFT_OPTIMAL 2
#define DQP_INFEASIBLE (-1)
#define DQP_ITERATION_LIMIT (-4)
#define DQP_NO_MEMORY (-100)

int dqp_solve(int n, int m, const double *M, const double *f, const double *bu, const double *bl,
              const int *sense, double rho_soft, double primal_tol, int max_iter, double *y, double *lam,
              int *iterations);

/* the same QP with M given by columns: M[i][k] = Mt[k ld + i] (ld >= m) */
int dqp_solve_cols(int n, int m, const double *Mt, int ld, const double *f, const double *bu, const double *bl,
                   const int *sense, double rho_soft, double primal_tol, int max_iter, double *y, double *lam,
                   int *iterations);

/* Work space for QPs that share their rows M (the QPs of one SQP iteration): the rows are scaled
 * and transposed by the first solve after rows_ready is set to 0, and the memory is allocated once
 * (for up to n + m working rows). */
typedef struct {
    int n, m, cap;
    int rows_ready; /* 0: M changed since the last solve */
    double *mem;
    int *imem;
} DqpWork;

int dqp_work_init(DqpWork *w, int n, int m); /* 0 or DQP_NO_MEMORY */
void dqp_work_free(DqpWork *w);
int dqp_work_solve_cols(DqpWork *w, const double *Mt, int ld, const double *f, const double *bu, const double *bl,
                        const int *sense, double rho_soft, double primal_tol, int max_iter, double *y, double *lam,
                        int *iterations);

#endif
