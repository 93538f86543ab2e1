/* kanechain runtime: dense LU with partial pivoting (see lu.h). */
#include "lu.h"

#include <math.h>

int kc_lu_factor(int m, double *A, int *piv) {
    for (int k = 0; k < m; ++k) {
        int p = k;
        double big = fabs(A[(long)k * m + k]);
        for (int i = k + 1; i < m; ++i) {
            double a = fabs(A[(long)i * m + k]);
            if (a > big) { big = a; p = i; }
        }
        piv[k] = p;
        if (!(big > 0.0)) return k + 1; /* also NaN */
        double *rk = A + (long)k * m;
        if (p != k) {
            double *rp = A + (long)p * m;
            for (int j = 0; j < m; ++j) { double t = rk[j]; rk[j] = rp[j]; rp[j] = t; }
        }
        double inv = 1.0 / rk[k];
        for (int i = k + 1; i < m; ++i) {
            double *ri = A + (long)i * m;
            double l = ri[k] * inv;
            ri[k] = l;
            if (l != 0.0)
                for (int j = k + 1; j < m; ++j) ri[j] -= l * rk[j];
        }
    }
    return 0;
}

void kc_lu_solve(int m, const double *A, const int *piv, double *b) {
    for (int k = 0; k < m; ++k) { /* P b, then L y = P b */
        int p = piv[k];
        if (p != k) { double t = b[k]; b[k] = b[p]; b[p] = t; }
    }
    for (int i = 1; i < m; ++i) {
        const double *ri = A + (long)i * m;
        double s = b[i];
        for (int j = 0; j < i; ++j) s -= ri[j] * b[j];
        b[i] = s;
    }
    for (int i = m - 1; i >= 0; --i) { /* U x = y */
        const double *ri = A + (long)i * m;
        double s = b[i];
        for (int j = i + 1; j < m; ++j) s -= ri[j] * b[j];
        b[i] = s / ri[i];
    }
}

int kc_lu_factor_complex(int m, double *re, double *im, int *piv) {
    for (int k = 0; k < m; ++k) {
        int p = k;
        double big = fabs(re[(long)k * m + k]) + fabs(im[(long)k * m + k]);
        for (int i = k + 1; i < m; ++i) {
            double a = fabs(re[(long)i * m + k]) + fabs(im[(long)i * m + k]);
            if (a > big) { big = a; p = i; }
        }
        piv[k] = p;
        if (!(big > 0.0)) return k + 1;
        double *rk = re + (long)k * m, *ik = im + (long)k * m;
        if (p != k) {
            double *rp = re + (long)p * m, *ip = im + (long)p * m;
            for (int j = 0; j < m; ++j) {
                double t = rk[j]; rk[j] = rp[j]; rp[j] = t;
                t = ik[j]; ik[j] = ip[j]; ip[j] = t;
            }
        }
        double d = rk[k] * rk[k] + ik[k] * ik[k];
        double inv_r = rk[k] / d, inv_i = -ik[k] / d; /* 1 / pivot */
        for (int i = k + 1; i < m; ++i) {
            double *ri = re + (long)i * m, *ii = im + (long)i * m;
            double lr = ri[k] * inv_r - ii[k] * inv_i, li = ri[k] * inv_i + ii[k] * inv_r;
            ri[k] = lr;
            ii[k] = li;
            if (lr != 0.0 || li != 0.0)
                for (int j = k + 1; j < m; ++j) {
                    ri[j] -= lr * rk[j] - li * ik[j];
                    ii[j] -= lr * ik[j] + li * rk[j];
                }
        }
    }
    return 0;
}

void kc_lu_solve_complex(int m, const double *re, const double *im, const int *piv, double *b_re,
                         double *b_im) {
    for (int k = 0; k < m; ++k) {
        int p = piv[k];
        if (p != k) {
            double t = b_re[k]; b_re[k] = b_re[p]; b_re[p] = t;
            t = b_im[k]; b_im[k] = b_im[p]; b_im[p] = t;
        }
    }
    for (int i = 1; i < m; ++i) {
        const double *ri = re + (long)i * m, *ii = im + (long)i * m;
        double sr = b_re[i], si = b_im[i];
        for (int j = 0; j < i; ++j) {
            sr -= ri[j] * b_re[j] - ii[j] * b_im[j];
            si -= ri[j] * b_im[j] + ii[j] * b_re[j];
        }
        b_re[i] = sr;
        b_im[i] = si;
    }
    for (int i = m - 1; i >= 0; --i) {
        const double *ri = re + (long)i * m, *ii = im + (long)i * m;
        double sr = b_re[i], si = b_im[i];
        for (int j = i + 1; j < m; ++j) {
            sr -= ri[j] * b_re[j] - ii[j] * b_im[j];
            si -= ri[j] * b_im[j] + ii[j] * b_re[j];
        }
        double d = ri[i] * ri[i] + ii[i] * ii[i];
        b_re[i] = (sr * ri[i] + si * ii[i]) / d;
        b_im[i] = (si * ri[i] - sr * ii[i]) / d;
    }
}
