/* Hairer and Wanner's own Fortran DOPRI5 / DOP853 on the harness's problems
 * (bench-anchors/c/problems.h), to set dynlab's step counts beside the original codes.
 * bench/hairer/run.sh builds it (one executable per method: both .f files define HINIT).
 *
 * Two parameter sets per method:
 *   fortran_<m>              Hairer's defaults: WORK and IWORK zero except IWORK(1) = 10^7
 *                            (the harness's nsteps) and IWORK(3) = -1 (no messages).
 *   fortran_<m>_scipyparams  what scipy.integrate.ode(...).set_integrator(m, rtol=tol,
 *                            atol=tol, nsteps=10**7) writes into WORK: safety, dfactor,
 *                            ifactor, beta = 0.9, 0.2, 10, 0 (dopri5); 0.9, 0.3, 6, 0 (dop853).
 * ITOL = 0 (scalar rtol = atol = tol), IOUT = 0 (no dense output).
 *
 * Output, one row per run:
 *   problem,solver,rtol,nfcn,nstep,naccpt,nrejct,idid,y (space-separated %.17g)
 */
#include "problems.h"

typedef void (*fcn_t)(int *n, double *x, double *y, double *f, double *rpar, int *ipar);
typedef void (*solout_t)(void);

#if defined(METHOD_DOPRI5)
extern void dopri5_(int *n, fcn_t fcn, double *x, double *y, double *xend, double *rtol,
                    double *atol, int *itol, solout_t solout, int *iout, double *work,
                    int *lwork, int *iwork, int *liwork, double *rpar, int *ipar, int *idid);
#define SOLVER dopri5_
#define MNAME "dopri5"
#define LW(n) (8 * (n) + 21)
static const double SCIPY_SAFETY = 0.9, SCIPY_DFACTOR = 0.2, SCIPY_IFACTOR = 10.0, SCIPY_BETA = 0.0;
#elif defined(METHOD_DOP853)
extern void dop853_(int *n, fcn_t fcn, double *x, double *y, double *xend, double *rtol,
                    double *atol, int *itol, solout_t solout, int *iout, double *work,
                    int *lwork, int *iwork, int *liwork, double *rpar, int *ipar, int *idid);
#define SOLVER dop853_
#define MNAME "dop853"
#define LW(n) (11 * (n) + 21)
static const double SCIPY_SAFETY = 0.9, SCIPY_DFACTOR = 0.3, SCIPY_IFACTOR = 6.0, SCIPY_BETA = 0.0;
#else
#error "define METHOD_DOPRI5 or METHOD_DOP853"
#endif

/* IPAR(1) = problem index */
static void fcn(int *n, double *x, double *y, double *f, double *rpar, int *ipar)
{
    (void)n;
    (void)rpar;
    PROBLEMS[ipar[0]].f(*x, y, f);
}

static void solout_dummy(void) {}

int main(void)
{
    for (int p = 0; p < 3; p++) {
        const problem_t *pr = &PROBLEMS[p];
        for (int set = 0; set < 2; set++) {
            for (int k = 0; k < NTOL; k++) {
                double tol = TOLS[k];
                int n = pr->dim;
                double x = 0.0, xend = pr->t_end, rtol = tol, atol = tol;
                double y[28];
                memcpy(y, pr->y0, sizeof(double) * (size_t)n);
                int itol = 0, iout = 0, idid = 0;
                int lwork = LW(n), liwork = 21;
                double work[11 * 28 + 21];
                int iwork[21];
                memset(work, 0, sizeof work);
                memset(iwork, 0, sizeof iwork);
                iwork[0] = 10000000; /* IWORK(1) NMAX = nsteps */
                iwork[2] = -1;       /* IWORK(3) no messages */
                if (set == 1) {
                    work[1] = SCIPY_SAFETY;  /* WORK(2) */
                    work[2] = SCIPY_DFACTOR; /* WORK(3) = FAC1 */
                    work[3] = SCIPY_IFACTOR; /* WORK(4) = FAC2 */
                    work[4] = SCIPY_BETA;    /* WORK(5); 0 means "code default" */
                    work[5] = 0.0;           /* WORK(6) max_step */
                    work[6] = 0.0;           /* WORK(7) first_step */
                }
                double rpar[1] = {0.0};
                int ipar[1] = {p};
                SOLVER(&n, fcn, &x, y, &xend, &rtol, &atol, &itol, solout_dummy, &iout, work,
                       &lwork, iwork, &liwork, rpar, ipar, &idid);
                if (idid != 1 || fabs(x - xend) > 1e-12)
                    fprintf(stderr, "WARNING %s %s tol=%g idid=%d x=%.17g\n", pr->name, MNAME,
                            tol, idid, x);
                printf("%s,fortran_%s%s,%.0e,%d,%d,%d,%d,%d,", pr->name, MNAME,
                       set ? "_scipyparams" : "", tol, iwork[16], iwork[17], iwork[18], iwork[19],
                       idid);
                for (int i = 0; i < n; i++) printf(i ? " %.17g" : "%.17g", y[i]);
                printf("\n");
            }
        }
    }
    return 0;
}
