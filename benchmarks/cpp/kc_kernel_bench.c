/* Times kc_accelerations of the generated kanechain C kernel (both phases:
 * one full state-derivative evaluation) in a C loop, for the model and
 * state written by benchmarks/bench_kernels.py, and prints the
 * accelerations so the driver can check them against Pinocchio and the
 * NumPy reference.
 *
 * usage: kc_kernel_bench MODEL.txt SOLVER SAMPLES MIN_SAMPLE_NS
 *   SOLVER: 0 recursive (KC_SOLVER_RECURSIVE), 1 dense (KC_SOLVER_DENSE), or
 *   the name of a kernel specialized for this model (generated/kanechain_special.h,
 *   e.g. panel_n4_recursive), when built with -DKC_WITH_SPECIALS and the
 *   table of them that benchmarks/bench_kernels.py writes (kc_special_table), or
 *   "jacobian": kc_jacobian (the accelerations and their exact Jacobian, recursive solve;
 *   benchmarks/bench_jacobian.py), which also prints d a / d (F_B, L_B, u), its M^-1 columns
 *
 * MODEL.txt: one "key numbers..." line per kc_model array and state input
 * (keys as in kc_model and kc_accelerations). */
#define _POSIX_C_SOURCE 200809L /* clock_gettime under -std=c11 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kanechain_kernel.h"
#include "timing.h"

typedef int (*kc_accelerations_fn)(const kc_model *, double *, const double *, const double *,
                                   const double *, const double *, const double *, const double *,
                                   double *, double *, double *);
typedef struct kc_special_entry {
    const char *name;
    size_t (*workspace_doubles)(const kc_model *);
    kc_accelerations_fn accelerations;
} kc_special_entry;
#ifdef KC_WITH_SPECIALS
extern const kc_special_entry kc_special_table[];  /* ends with a NULL name */
#else
static const kc_special_entry kc_special_table[] = {{NULL, NULL, NULL}};
#endif

#define N_KEYS 16
static const char *const KEYS[N_KEYS] = {
    "n_chains", "chain_offset", "hub_mass", "hub_I_Bc_B", "hub_r_BcB_B", "mass", "I_Sc_S",
    "r_ScS_S", "r_SP_P", "s_hat_S", "dcm_S0P", "omega", "theta", "theta_dot", "F_B_L_B", "u"};

typedef struct input {
    double *val[N_KEYS];
    int len[N_KEYS];
} input;

static int key_index(const char *key)
{
    int k;
    for (k = 0; k < N_KEYS; ++k)
        if (strcmp(KEYS[k], key) == 0) return k;
    return -1;
}

static int read_input(const char *path, input *in)
{
    FILE *f = fopen(path, "r");
    char key[64];
    int k, c;
    if (!f) { fprintf(stderr, "%s: cannot open\n", path); return 1; }
    memset(in, 0, sizeof *in);
    while (fscanf(f, "%63s", key) == 1) {
        int cap = 16;
        double x;
        if ((k = key_index(key)) < 0) { fprintf(stderr, "%s: unknown key %s\n", path, key); return 1; }
        in->val[k] = malloc(sizeof(double) * (size_t)cap);
        for (;;) {
            while ((c = fgetc(f)) == ' ' || c == '\t') {}
            if (c == '\n' || c == EOF) break;
            ungetc(c, f);
            if (fscanf(f, "%lf", &x) != 1) { fprintf(stderr, "%s: bad number after %s\n", path, key); return 1; }
            if (in->len[k] == cap) in->val[k] = realloc(in->val[k], sizeof(double) * (size_t)(cap *= 2));
            in->val[k][in->len[k]++] = x;
        }
    }
    fclose(f);
    for (k = 0; k < N_KEYS; ++k)
        if (!in->val[k]) { fprintf(stderr, "%s: missing %s\n", path, KEYS[k]); return 1; }
    return 0;
}

typedef struct context {
    kc_model m;
    kc_accelerations_fn accelerations;
    double *ws;
    const double *omega, *theta, *theta_dot, *F_B, *L_B, *u;
    double rddot[3], omegadot[3], *theta_ddot;
    double *jws, *J;            /* "jacobian": its workspace and the (6 + n) x (9 + 3 n) Jacobian */
    int status;
} context;

static void eval(void *p)
{
    context *c = (context *)p;
    c->status |= c->accelerations(&c->m, c->ws, c->omega, c->theta, c->theta_dot, c->F_B, c->L_B, c->u,
                                  c->rddot, c->omegadot, c->theta_ddot);
}

static void eval_jacobian(void *p)
{
    context *c = (context *)p;
    c->status |= kc_jacobian(&c->m, c->ws, c->jws, c->omega, c->theta, c->theta_dot, c->F_B, c->L_B, c->u,
                             c->rddot, c->omegadot, c->theta_ddot, c->J);
}

static void print_vec(const char *name, const double *x, int n)
{
    int i;
    printf("%s", name);
    for (i = 0; i < n; ++i) printf(" %.17g", x[i]);
    printf("\n");
}

int main(int argc, char **argv)
{
    input in;
    context c;
    kc_timing t;
    int i, n, *offset, jacobian;
    size_t ws_doubles;
    if (argc != 5) {
        fprintf(stderr, "usage: %s MODEL.txt SOLVER SAMPLES MIN_SAMPLE_NS\n", argv[0]);
        return 2;
    }
    if (read_input(argv[1], &in)) return 1;
    memset(&c, 0, sizeof c);
    c.m.n_chains = (int)in.val[0][0];
    offset = malloc(sizeof(int) * (size_t)(c.m.n_chains + 1));
    for (i = 0; i <= c.m.n_chains; ++i) offset[i] = (int)in.val[1][i];
    n = c.m.n_total = offset[c.m.n_chains];
    c.m.chain_offset = offset;
    c.m.hub_mass = in.val[2][0];
    memcpy(c.m.hub_I_Bc_B, in.val[3], sizeof c.m.hub_I_Bc_B);
    memcpy(c.m.hub_r_BcB_B, in.val[4], sizeof c.m.hub_r_BcB_B);
    c.m.mass = in.val[5];
    c.m.I_Sc_S = in.val[6];
    c.m.r_ScS_S = in.val[7];
    c.m.r_SP_P = in.val[8];
    c.m.s_hat_S = in.val[9];
    c.m.dcm_S0P = in.val[10];
    c.m.locked = NULL;
    c.accelerations = kc_accelerations;
    c.m.solver = atoi(argv[2]);
    ws_doubles = kc_workspace_doubles(&c.m);
    jacobian = strcmp(argv[2], "jacobian") == 0;
    if (jacobian) {
        c.m.solver = 0;
    } else if (strcmp(argv[2], "0") != 0 && strcmp(argv[2], "1") != 0) {
        const kc_special_entry *e = kc_special_table;
        while (e->name && strcmp(e->name, argv[2]) != 0) ++e;
        if (!e->name) { fprintf(stderr, "no solver or specialized kernel named %s\n", argv[2]); return 2; }
        c.accelerations = e->accelerations;
        c.m.solver = 0;
        ws_doubles = e->workspace_doubles(NULL);
    }
    if (in.len[5] != n || in.len[6] != 9 * n || in.len[12] != n || in.len[13] != n || in.len[15] != n
        || in.len[14] != 6) {
        fprintf(stderr, "%s: array lengths do not match n_total = %d\n", argv[1], n);
        return 1;
    }
    c.ws = malloc(sizeof(double) * (ws_doubles + 1));
    c.omega = in.val[11];
    c.theta = in.val[12];
    c.theta_dot = in.val[13];
    c.F_B = in.val[14];
    c.L_B = in.val[14] + 3;
    c.u = in.val[15];
    c.theta_ddot = malloc(sizeof(double) * (size_t)(n + 1));
    if (jacobian) {
        c.jws = malloc(sizeof(double) * (kc_jacobian_workspace_doubles(&c.m) + 1));
        c.J = malloc(sizeof(double) * (size_t)(6 + n) * (size_t)(9 + 3 * n));
    }
    t = kc_time(jacobian ? eval_jacobian : eval, &c, atoi(argv[3]), atof(argv[4]));
    (jacobian ? eval_jacobian : eval)(&c);
    if (c.status) { fprintf(stderr, "%s: kc_accelerations failed (%d)\n", argv[1], c.status); return 1; }
    printf("median_ns %.6g\nmin_ns %.6g\nq1_ns %.6g\nq3_ns %.6g\ninner %ld\nsamples %d\n",
           t.median_ns, t.min_ns, t.q1_ns, t.q3_ns, t.inner, t.samples);
    print_vec("rddot", c.rddot, 3);
    print_vec("omegadot", c.omegadot, 3);
    print_vec("theta_ddot", c.theta_ddot, n);
    if (jacobian) {
        int r;
        printf("Minv");
        for (r = 0; r < 6 + n; ++r)
            for (i = 0; i < 6 + n; ++i) printf(" %.17g", c.J[(size_t)r * (9 + 3 * n) + 3 + 2 * n + i]);
        printf("\n");
    }
    return 0;
}
