/* kanechain runtime: dense LU factorization with partial pivoting, real and
 * complex, for the implicit integrator's Newton matrices (radau5 in integrator.c).
 *
 * Why here and not LAPACK: the run-time install is NumPy, Matplotlib, tqdm,
 * Zarr and Dask only (SciPy is the optional `modes` extra), and the loop runs
 * in C without the GIL, so it cannot call NumPy's LAPACK per step.  The
 * matrices are small (9 + n_total after the kinematic rows are eliminated)
 * and factored a few thousand times a run; plain Doolittle with row
 * pivoting (Golub & Van Loan, Alg. 3.4.1) is accurate for these diagonally
 * shifted matrices and costs far less than linking a BLAS.
 *
 * Row-major, in place.  A complex matrix is stored as two real ones, re and
 * im, so no C99 complex arithmetic (whose NaN-checking multiply is a library
 * call) enters the inner loops. */
#ifndef KANECHAIN_LU_H
#define KANECHAIN_LU_H

/* A = P L U in place (L unit lower, below the diagonal; U on and above);
 * piv[k] the row swapped with row k at step k.  Returns 0, or k + 1 when the
 * k-th pivot is zero (singular). */
int kc_lu_factor(int m, double *A, int *piv);
/* b <- A^-1 b with the factors of kc_lu_factor */
void kc_lu_solve(int m, const double *A, const int *piv, double *b);
/* the same for A = re + i im */
int kc_lu_factor_complex(int m, double *re, double *im, int *piv);
void kc_lu_solve_complex(int m, const double *re, const double *im, const int *piv, double *b_re,
                         double *b_im);

#endif
