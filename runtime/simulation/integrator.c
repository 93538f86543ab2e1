/* kanechain runtime: the compiled integration loop (see integrator.h). */
#include "integrator.h"

#include "lu.h"

#include <math.h>
#include <string.h>

/* state layout */
#define X_R 0
#define X_V 3
#define X_SIGMA 6
#define X_OMEGA 9
#define X_THETA 12

int kc_sim_nx(const kc_sim *s) { return 12 + 2 * s->model->n_total; }

static void radau_carve(kc_sim *s); /* radau5's pieces of the implicit scratch */

/* scratch: kernel workspace, hinge torques, state, stage state, 7 stage
 * derivatives, the new state, held motor torques, rates at the step's start,
 * a stage's motor torques, the previous held torques, the bodies' frames;
 * carved once by kc_sim_init */
void kc_sim_init(kc_sim *s) {
    size_t nx = (size_t)kc_sim_nx(s);
    double *p = s->scratch;
    s->ws = p;
    p += s->api->workspace_doubles(s->model);
    s->u = p;
    p += s->model->n_total;
    s->x = p;
    p += nx;
    s->xtmp = p;
    p += nx;
    for (int i = 0; i < 7; ++i, p += nx) s->k[i] = p;
    s->xnew = p;
    p += nx;
    s->u_held = p;
    p += s->model->n_total;
    s->rate_before = p;
    p += s->model->n_total;
    s->u_stage = p;
    p += s->model->n_total;
    s->u_prev = p;
    p += s->model->n_total;
    s->dcm_BS = p;
    if (s->implicit) radau_carve(s);
}

size_t kc_sim_scratch_doubles(const kc_model *m, size_t ws_doubles) {
    size_t nx = 12 + 2 * (size_t)m->n_total;
    return ws_doubles + 14 * (size_t)m->n_total + 10 * nx;
}

/* ---- small 3-vector algebra ------------------------------------------- */

static void cross3(const double a[3], const double b[3], double out[3]) {
    double o0 = a[1] * b[2] - a[2] * b[1];
    double o1 = a[2] * b[0] - a[0] * b[2];
    double o2 = a[0] * b[1] - a[1] * b[0];
    out[0] = o0; out[1] = o1; out[2] = o2;
}

static double dot3(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* [BN] from sigma_BN: I + (8 [s~]^2 - 4 (1 - s^2) [s~]) / (1 + s^2)^2, row-major */
static void mrp_to_dcm(const double s[3], double C[9]) {
    double s2 = dot3(s, s);
    double d = 1.0 + s2;
    double d2 = d * d;
    double a = 1.0 - s2;
    double st[9] = {0.0, -s[2], s[1], s[2], 0.0, -s[0], -s[1], s[0], 0.0};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double st2 = 0.0;
            for (int k = 0; k < 3; ++k) st2 += st[3 * i + k] * st[3 * k + j];
            C[3 * i + j] = (i == j ? 1.0 : 0.0) + (8.0 * st2 - 4.0 * a * st[3 * i + j]) / d2;
        }
}

static void mat_vec(const double C[9], const double v[3], double out[3]) {
    for (int i = 0; i < 3; ++i) out[i] = C[3 * i] * v[0] + C[3 * i + 1] * v[1] + C[3 * i + 2] * v[2];
}

static void mat_T_vec(const double C[9], const double v[3], double out[3]) {
    for (int i = 0; i < 3; ++i) out[i] = C[i] * v[0] + C[3 + i] * v[1] + C[6 + i] * v[2];
}

/* sigma_dot = 1/4 [(1 - s^2) I + 2 [s~] + 2 s s^T] omega */
static void mrp_rate(const double s[3], const double w[3], double out[3]) {
    double s2 = dot3(s, s);
    double sw = dot3(s, w);
    double sxw[3];
    cross3(s, w, sxw);
    for (int i = 0; i < 3; ++i) out[i] = 0.25 * ((1.0 - s2) * w[i] + 2.0 * sxw[i] + 2.0 * s[i] * sw);
}

static void mrp_shadow(double s[3]) {
    double s2 = dot3(s, s);
    for (int i = 0; i < 3; ++i) s[i] = -s[i] / s2;
}

/* sigma_BR from sigma_BN, sigma_RN, the short rotation (controller.py: mrp_subtract) */
static void mrp_subtract(const double sBN[3], const double sRN[3], double out[3]) {
    double b[3] = {sBN[0], sBN[1], sBN[2]};
    double r2 = dot3(sRN, sRN);
    double den = 1.0 + r2 * dot3(b, b) + 2.0 * dot3(sRN, b);
    if (fabs(den) < 0.1) { /* near a 360 deg relative rotation: same attitude, shadow set */
        mrp_shadow(b);
        den = 1.0 + r2 * dot3(b, b) + 2.0 * dot3(sRN, b);
    }
    double b2 = dot3(b, b);
    double bxr[3];
    cross3(b, sRN, bxr);
    for (int i = 0; i < 3; ++i) out[i] = ((1.0 - r2) * b[i] - (1.0 - b2) * sRN[i] + 2.0 * bxr[i]) / den;
    if (dot3(out, out) > 1.0) mrp_shadow(out);
}

/* ---- inputs evaluated at a stage ---------------------------------------- */

void kc_piecewise_eval(const kc_piecewise *pw, int i, double t, double *p_out, double *dp_out) {
    int seg = pw->start[i];
    for (int j = pw->start[i + 1] - 1; j > pw->start[i]; --j)
        if (t >= pw->t0[j]) { seg = j; break; }
    const double *c = pw->coef + (size_t)KC_PROFILE_COEFS * seg;
    double tau = t - pw->t0[seg];
    double p = c[KC_PROFILE_COEFS - 1], dp = 0.0;
    for (int k = KC_PROFILE_COEFS - 2; k >= 0; --k) { /* Horner for p and p' together */
        dp = dp * tau + p;
        p = p * tau + c[k];
    }
    *p_out = p;
    *dp_out = dp;
}

void kc_reference(const kc_hinges *h, int i, double t, double *theta_ref, double *theta_dot_ref) {
    const kc_piecewise pw = {h->seg_start, h->seg_t0, h->seg_coef};
    kc_piecewise_eval(&pw, i, t, theta_ref, theta_dot_ref);
    *theta_dot_ref += h->rate_bias[i];
}

/* The motor commands at time t, before their limits: the one place they are
 * built, from the constant u_motor, its time profile (evaluated at t, so at
 * every stage) and the command held from the flight software. */
static void motor_commands(const kc_sim *s, double t, double *cmd) {
    const int n = s->model->n_total;
    const kc_inputs *in = &s->in;
    for (int i = 0; i < n; ++i) cmd[i] = s->hinges.u_motor[i] + in->u_cmd[i];
    if (in->has_u_profile)
        for (int i = 0; i < n; ++i) {
            double p, dp;
            kc_piecewise_eval(&in->u_profile, i, t, &p, &dp);
            cmd[i] += p;
        }
}

void kc_motor_command(const kc_sim *s, double t, double *u) { motor_commands(s, t, u); }

/* DOF i's command goes through limits: it is sampled once per step */
static int limited(const kc_sim *s, int i) {
    return s->hinges.act && kc_has_limits(&s->hinges.act[i]);
}

/* The applied motor torques u of the commands cmd at the given rates: the
 * limited DOFs' commands through their limits, the others' as they are. */
static void limit_motor_torques(const kc_sim *s, const double *cmd, const double *rate, double *u) {
    for (int i = 0; i < s->model->n_total; ++i)
        u[i] = limited(s, i) ? kc_limit_motor(&s->hinges.act[i], cmd[i], rate[i]) : cmd[i];
}

/* Once per step, at its start: the applied motor torques, held over the
 * step (a zero-order hold, as Basilisk applies its wheel commands), and the
 * rates the friction law compares a stage's rate with. */
static void hold_motor_torques(kc_sim *s, double t, const double *x) {
    const int n = s->model->n_total;
    const double *theta_dot = x + X_THETA + n;
    motor_commands(s, t, s->u_stage);
    limit_motor_torques(s, s->u_stage, theta_dot, s->u_held);
    memcpy(s->rate_before, theta_dot, sizeof(double) * (size_t)n);
}

/* The motor torques at a stage at t: held for the limited DOFs, the command at t for the others. */
static void stage_motor_torques(kc_sim *s, double t, double *u) {
    motor_commands(s, t, u);
    for (int i = 0; i < s->model->n_total; ++i)
        if (limited(s, i)) u[i] = s->u_held[i];
}

/* u_i = motor_i - k_i (theta_i - theta_ref_i(t)) - c_i (theta_dot_i - theta_dot_ref_i(t)) + friction_i(theta_dot_i);
 * the friction law compares with rate_before and updates the Stribeck flags when update_flags */
static void hinge_torques(kc_sim *s, double t, const double *motor, const double *theta,
                          const double *theta_dot, const double *rate_before, int update_flags, double *u) {
    const kc_hinges *h = &s->hinges;
    for (int i = 0; i < s->model->n_total; ++i) {
        double r, rd;
        kc_reference(h, i, t, &r, &rd);
        u[i] = motor[i] - h->k[i] * (theta[i] - r) - h->c[i] * (theta_dot[i] - rd);
        if (h->act && kc_has_friction(&h->act[i])) {
            int flag = s->stribeck[i];
            u[i] += kc_friction(&h->act[i], theta_dot[i], rate_before[i], &flag);
            if (update_flags) s->stribeck[i] = flag;
        }
    }
}

/* L_B = -K sigma_BR - P omega_BR, omega_BR = omega_BN (inertial target) */
static void control_torque(const kc_sim *s, const double sigma[3], const double omega[3], double L[3]) {
    double sBR[3];
    mrp_subtract(sigma, s->sigma_RN, sBR);
    for (int i = 0; i < 3; ++i) L[i] = -s->K * sBR[i] - s->P * omega[i];
}

/* The hub loads at (t, x): torque about B (B components) and force at B (N
 * components), each the constant one, its profile and the held command; the
 * attitude controller's torque is added to L_B (the held one when ctrl_period > 0). */
static void hub_loads(const kc_sim *s, double t, const double *x, double L_B[3], double F_N[3]) {
    const kc_inputs *in = &s->in;
    for (int i = 0; i < 3; ++i) {
        L_B[i] = s->L_B[i] + in->L_cmd[i];
        F_N[i] = s->F_N[i] + in->F_cmd[i];
    }
    if (in->has_hub_profile)
        for (int i = 0; i < 3; ++i) {
            double p, dp;
            kc_piecewise_eval(&in->hub_profile, i, t, &p, &dp);
            L_B[i] += p;
            kc_piecewise_eval(&in->hub_profile, 3 + i, t, &p, &dp);
            F_N[i] += p;
        }
    if (s->controller) {
        double Lc[3];
        if (s->ctrl_period > 0.0) memcpy(Lc, s->L_hold, sizeof Lc);
        else control_torque(s, x + X_SIGMA, x + X_OMEGA, Lc);
        for (int i = 0; i < 3; ++i) L_B[i] += Lc[i];
    }
}

/* ---- gravity gradient -------------------------------------------------------- */

/* One rigid part of mass m and inertia I (about its CoM, B components) whose
 * CoM is at R from the attracting body's center (B components), in
 * MacCullagh's potential V = -mu m / R - mu / (2 R^3) (tr I - 3 R^T I R / R^2):
 * the force -dV/dR less the uniform field m g_C the loop applies to every
 * body, and the torque about the CoM 3 mu / R^5 (R x I R); returns V. */
static double gravity_part(double mu, double m, const double I[9], const double R[3],
                           const double g_C[3], double F[3], double tau[3]) {
    double IR[3], r2 = dot3(R, R), r = sqrt(r2);
    mat_vec(I, R, IR);
    double a = I[0] + I[4] + I[8], b = dot3(R, IR), r5 = r2 * r2 * r;
    double k_pm = -mu * m / (r2 * r);
    double k_r = -0.5 * mu * (3.0 * a - 15.0 * b / r2) / r5, k_i = -3.0 * mu / r5;
    for (int i = 0; i < 3; ++i) F[i] = (k_pm + k_r) * R[i] + k_i * IR[i] - m * g_C[i];
    cross3(R, IR, tau);
    for (int i = 0; i < 3; ++i) tau[i] *= 3.0 * mu / r5;
    return -mu * m / r - 0.5 * mu * (a - 3.0 * b / r2) / (r2 * r);
}

/* Gravity on every body at its own CoM and through its own inertia, as the
 * generalized forces of Kane's method: with body j's force F_j (at its CoM)
 * and torque tau_j, the hub gets F_B += F_j and L_B += r_Sc_j x F_j + tau_j,
 * and hinge i the component along s_i of the moment about S_i of the loads of
 * bodies i..N (its partial velocities, Table 2).  r_BN_B: B from the
 * attracting body, g_C_B the field at C (both B components); after kinematics.
 * u NULL: no hinge torques; parts (unless NULL): body j's F_j and tau_j at
 * parts + 6 j (B components), for its hinge's reaction load.
 * Returns the potential of all parts. */
static double gravity_gradient(kc_sim *s, const double r_BN_B[3], const double g_C_B[3], double F_B[3],
                               double L_B[3], double *u, double *parts) {
    const kc_model *m = s->model;
    const kc_layout *w = &s->layout;
    double R[3], F[3], tau[3], V;
    for (int i = 0; i < 3; ++i) R[i] = r_BN_B[i] + m->hub_r_BcB_B[i];
    V = gravity_part(s->mu, m->hub_mass, m->hub_I_Bc_B, R, g_C_B, F, tau);
    for (int i = 0; i < 3; ++i) { F_B[i] += F[i]; L_B[i] += tau[i]; }
    double rxF[3];
    cross3(m->hub_r_BcB_B, F, rxF);
    for (int i = 0; i < 3; ++i) L_B[i] += rxF[i];
    for (int c = 0; c < m->n_chains; ++c) {
        double Fsum[3] = {0.0, 0.0, 0.0}, Nsum[3] = {0.0, 0.0, 0.0};   /* bodies j >= i; moment about B */
        for (int j = m->chain_offset[c + 1] - 1; j >= m->chain_offset[c]; --j) {
            const double *b = s->ws + w->hub + (size_t)j * w->body;
            const double *r_Sc = b + w->r_sc, *r_S = b + w->r_s, *s_hat = b + w->s;
            for (int i = 0; i < 3; ++i) R[i] = r_BN_B[i] + r_Sc[i];
            V += gravity_part(s->mu, m->mass[j], b + w->i_sc, R, g_C_B, F, tau);
            if (parts) {
                memcpy(parts + 6 * (size_t)j, F, sizeof F);
                memcpy(parts + 6 * (size_t)j + 3, tau, sizeof tau);
            }
            cross3(r_Sc, F, rxF);
            for (int i = 0; i < 3; ++i) { Fsum[i] += F[i]; Nsum[i] += rxF[i] + tau[i]; }
            /* moment about S_j of bodies j..N: Nsum - r_S x Fsum */
            double rS_F[3];
            cross3(r_S, Fsum, rS_F);
            if (u && !(m->locked && m->locked[j]))
                u[j] += s_hat[0] * (Nsum[0] - rS_F[0]) + s_hat[1] * (Nsum[1] - rS_F[1]) + s_hat[2] * (Nsum[2] - rS_F[2]);
        }
        for (int i = 0; i < 3; ++i) { F_B[i] += Fsum[i]; L_B[i] += Nsum[i]; }
    }
    return V;
}

/* ---- loads on bodies ------------------------------------------------------- */

/* [B S_j] of body j (after body_frames), or the identity for the hub (j < 0) */
static const double *body_dcm(const kc_sim *s, int j) {
    static const double I3[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
    return j < 0 ? I3 : s->dcm_BS + 9 * (size_t)j;
}

/* Load k's force and torque at t in its own components (S_j or N, as it says): the constant +
 * profile + command */
static void load_components(const kc_sim *s, int k, double t, double F[3], double T[3]) {
    const kc_body_load *ld = &s->in.loads[k];
    for (int i = 0; i < 3; ++i) {
        F[i] = ld->F[i] + ld->F_cmd[i];
        T[i] = ld->T[i] + ld->T_cmd[i];
    }
    if (s->in.has_load_profile)
        for (int i = 0; i < 3; ++i) {
            double p, dp;
            kc_piecewise_eval(&s->in.load_profile, 6 * k + i, t, &p, &dp);
            F[i] += p;
            kc_piecewise_eval(&s->in.load_profile, 6 * k + 3 + i, t, &p, &dp);
            T[i] += p;
        }
}

/* Load k at t in B components: the force F_B at P, the torque T_B and the
 * point r_P = r_{P/B} = r_{S_j} + [B S_j] r_{P/S_j}; with row (N components,
 * as recorded) its F and T instead of the constant + profile + command. */
static void load_vectors(const kc_sim *s, int k, double t, const double BN[9], const double *row,
                         double F_B[3], double T_B[3], double r_P[3]) {
    const kc_body_load *ld = &s->in.loads[k];
    const double *BS = body_dcm(s, ld->body);
    mat_vec(BS, ld->r_PS_S, r_P);
    if (ld->body >= 0) {
        const double *r_S = s->ws + s->layout.hub + (size_t)ld->body * s->layout.body + s->layout.r_s;
        for (int i = 0; i < 3; ++i) r_P[i] += r_S[i];
    }
    if (row) {
        mat_vec(BN, row, F_B);
        mat_vec(BN, row + 3, T_B);
        return;
    }
    double F[3], T[3];
    load_components(s, k, t, F, T);
    mat_vec(ld->F_in_N ? BN : BS, F, F_B);
    mat_vec(ld->T_in_N ? BN : BS, T, T_B);
}

/* The generalized forces of the loads on bodies (Kane's method): a force F
 * at the point P of body j and a torque T on it contribute to each
 * generalized speed r its partial velocity of P dotted with F plus its
 * partial angular velocity of body j dotted with T, F_r = v_P,r . F + omega_j,r . T
 * (Table 2):
 *   hub translation (v_P,r = e_r):                     F_B += F
 *   hub rotation (v_P,r = e_r x r_P, omega_j,r = e_r): L_B += r_P x F + T   (about B)
 *   hinge i <= j of j's chain (v_P,i = s_i x r_{P/S_i}, omega_j,i = s_i):
 *                                                      u_i += s_i . (r_{P/S_i} x F + T)
 * (hinges outside the path from the hub to body j have zero partials).
 * After kinematics; rows: the loads as recorded (kc_sim_load_row), or NULL. */
static void body_loads(kc_sim *s, double t, const double BN[9], const double *rows, double F_B_sum[3],
                       double L_B_sum[3], double *u) {
    const kc_model *m = s->model;
    s->api->body_frames(m, s->ws, s->dcm_BS);
    for (int k = 0; k < s->in.n_loads; ++k) {
        double F[3], T[3], r_P[3], rxF[3];
        load_vectors(s, k, t, BN, rows ? rows + (size_t)KC_LOAD_ROW * k : NULL, F, T, r_P);
        cross3(r_P, F, rxF);
        for (int i = 0; i < 3; ++i) {
            F_B_sum[i] += F[i];
            L_B_sum[i] += rxF[i] + T[i];
        }
        int j = s->in.loads[k].body;
        if (j < 0) continue;
        int c = 0;
        while (m->chain_offset[c + 1] <= j) ++c;
        for (int i = m->chain_offset[c]; i <= j; ++i) {
            if (m->locked && m->locked[i]) continue; /* theta_ddot_i = 0: no equation */
            const double *b = s->ws + s->layout.hub + (size_t)i * s->layout.body;
            const double *s_hat = b + s->layout.s, *r_S = b + s->layout.r_s;
            double d[3], dxF[3];
            for (int q = 0; q < 3; ++q) d[q] = r_P[q] - r_S[q];
            cross3(d, F, dxF);
            u[i] += s_hat[0] * (dxF[0] + T[0]) + s_hat[1] * (dxF[1] + T[1]) + s_hat[2] * (dxF[2] + T[2]);
        }
    }
}

void kc_sim_load_row(kc_sim *s, double t, const double *x, double *row) {
    const int n = s->model->n_total;
    double BN[9];
    s->api->kinematics(s->model, s->ws, x + X_OMEGA, x + X_THETA, x + X_THETA + n);
    s->api->body_frames(s->model, s->ws, s->dcm_BS);
    mrp_to_dcm(x + X_SIGMA, BN);
    for (int k = 0; k < s->in.n_loads; ++k) {
        double F[3], T[3], r_P[3], *r = row + (size_t)KC_LOAD_ROW * k;
        load_vectors(s, k, t, BN, NULL, F, T, r_P);
        mat_T_vec(BN, F, r);
        mat_T_vec(BN, T, r + 3);
        mat_T_vec(BN, r_P, r + 6);
        for (int i = 0; i < 3; ++i) r[6 + i] += x[X_R + i];
    }
}

/* point-mass gravity at the system's center of mass C, g_N (N components); after kinematics */
static void uniform_gravity(kc_sim *s, const double *x, const double BN[9], double g_N[3]) {
    double m_sc, c_B[3], cdot_B[3], c_N[3], r_CN[3];
    s->api->mass_props(s->model, s->ws, &m_sc, c_B, cdot_B);
    mat_T_vec(BN, c_B, c_N);
    for (int i = 0; i < 3; ++i) r_CN[i] = x[X_R + i] + c_N[i];
    double r = sqrt(dot3(r_CN, r_CN));
    double f = -s->mu / (r * r * r);
    for (int i = 0; i < 3; ++i) g_N[i] = f * r_CN[i];
}

/* Phase 1 of the kernel at x, [BN], the hub loads in B and gravity: F_B = [BN] F_N, L_B = L_B_in,
 * the loads on bodies at t (or as recorded in load_rows), point-mass gravity at C as the uniform
 * field g_N (N components), and with the gradient each body's share added into F_B, L_B and the
 * hinge torques s->u */
static void stage_loads(kc_sim *s, double t, const double *x, const double L_B_in[3], const double F_N[3],
                        const double *load_rows, double BN[9], double F_B[3], double L_B[3], double g_N[3]) {
    const kc_model *m = s->model;
    const int n = m->n_total;
    double *ws = s->ws;
    memcpy(L_B, L_B_in, 3 * sizeof(double));
    g_N[0] = g_N[1] = g_N[2] = 0.0;
    s->api->kinematics(m, ws, x + X_OMEGA, x + X_THETA, x + X_THETA + n);
    mrp_to_dcm(x + X_SIGMA, BN);
    mat_vec(BN, F_N, F_B);
    if (s->in.n_loads) body_loads(s, t, BN, load_rows, F_B, L_B, s->u);
    if (s->mu > 0.0) { /* point-mass gravity at C, a uniform field on every body */
        uniform_gravity(s, x, BN, g_N);
        if (s->gradient) {
            double r_B[3], g_B[3];
            mat_vec(BN, x + X_R, r_B);
            mat_vec(BN, g_N, g_B);
            gravity_gradient(s, r_B, g_B, F_B, L_B, s->u, NULL);
        }
    }
}

void kc_sim_gravity_parts(kc_sim *s, const double *x, double *parts) {
    const int n = s->model->n_total;
    double BN[9], g_N[3], r_B[3], g_B[3], F_B[3] = {0.0, 0.0, 0.0}, L_B[3] = {0.0, 0.0, 0.0};
    memset(parts, 0, sizeof(double) * 6 * (size_t)n);
    if (!(s->mu > 0.0 && s->gradient)) return;
    s->api->kinematics(s->model, s->ws, x + X_OMEGA, x + X_THETA, x + X_THETA + n);
    mrp_to_dcm(x + X_SIGMA, BN);
    uniform_gravity(s, x, BN, g_N);
    mat_vec(BN, x + X_R, r_B);
    mat_vec(BN, g_N, g_B);
    gravity_gradient(s, r_B, g_B, F_B, L_B, NULL, parts);
}

/* xdot at (t, x) for the hinge torques s->u, the given hub loads and the body
 * loads at t (or as recorded in load_rows) */
static int accelerations(kc_sim *s, double t, const double *x, const double L_B_in[3], const double F_N[3],
                         const double *load_rows, double *xdot) {
    const kc_model *m = s->model;
    const int n = m->n_total;
    const double *sigma = x + X_SIGMA, *omega = x + X_OMEGA, *theta_dot = x + X_THETA + n;
    double BN[9], F_B[3], L_B[3], g_N[3], rddot_B[3], rddot_N[3];

    stage_loads(s, t, x, L_B_in, F_N, load_rows, BN, F_B, L_B, g_N);
    if (s->api->dynamics(m, s->ws, F_B, L_B, s->u, rddot_B, xdot + X_OMEGA, xdot + X_THETA + n) != 0)
        return KC_ERR_FACTOR;
    mat_T_vec(BN, rddot_B, rddot_N);
    for (int i = 0; i < 3; ++i) {
        xdot[X_R + i] = x[X_V + i];
        xdot[X_V + i] = rddot_N[i] + g_N[i];
    }
    mrp_rate(sigma, omega, xdot + X_SIGMA);
    memcpy(xdot + X_THETA, theta_dot, sizeof(double) * (size_t)n);
    return 0;
}

/* xdot at (t, x): every input evaluated at this stage */
static int derivative(kc_sim *s, double t, const double *x, double *xdot) {
    const int n = s->model->n_total;
    double L_B[3], F_N[3];
    stage_motor_torques(s, t, s->u_stage);
    hinge_torques(s, t, s->u_stage, x + X_THETA, x + X_THETA + n, s->rate_before, 1, s->u);
    hub_loads(s, t, x, L_B, F_N);
    return accelerations(s, t, x, L_B, F_N, NULL, xdot);
}

int kc_sim_derivative(kc_sim *s, double t, const double *x, double *xdot) {
    return derivative(s, t, x, xdot);
}

int kc_sim_derivative_with(kc_sim *s, double t, const double *x, const double *motor,
                           const double L_B[3], const double F_N[3], const double *load_row,
                           double *xdot) {
    const int n = s->model->n_total;
    hinge_torques(s, t, motor, x + X_THETA, x + X_THETA + n, x + X_THETA + n, 0, s->u);
    return accelerations(s, t, x, L_B, F_N, load_row, xdot);
}

/* ---- recorded quantities ------------------------------------------------- */

void kc_sim_record(kc_sim *s, double t, const double *x, double *x_row, double *aux, double *ref,
                   double *motor) {
    const kc_model *m = s->model;
    const int n = m->n_total;
    const double *sigma = x + X_SIGMA, *omega = x + X_OMEGA;
    const double *theta = x + X_THETA, *theta_dot = x + X_THETA + n;
    double *ws = s->ws;
    double BN[9], m_sc, c_B[3], cdot_B[3], c_N[3], cdot_N[3], T_rot, H_B[3];

    memcpy(x_row, x, sizeof(double) * (size_t)kc_sim_nx(s));
    s->api->kinematics(m, ws, omega, theta, theta_dot);
    s->api->mass_props(m, ws, &m_sc, c_B, cdot_B);
    s->api->energy_momentum(m, ws, &T_rot, H_B);
    mrp_to_dcm(sigma, BN);
    mat_T_vec(BN, c_B, c_N);
    mat_T_vec(BN, cdot_B, cdot_N);
    double *r_CN = aux + KC_AUX_R_CN, *v_CN = aux + KC_AUX_V_CN;
    for (int i = 0; i < 3; ++i) {
        r_CN[i] = x[X_R + i] + c_N[i];
        v_CN[i] = x[X_V + i] + cdot_N[i];
    }
    /* E_orb = 1/2 m |v_CN|^2 - mu m / |r_CN|,  H_orb = m r_CN x v_CN */
    double E_orb = 0.5 * m_sc * dot3(v_CN, v_CN);
    if (s->mu > 0.0) E_orb -= s->mu * m_sc / sqrt(dot3(r_CN, r_CN));
    aux[KC_AUX_E_ORB] = E_orb;
    cross3(r_CN, v_CN, aux + KC_AUX_H_ORB);
    for (int i = 0; i < 3; ++i) aux[KC_AUX_H_ORB + i] *= m_sc;
    /* E_rot = T_rot + sum over free hinges 1/2 k (theta - theta_ref)^2,  H_rot in N components */
    double V = 0.0;
    for (int i = 0; i < n; ++i) {
        double r, rd;
        kc_reference(&s->hinges, i, t, &r, &rd);
        ref[i] = r;
        ref[n + i] = rd;
        if (m->locked && m->locked[i]) continue; /* a locked spring does nothing */
        V += 0.5 * s->hinges.k[i] * (theta[i] - r) * (theta[i] - r);
    }
    aux[KC_AUX_E_ROT] = T_rot + V;
    mat_T_vec(BN, H_B, aux + KC_AUX_H_ROT);
    double Lc[3] = {0.0, 0.0, 0.0}, sBR[3] = {0.0, 0.0, 0.0};
    if (s->controller) {
        if (s->ctrl_period > 0.0) memcpy(Lc, s->L_hold, sizeof Lc);
        else control_torque(s, sigma, omega, Lc);
        mrp_subtract(sigma, s->sigma_RN, sBR);
    }
    memcpy(aux + KC_AUX_L_CTRL, Lc, sizeof Lc);
    memcpy(aux + KC_AUX_SIGMA_BR, sBR, sizeof sBR);
    aux[KC_AUX_M_SC] = m_sc;
    hub_loads(s, t, x, aux + KC_AUX_L_EXT, aux + KC_AUX_F_EXT);
    aux[KC_AUX_V_GG] = 0.0;
    if (s->mu > 0.0 && s->gradient) { /* forces and torques discarded: only the potential */
        double r_B[3], g_B[3] = {0.0, 0.0, 0.0}, F[3] = {0.0, 0.0, 0.0}, L[3] = {0.0, 0.0, 0.0};
        mat_vec(BN, x + X_R, r_B);
        aux[KC_AUX_V_GG] = gravity_gradient(s, r_B, g_B, F, L, NULL, NULL) + s->mu * m_sc / sqrt(dot3(r_CN, r_CN));
    }
    /* the command and the torque applied over the step that starts here */
    motor_commands(s, t, motor);
    limit_motor_torques(s, motor, theta_dot, motor + n);
}

static void write_row(kc_sim *s, long k) {
    int nx = kc_sim_nx(s);
    size_t n = (size_t)s->model->n_total, n2 = (size_t)k * 2 * n;
    s->out_t[k] = s->t;
    kc_sim_record(s, s->t, s->x, s->out_x + (size_t)k * nx, s->out_aux + (size_t)k * KC_AUX_N,
                  s->out_ref + n2, s->out_motor + n2);
    if (n && s->model->locked) memcpy(s->out_locked + (size_t)k * n, s->model->locked, n);
    if (s->in.n_loads)
        kc_sim_load_row(s, s->t, s->x, s->out_loads + (size_t)k * s->in.n_loads * KC_LOAD_ROW);
}

/* Scales of the watched quantities, from row 0: E_orb the larger of its two
 * terms (E_orb itself may be near zero), H_orb_N m |r_CN| |v_CN|, E_rot its
 * value; H_rot_N |H_rot_N(0)|, raised at each row to sqrt(2 E_rot I_scale),
 * the largest |H| the rotational energy allows.  A zero scale turns its watch off. */
static void watch_scales(kc_sim *s, const double *a) {
    double m = a[KC_AUX_M_SC], r = sqrt(dot3(a + KC_AUX_R_CN, a + KC_AUX_R_CN));
    double v2 = dot3(a + KC_AUX_V_CN, a + KC_AUX_V_CN);
    s->watch_scale[0] = fmax(0.5 * m * v2, s->mu > 0.0 ? s->mu * m / r : 0.0);
    s->watch_scale[1] = m * r * sqrt(v2);
    s->watch_scale[2] = fabs(a[KC_AUX_E_ROT]);
    s->watch_scale[3] = sqrt(dot3(a + KC_AUX_H_ROT, a + KC_AUX_H_ROT));
    for (int q = 0; q < 4; ++q)
        if (!(s->watch_scale[q] > 0.0) && q != 3) s->watching &= ~(1 << q);
}

/* the divergence watch between rows k - 1 and k; 0 or KC_ERR_DRIFT */
static int watch_row(kc_sim *s, const double *a) {
    const double *p = a - KC_AUX_N;
    double steps = (double)(s->step - s->row_step);
    static const int at[4] = {KC_AUX_E_ORB, KC_AUX_H_ORB, KC_AUX_E_ROT, KC_AUX_H_ROT};
    double scale[4] = {s->watch_scale[0], s->watch_scale[1], s->watch_scale[2],
                       fmax(s->watch_scale[3], sqrt(2.0 * fmax(fmax(a[KC_AUX_E_ROT], p[KC_AUX_E_ROT]), 0.0)
                                                      * s->I_scale))};
    for (int q = 0; q < 4; ++q) {
        if (!(s->watching & (1 << q)) || !(scale[q] > 0.0)) continue;
        double d;
        if (q == 0 || q == 2) d = fabs(a[at[q]] - p[at[q]]);
        else {
            double dv[3] = {a[at[q]] - p[at[q]], a[at[q] + 1] - p[at[q] + 1], a[at[q] + 2] - p[at[q] + 2]};
            d = sqrt(dot3(dv, dv));
        }
        double change = d / (scale[q] * steps);
        if (!(change <= s->drift_bound)) { /* also NaN */
            s->failed_what = 1 << q;
            s->failed_change = change;
            return KC_ERR_DRIFT;
        }
    }
    return 0;
}

static int record_row(kc_sim *s) {
    long k = s->next_row;
    write_row(s, k);
    s->next_row = k + 1;
    int rc = 0;
    if (s->watching) {
        if (k == 0) watch_scales(s, s->out_aux + (size_t)k * KC_AUX_N);
        else if (s->step > s->row_step) rc = watch_row(s, s->out_aux + (size_t)k * KC_AUX_N);
    }
    s->row_step = s->step;
    if (rc) s->failed_t = s->t;
    return rc;
}

/* ---- steps ---------------------------------------------------------------- */

static int all_finite(const double *x, int nx) {
    for (int i = 0; i < nx; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* after a full step only, as Basilisk does */
static void switch_mrp(double *x) {
    if (dot3(x + X_SIGMA, x + X_SIGMA) > 1.0) mrp_shadow(x + X_SIGMA);
}

static void sample_controller(kc_sim *s) {
    if (s->controller && s->ctrl_period > 0.0)
        control_torque(s, s->x + X_SIGMA, s->x + X_OMEGA, s->L_hold);
}

/* classic RK4 from (t, x) over h, into xnew */
static int rk4_step(kc_sim *s, double t, double h, const double *x, double *xnew) {
    int nx = kc_sim_nx(s), rc;
    double *k1 = s->k[0], *k2 = s->k[1], *k3 = s->k[2], *k4 = s->k[3];
    double *xt = s->xtmp;
    if ((rc = derivative(s, t, x, k1))) return rc;
    for (int i = 0; i < nx; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
    if ((rc = derivative(s, t + 0.5 * h, xt, k2))) return rc;
    for (int i = 0; i < nx; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
    if ((rc = derivative(s, t + 0.5 * h, xt, k3))) return rc;
    for (int i = 0; i < nx; ++i) xt[i] = x[i] + h * k3[i];
    if ((rc = derivative(s, t + h, xt, k4))) return rc;
    for (int i = 0; i < nx; ++i) xnew[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    return 0;
}

static int advance_rk4(kc_sim *s, long max_steps) {
    int nx = kc_sim_nx(s);
    double *x = s->x, *xnew = s->xnew;
    long budget = max_steps;
    while (s->step < s->n_steps) {
        if (s->pause_step > 0 && s->step >= s->pause_step) return KC_PAUSED;
        if (max_steps > 0 && budget-- == 0) return KC_MORE;
        long j = s->step;
        /* time from the step count, not accumulated, so rows sit on the grid */
        double t = (double)j * s->dt;
        double h = (j == s->n_steps - 1) ? s->last_h : s->dt;
        if (s->hinges.act) hold_motor_torques(s, t, x);
        int rc = rk4_step(s, t, h, x, xnew);
        if (rc) { s->failed_t = t; return rc; }
        if (!all_finite(xnew, nx)) { /* keep the bad state for the report */
            memcpy(x, xnew, sizeof(double) * (size_t)nx);
            s->failed_t = t;
            return KC_ERR_NONFINITE;
        }
        memcpy(x, xnew, sizeof(double) * (size_t)nx);
        switch_mrp(x);
        s->step = j + 1;
        s->t = (s->step == s->n_steps) ? s->duration : (double)s->step * s->dt;
        /* a held torque is sampled at the step boundary, before the row that shows it */
        if (s->ctrl_stride > 0 && s->step % s->ctrl_stride == 0) sample_controller(s);
        if (s->step % s->out_stride == 0 || s->step == s->n_steps)
            if ((rc = record_row(s))) return rc;
    }
    return KC_DONE;
}

/* Dormand-Prince 5(4) tableau */
static const double DP_C[7] = {0.0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1.0, 1.0};
static const double DP_A[7][6] = {
    {0},
    {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84},
};
/* fifth-order weights minus fourth-order weights */
static const double DP_E[7] = {71.0 / 57600, 0.0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200,
                               22.0 / 525, -1.0 / 40};

/* one trial step; returns the error norm in *err (<= 1: accept) */
static int dopri5_step(kc_sim *s, double t, double h, double *err) {
    int nx = kc_sim_nx(s), rc;
    double *x = s->x, *xt = s->xtmp, *xnew = s->xnew;
    if (s->hinges.act) { /* a held torque that changes at this step makes the FSAL derivative stale */
        memcpy(s->u_prev, s->u_held, sizeof(double) * (size_t)s->model->n_total);
        hold_motor_torques(s, t, x);
        if (memcmp(s->u_prev, s->u_held, sizeof(double) * (size_t)s->model->n_total)) s->k1_valid = 0;
    }
    if (!s->k1_valid) {
        if ((rc = derivative(s, t, x, s->k[0]))) return rc;
        s->k1_valid = 1;
    }
    for (int st = 1; st < 7; ++st) {
        memcpy(xt, x, sizeof(double) * (size_t)nx);
        for (int j = 0; j < st; ++j) {
            double a = h * DP_A[st][j];
            const double *kj = s->k[j];
            for (int i = 0; i < nx; ++i) xt[i] += a * kj[i];
        }
        if (st == 6) memcpy(xnew, xt, sizeof(double) * (size_t)nx); /* FSAL: stage 7 is at x5 */
        if ((rc = derivative(s, t + DP_C[st] * h, xt, s->k[st]))) return rc;
    }
    double e = 0.0;
    for (int i = 0; i < nx; ++i) {
        double d = 0.0;
        for (int j = 0; j < 7; ++j) d += DP_E[j] * s->k[j][i];
        d *= h;
        double scale = s->atol + s->rtol * fmax(fabs(x[i]), fabs(xnew[i]));
        double q = fabs(d) / scale;
        if (!(q <= e)) e = q; /* NaN-propagating max */
    }
    *err = e;
    return 0;
}

/* the adaptive loops: a pause within round-off of where the steps landed (a recorded row) is here */
static int pause_reached(const kc_sim *s) {
    return s->t_pause > 0.0 && s->t >= s->t_pause - 1e-12 * fmax(1.0, fabs(s->t_pause));
}

/* the adaptive loops land on the next recorded time, controller sample or pause */
static double step_target(const kc_sim *s) {
    double target = s->t_out[s->next_row];
    if (s->controller && s->ctrl_period > 0.0 && s->next_sample < target) target = s->next_sample;
    if (s->t_pause > 0.0 && s->t_pause < target) target = s->t_pause;
    return target;
}

/* the adaptive loops' step from s->t: the proposed s->h, or, when that reaches the step
 * target (to round-off), exactly what is left to it (*clipped = 1: the step then lands on
 * the target itself, not on t + h).  Returns the target. */
static double step_to_target(const kc_sim *s, double *h, int *clipped) {
    double target = step_target(s);
    *h = s->h;
    *clipped = 0;
    if (s->t + *h >= target - 1e-12 * fabs(target) - 1e-300) { *h = target - s->t; *clipped = 1; }
    return target;
}

/* 1 (with failed_t set: the run stops there, KC_ERR_STEP) when a step h from s->t has
 * vanished below round-off or is NaN; checked on the step a loop is about to take, after
 * any change of its own (radau5's equal steps) */
static int step_vanished(kc_sim *s, double h) {
    if (h > 1e-14 * fmax(1.0, fabs(s->t))) return 0;
    s->failed_t = s->t;
    return 1;
}

/* after an adaptive step: a sample within round-off of where the step landed
 * (a recorded row) is due now; 1 when the held torque was sampled */
static int sample_if_due(kc_sim *s) {
    if (!(s->controller && s->ctrl_period > 0.0) || s->t < s->next_sample - 1e-12 * fmax(1.0, s->next_sample))
        return 0;
    sample_controller(s);
    long k = (long)floor(s->t / s->ctrl_period + 0.5) + 1;
    s->next_sample = (double)k * s->ctrl_period;
    return 1;
}

static int advance_dopri5(kc_sim *s, long max_steps) {
    int nx = kc_sim_nx(s);
    long budget = max_steps;
    while (s->next_row < s->n_out) {
        if (pause_reached(s)) return KC_PAUSED;
        if (max_steps > 0 && budget-- == 0) return KC_MORE;
        double h, t = s->t;
        int clipped;
        double target = step_to_target(s, &h, &clipped);
        if (step_vanished(s, h)) return KC_ERR_STEP;
        double err;
        int rc = dopri5_step(s, t, h, &err);
        if (rc) { s->failed_t = t; return rc; }
        double fac = (err == 0.0) ? 5.0 : 0.9 * pow(err, -0.2);
        if (!(err <= 1.0)) { /* reject (also when err is NaN) */
            s->rejected++;
            s->h = h * (isfinite(fac) ? fmax(0.2, fmin(1.0, fac)) : 0.2);
            continue;
        }
        memcpy(s->x, s->xnew, sizeof(double) * (size_t)nx);
        memcpy(s->k[0], s->k[6], sizeof(double) * (size_t)nx); /* FSAL */
        s->t = clipped ? target : t + h;
        s->step++;
        double h_next = h * fmin(5.0, fmax(0.2, fac));
        s->h = clipped ? fmax(h_next, s->h) : h_next;
        if (dot3(s->x + X_SIGMA, s->x + X_SIGMA) > 1.0) {
            switch_mrp(s->x);
            s->k1_valid = 0;
        }
        if (!all_finite(s->x, nx)) { s->failed_t = s->t; return KC_ERR_NONFINITE; }
        if (sample_if_due(s)) s->k1_valid = 0;
        if (s->t >= s->t_out[s->next_row] && (rc = record_row(s))) return rc;
    }
    return KC_DONE;
}

/* ---- radau5: Radau IIA of order 5 for stiff chains ------------------------
 *
 * Hairer & Wanner, Solving ODEs II (2nd ed.), Sec. IV.8, and their code
 * RADAU5: the three-stage collocation method at c = (4 - sqrt 6)/10,
 * (4 + sqrt 6)/10, 1, solved by simplified Newton with the exact Jacobian
 * J = d xdot / d x at the step's start (kc_sim_jacobian); T^-1 A^-1 T splits
 * the 3 nx system into one real matrix (gamma/h I - J) and one complex
 * ((alpha + i beta)/h I - J), factored by lu.c.  Error estimate, Newton stop,
 * Gustafsson's predictive step control and the rules for keeping J and the
 * factors are RADAU5's (7 iterations, safety 0.9, steps shrunk by at most 5
 * and grown by at most 8, the step kept when the new one is within 1-1.2
 * times it), with J kept while Newton contracts by 0.1 or better (RADAU5's
 * advice when J is costly: here each new J means new factors, the cost that
 * dominates; on the 64-subpanel panel 0.1 takes 3 Jacobians and 36
 * factorizations over 60 s where its default 0.001 took 76 and 104).
 * Every stage is the loop's derivative() at its own time, so profiles, the
 * controller, motor limits and friction enter as in the explicit loops.
 *
 * The kinematic rows r' = v and theta' = theta_dot are exact and linear, so
 * they are eliminated from each Newton matrix (a Schur complement, exact
 * algebra): g z_p - z_v(p) = r_p gives z_p = (r_p + z_v(p)) / g, and the
 * matrices left have m = 9 + n_total rows instead of 12 + 2 n_total
 * (RADAU5's M1 reduction for second-order systems, here with the MRP rows kept). */

#define RD_NIT 7
#define RD_THET 0.1
#define RD_SAFE 0.9
#define RD_FACL 5.0        /* h may shrink by at most this ... */
#define RD_FACR 0.125      /* ... and grow by at most 1 / this per step */
#define RD_QUOT1 1.0
#define RD_QUOT2 1.2
#define RD_UROUND 1e-16

static const double RD_T[3][3] = {
    {9.1232394870892942792e-02, -0.14125529502095420843, -3.0029194105147424492e-02},
    {0.24171793270710701896, 0.20412935229379993199, 0.38294211275726193779},
    {0.96604818261509293619, 1.0, 0.0}};
static const double RD_TI[3][3] = {
    {4.3255798900631553510, 0.33919925181580986954, 0.54177053993587487119},
    {-4.1787185915519047273, -0.32768282076106238708, 0.47662355450055045196},
    {-0.50287263494578687595, 2.5719269498556054292, -0.59603920482822492497}};

/* the method's constants: nodes, the eigenvalues gamma, alpha +- i beta of A^-1, the error weights */
typedef struct { double c1, c2, c1m1, c2m1, c1mc2, gamma, alpha, beta, dd1, dd2, dd3; } rd_consts;

static rd_consts radau_consts(void) {
    rd_consts k;
    double sq6 = sqrt(6.0), c81 = cbrt(81.0), c9 = cbrt(9.0);
    k.c1 = (4.0 - sq6) / 10.0;
    k.c2 = (4.0 + sq6) / 10.0;
    k.c1m1 = k.c1 - 1.0;
    k.c2m1 = k.c2 - 1.0;
    k.c1mc2 = k.c1 - k.c2;
    k.dd1 = -(13.0 + 7.0 * sq6) / 3.0;
    k.dd2 = (-13.0 + 7.0 * sq6) / 3.0;
    k.dd3 = -1.0 / 3.0;
    double u1 = (6.0 + c81 - c9) / 30.0, al = (12.0 - c81 + c9) / 60.0, be = (c81 + c9) * sqrt(3.0) / 60.0;
    double cno = al * al + be * be;
    k.gamma = 1.0 / u1;
    k.alpha = al / cno;
    k.beta = be / cno;
    return k;
}

/* the reduced unknowns: a < 9 is x[3 + a] (v, sigma, omega), a >= 9 is theta_dot[a - 9];
 * the position whose velocity is reduced unknown a (-1: none) */
static int rd_full(int n, int a) { return a < 9 ? 3 + a : X_THETA + n + (a - 9); }
static int rd_position(int a) { return a < 3 ? a : (a >= 9 ? X_THETA + (a - 9) : -1); }

size_t kc_sim_implicit_doubles(const kc_model *m) {
    size_t n = (size_t)m->n_total, nx = 12 + 2 * n, mm = 9 + n;
    return nx * nx + 3 * mm * mm + 10 * nx + 2 * mm;
}

size_t kc_sim_implicit_ints(const kc_model *m) { return 2 * (9 + (size_t)m->n_total) + (size_t)m->n_total; }

static void radau_carve(kc_sim *s) {
    kc_radau *r = &s->radau;
    size_t n = (size_t)s->model->n_total, nx = 12 + 2 * n, mm = 9 + n;
    double *p = s->implicit;
    r->J = p; p += nx * nx;
    r->E1 = p; p += mm * mm;
    r->E2r = p; p += mm * mm;
    r->E2i = p; p += mm * mm;
    for (int i = 0; i < 3; ++i) {
        r->z[i] = p; p += nx;
        r->w[i] = p; p += nx;
        r->cont[i] = p; p += nx;
    }
    r->scal = p; p += nx;
    r->rq = p; p += mm;
    r->rqi = p;
    r->piv1 = s->implicit_ints;
    r->piv2 = s->implicit_ints + mm;
    r->locked_jac = s->implicit_ints + 2 * mm;
}

/* J was taken with other hinges locked than now (a lock event, flight software) */
static int radau_locks_changed(const kc_sim *s) {
    const kc_model *m = s->model;
    for (int i = 0; i < m->n_total; ++i)
        if ((m->locked && m->locked[i]) != s->radau.locked_jac[i]) return 1;
    return 0;
}

/* the factors of g I - J (real g = gamma / h) and (a + i b) I - J, reduced (see above) */
static int radau_factor(kc_sim *s, double g, double a, double b) {
    kc_radau *r = &s->radau;
    const int n = s->model->n_total, nx = kc_sim_nx(s), m = 9 + n;
    double d = a * a + b * b, inv_r = a / d, inv_i = -b / d; /* 1 / (a + i b) */
    for (int i = 0; i < m; ++i) {
        const double *Ji = r->J + (size_t)rd_full(n, i) * nx;
        double *e1 = r->E1 + (size_t)i * m, *er = r->E2r + (size_t)i * m, *ei = r->E2i + (size_t)i * m;
        for (int j = 0; j < m; ++j) {
            double jq = Ji[rd_full(n, j)];
            int p = rd_position(j);
            double jp = p >= 0 ? Ji[p] : 0.0;
            e1[j] = -jq - jp / g;
            er[j] = -jq - jp * inv_r;
            ei[j] = -jp * inv_i;
        }
        e1[i] += g;
        er[i] += a;
        ei[i] += b;
    }
    if (kc_lu_factor(m, r->E1, r->piv1)) return 1;
    if (kc_lu_factor_complex(m, r->E2r, r->E2i, r->piv2)) return 1;
    r->n_lu++;
    return 0;
}

/* x1 <- (g I - J)^-1 x1 with the real factors */
static void radau_solve_real(kc_sim *s, double g, double *x1) {
    kc_radau *r = &s->radau;
    const int n = s->model->n_total, nx = kc_sim_nx(s), m = 9 + n;
    for (int i = 0; i < m; ++i) { /* r_Q + J_QP r_P / g */
        const double *Ji = r->J + (size_t)rd_full(n, i) * nx;
        double acc = x1[rd_full(n, i)], jp = 0.0;
        for (int p = 0; p < 3; ++p) jp += Ji[p] * x1[p];
        for (int p = 0; p < n; ++p) jp += Ji[X_THETA + p] * x1[X_THETA + p];
        r->rq[i] = acc + jp / g;
    }
    kc_lu_solve(m, r->E1, r->piv1, r->rq);
    for (int i = 0; i < m; ++i) {
        int f = rd_full(n, i), p = rd_position(i);
        x1[f] = r->rq[i];
        if (p >= 0) x1[p] = (x1[p] + r->rq[i]) / g;
    }
}

/* (x2 + i x3) <- ((a + i b) I - J)^-1 (x2 + i x3) with the complex factors */
static void radau_solve_complex(kc_sim *s, double a, double b, double *x2, double *x3) {
    kc_radau *r = &s->radau;
    const int n = s->model->n_total, nx = kc_sim_nx(s), m = 9 + n;
    double d = a * a + b * b, inv_r = a / d, inv_i = -b / d;
    for (int i = 0; i < m; ++i) {
        const double *Ji = r->J + (size_t)rd_full(n, i) * nx;
        double pr = 0.0, pi = 0.0;
        for (int p = 0; p < 3; ++p) { pr += Ji[p] * x2[p]; pi += Ji[p] * x3[p]; }
        for (int p = 0; p < n; ++p) { pr += Ji[X_THETA + p] * x2[X_THETA + p]; pi += Ji[X_THETA + p] * x3[X_THETA + p]; }
        int f = rd_full(n, i);
        r->rq[i] = x2[f] + pr * inv_r - pi * inv_i;
        r->rqi[i] = x3[f] + pr * inv_i + pi * inv_r;
    }
    kc_lu_solve_complex(m, r->E2r, r->E2i, r->piv2, r->rq, r->rqi);
    for (int i = 0; i < m; ++i) {
        int f = rd_full(n, i), p = rd_position(i);
        x2[f] = r->rq[i];
        x3[f] = r->rqi[i];
        if (p >= 0) { /* (r_p + z_v) / (a + i b) */
            double ur = x2[p] + r->rq[i], ui = x3[p] + r->rqi[i];
            x2[p] = ur * inv_r - ui * inv_i;
            x3[p] = ur * inv_i + ui * inv_r;
        }
    }
}

static double radau_norm(const kc_sim *s, const double *v, const double *scal) {
    int nx = kc_sim_nx(s);
    double e = 0.0;
    for (int i = 0; i < nx; ++i) { double q = v[i] / scal[i]; e += q * q; }
    return sqrt(e / nx);
}

/* outcome of one radau5 attempt */
#define RD_ACCEPT 0
#define RD_REJECT 1   /* error too large: *h_new proposed */
#define RD_NEWTON 2   /* Newton did not converge (or a stage failed): retry with h * *h_new */

/* One attempt from (s->t, s->x) over h: RD_ACCEPT with the new state in s->xnew,
 * or RD_REJECT / RD_NEWTON, and the proposed next step (RD_NEWTON: a factor)
 * in *h_new; a negative status is an error. */
static int radau5_attempt(kc_sim *s, double h, double *h_new, int *newt_out) {
    kc_radau *r = &s->radau;
    const rd_consts k = radau_consts();
    const int nx = kc_sim_nx(s);
    const double t = s->t, *x = s->x;
    double *xt = s->xtmp, *y0 = s->k[0];
    double **z = r->z, **w = r->w;
    int rc;
    if (s->hinges.act) { /* a held torque that changes at this step makes y0 stale */
        memcpy(s->u_prev, s->u_held, sizeof(double) * (size_t)s->model->n_total);
        hold_motor_torques(s, t, x);
        if (memcmp(s->u_prev, s->u_held, sizeof(double) * (size_t)s->model->n_total)) s->k1_valid = 0;
    }
    if (!s->k1_valid) {
        if ((rc = derivative(s, t, x, y0))) return rc;
        r->n_fev++;
        s->k1_valid = 1;
    }
    if (!r->jac_ok || radau_locks_changed(s)) {
        if ((rc = kc_sim_jacobian(s, t, x, r->J, NULL))) return rc;
        for (int i = 0; i < s->model->n_total; ++i)
            r->locked_jac[i] = s->model->locked && s->model->locked[i];
        r->n_jac++;
        r->jac_ok = 1;
        r->jac_fresh = 1;
        r->lu_ok = 0;
    }
    double g = k.gamma / h, a = k.alpha / h, b = k.beta / h;
    /* factors of a step equal to this one but for round-off (steps that divide
     * an output interval evenly) are kept: they are Newton's matrix, not the method */
    if (!r->lu_ok || !(fabs(h - r->h_lu) <= 1e-9 * h)) {
        if (radau_factor(s, g, a, b)) { /* singular: halve the step, at most 5 times in a row */
            if (++r->nsing >= 5) return KC_ERR_SINGULAR;
            r->lu_ok = 0;
            *h_new = 0.5;
            return RD_NEWTON;
        }
        r->nsing = 0;
        r->lu_ok = 1;
        r->h_lu = h;
    }
    const double gl = k.gamma / r->h_lu, al = k.alpha / r->h_lu, bl = k.beta / r->h_lu;
    for (int i = 0; i < nx; ++i) r->scal[i] = r->atol + r->rtol * fabs(x[i]);
    /* starting values: the last step's collocation polynomial, extrapolated */
    if (r->first || !r->cont_ok) {
        for (int j = 0; j < 3; ++j) {
            memset(z[j], 0, sizeof(double) * (size_t)nx);
            memset(w[j], 0, sizeof(double) * (size_t)nx);
        }
    } else {
        double c3q = h / r->h_old, c1q = k.c1 * c3q, c2q = k.c2 * c3q;
        for (int i = 0; i < nx; ++i) {
            double ak1 = r->cont[0][i], ak2 = r->cont[1][i], ak3 = r->cont[2][i];
            double z1 = c1q * (ak1 + (c1q - k.c2m1) * (ak2 + (c1q - k.c1m1) * ak3));
            double z2 = c2q * (ak1 + (c2q - k.c2m1) * (ak2 + (c2q - k.c1m1) * ak3));
            double z3 = c3q * (ak1 + (c3q - k.c2m1) * (ak2 + (c3q - k.c1m1) * ak3));
            z[0][i] = z1; z[1][i] = z2; z[2][i] = z3;
            for (int j = 0; j < 3; ++j) w[j][i] = RD_TI[j][0] * z1 + RD_TI[j][1] * z2 + RD_TI[j][2] * z3;
        }
    }
    /* simplified Newton */
    const double cs[3] = {k.c1, k.c2, 1.0};
    int newt = 0;
    double dynold = 0.0, thqold = 0.0;
    r->faccon = pow(fmax(r->faccon, RD_UROUND), 0.8);
    r->theta = RD_THET;
    for (;;) {
        if (newt >= RD_NIT) { *h_new = 0.5; return RD_NEWTON; }
        for (int j = 0; j < 3; ++j) {
            for (int i = 0; i < nx; ++i) xt[i] = x[i] + z[j][i];
            if (derivative(s, t + cs[j] * h, xt, z[j])) { *h_new = 0.5; return RD_NEWTON; }
        }
        r->n_fev += 3;
        for (int i = 0; i < nx; ++i) { /* T^-1 F - (A^-1 (x) I / h) W, transformed */
            double a1 = z[0][i], a2 = z[1][i], a3 = z[2][i];
            z[0][i] = RD_TI[0][0] * a1 + RD_TI[0][1] * a2 + RD_TI[0][2] * a3 - g * w[0][i];
            double s2 = RD_TI[1][0] * a1 + RD_TI[1][1] * a2 + RD_TI[1][2] * a3;
            double s3 = RD_TI[2][0] * a1 + RD_TI[2][1] * a2 + RD_TI[2][2] * a3;
            z[1][i] = s2 - (a * w[1][i] - b * w[2][i]);
            z[2][i] = s3 - (a * w[2][i] + b * w[1][i]);
        }
        radau_solve_real(s, gl, z[0]);
        radau_solve_complex(s, al, bl, z[1], z[2]);
        newt++;
        r->n_newton++;
        double dyno = 0.0;
        for (int i = 0; i < nx; ++i) {
            double q1 = z[0][i] / r->scal[i], q2 = z[1][i] / r->scal[i], q3 = z[2][i] / r->scal[i];
            dyno += q1 * q1 + q2 * q2 + q3 * q3;
        }
        dyno = sqrt(dyno / (3.0 * nx));
        if (!isfinite(dyno)) { *h_new = 0.5; return RD_NEWTON; }
        if (newt > 1 && newt < RD_NIT) { /* the contraction rate: diverging, or too slow to make it */
            double thq = dyno / dynold;
            r->theta = newt == 2 ? thq : sqrt(thq * thqold);
            thqold = thq;
            if (r->theta < 0.99) {
                r->faccon = r->theta / (1.0 - r->theta);
                double dyth = r->faccon * dyno * pow(r->theta, RD_NIT - 1 - newt) / r->fnewt;
                if (dyth >= 1.0) {
                    double qnewt = fmax(1e-4, fmin(20.0, dyth));
                    *h_new = 0.8 * pow(qnewt, -1.0 / (4.0 + RD_NIT - 1 - newt));
                    return RD_NEWTON;
                }
            } else { *h_new = 0.5; return RD_NEWTON; }
        }
        dynold = fmax(dyno, RD_UROUND);
        for (int i = 0; i < nx; ++i) {
            double f1 = w[0][i] + z[0][i], f2 = w[1][i] + z[1][i], f3 = w[2][i] + z[2][i];
            w[0][i] = f1; w[1][i] = f2; w[2][i] = f3;
            for (int j = 0; j < 3; ++j) z[j][i] = RD_T[j][0] * f1 + RD_T[j][1] * f2 + RD_T[j][2] * f3;
        }
        if (r->faccon * dyno <= r->fnewt) break;
    }
    *newt_out = newt;
    /* error estimate (RADAU5's estrad): (gamma/h I - J)^-1 (y0 + sum_i e_i Z_i / h) */
    double *e = w[0], *f2 = w[1];
    for (int i = 0; i < nx; ++i) {
        f2[i] = (k.dd1 * z[0][i] + k.dd2 * z[1][i] + k.dd3 * z[2][i]) / h;
        e[i] = f2[i] + y0[i];
    }
    radau_solve_real(s, gl, e);
    double err = radau_norm(s, e, r->scal);
    if (!(err < 1.0) && (r->first || r->reject)) { /* a stiff component can spoil it: once more through f */
        for (int i = 0; i < nx; ++i) xt[i] = x[i] + e[i];
        if (derivative(s, t, xt, e)) { *h_new = 0.5; return RD_NEWTON; }
        r->n_fev++;
        for (int i = 0; i < nx; ++i) e[i] += f2[i];
        radau_solve_real(s, gl, e);
        err = radau_norm(s, e, r->scal);
    }
    if (!isfinite(err)) { *h_new = 0.5; return RD_NEWTON; } /* before fmax, which drops a NaN */
    err = fmax(err, 1e-10);
    double fac = fmin(RD_SAFE, RD_SAFE * (1.0 + 2.0 * RD_NIT) / (newt + 2.0 * RD_NIT));
    double quot = fmax(RD_FACR, fmin(RD_FACL, pow(err, 0.25) / fac));
    if (err >= 1.0) {
        *h_new = h / quot;
        return RD_REJECT;
    }
    if (r->n_accepted > 0) { /* Gustafsson's predictive controller */
        double facgus = (r->h_acc / h) * pow(err * err / r->err_acc, 0.25) / RD_SAFE;
        facgus = fmax(RD_FACR, fmin(RD_FACL, facgus));
        quot = fmax(quot, facgus);
    }
    r->h_acc = h;
    r->err_acc = fmax(1e-2, err);
    *h_new = h / quot;
    for (int i = 0; i < nx; ++i) s->xnew[i] = x[i] + z[2][i];
    /* the collocation polynomial, for the next step's starting values */
    for (int i = 0; i < nx; ++i) {
        double c1 = (z[1][i] - z[2][i]) / k.c2m1;
        double ak = (z[0][i] - z[1][i]) / k.c1mc2;
        double acont3 = (ak - z[0][i] / k.c1) / k.c2;
        double c2 = (ak - c1) / k.c1m1;
        r->cont[0][i] = c1;
        r->cont[1][i] = c2;
        r->cont[2][i] = c2 - acont3;
    }
    return RD_ACCEPT;
}

/* after a rejection: keep J if it is the one at this step's start, else take it anew */
static void radau_after_reject(kc_radau *r) {
    r->reject = 1;
    if (!r->jac_fresh) r->jac_ok = 0;
}

static int advance_radau5(kc_sim *s, long max_steps) {
    kc_radau *r = &s->radau;
    int nx = kc_sim_nx(s);
    long budget = max_steps;
    while (s->next_row < s->n_out) {
        if (pause_reached(s)) return KC_PAUSED;
        if (max_steps > 0 && budget-- == 0) return KC_MORE;
        double h, t = s->t;
        int clipped;
        double target = step_to_target(s, &h, &clipped);
        if (!clipped) { /* equal steps to the target, none longer than proposed: the same step, and
                         * so the same factors, all the way (clipping only the last would refactor twice) */
            double q = ceil((target - t) / h * (1.0 - 1e-12));
            h = (target - t) / q;
        }
        if (step_vanished(s, h)) return KC_ERR_STEP;
        double h_new = h;
        int newt = 0;
        int rc = radau5_attempt(s, h, &h_new, &newt);
        if (rc < 0) { s->failed_t = t; return rc; }
        if (rc == RD_NEWTON) {
            s->rejected++;
            s->h = h * h_new;
            radau_after_reject(r);
            continue;
        }
        if (rc == RD_REJECT) {
            s->rejected++;
            s->h = r->first ? 0.1 * h : h_new;
            radau_after_reject(r);
            continue;
        }
        memcpy(s->x, s->xnew, sizeof(double) * (size_t)nx);
        s->k1_valid = 0;
        s->t = clipped ? target : t + h;
        s->step++;
        r->n_accepted++;
        r->first = 0;
        r->h_old = h;
        r->cont_ok = 1;
        r->jac_fresh = 0;
        if (r->reject) h_new = fmin(h_new, h);
        r->reject = 0;
        /* keep h (and so the factors) when the new one is within quot1-quot2 times it
         * and Newton converged fast; take a new J unless it did */
        double qt = h_new / h;
        if (!(r->theta <= RD_THET && qt >= RD_QUOT1 && qt <= RD_QUOT2)) {
            if (!(r->theta <= RD_THET)) r->jac_ok = 0;
        } else h_new = h;
        s->h = clipped ? fmax(h_new, s->h) : h_new;
        if (dot3(s->x + X_SIGMA, s->x + X_SIGMA) > 1.0) { /* a jump of sigma: start afresh */
            switch_mrp(s->x);
            r->jac_ok = 0;
            r->cont_ok = 0;
        }
        if (!all_finite(s->x, nx)) { s->failed_t = s->t; return KC_ERR_NONFINITE; }
        sample_if_due(s);
        if (s->t >= s->t_out[s->next_row] && (rc = record_row(s))) return rc;
    }
    return KC_DONE;
}

static void radau_restart(kc_sim *s) {
    kc_radau *r = &s->radau;
    r->jac_ok = 0;
    r->cont_ok = 0;
}

static void radau_start(kc_sim *s) {
    kc_radau *r = &s->radau;
    memset(&r->h_lu, 0, sizeof *r - offsetof(kc_radau, h_lu));
    /* RADAU5's reading of the tolerances: the error estimate is of lower order */
    r->rtol = 0.1 * pow(s->rtol, 2.0 / 3.0);
    r->atol = r->rtol * (s->atol / s->rtol);
    r->fnewt = fmax(10.0 * RD_UROUND / r->rtol, fmin(0.03, sqrt(r->rtol)));
    r->faccon = 1.0;
    r->first = 1;
}

void kc_sim_set_state(kc_sim *s, const double *x) {
    memcpy(s->x, x, sizeof(double) * (size_t)kc_sim_nx(s));
    switch_mrp(s->x);
    s->k1_valid = 0;
    radau_restart(s);
}

void kc_sim_inputs_changed(kc_sim *s) {
    s->k1_valid = 0; /* radau5 takes J anew if the locks changed (radau_locks_changed) */
    hold_motor_torques(s, s->t, s->x);
    if (s->next_row > 0 && s->out_t[s->next_row - 1] == s->t) {
        write_row(s, s->next_row - 1);
        if (s->next_row == 1 && s->watching) watch_scales(s, s->out_aux); /* row 0 changed */
    }
}

int kc_sim_start(kc_sim *s, const double *x0) {
    int nx = kc_sim_nx(s);
    memcpy(s->x, x0, sizeof(double) * (size_t)nx);
    switch_mrp(s->x);
    s->t = 0.0;
    s->step = 0;
    s->rejected = 0;
    s->next_row = 0;
    s->h = s->dt;
    s->k1_valid = 0;
    s->failed_t = 0.0;
    s->failed_what = 0;
    s->failed_change = 0.0;
    s->row_step = 0;
    s->watching = s->watch;
    s->L_hold[0] = s->L_hold[1] = s->L_hold[2] = 0.0;
    for (int i = 0; i < s->model->n_total; ++i) s->stribeck[i] = 0;
    hold_motor_torques(s, 0.0, s->x);
    sample_controller(s);
    s->next_sample = s->ctrl_period > 0.0 ? s->ctrl_period : 0.0;
    if (s->method == KC_RADAU5) radau_start(s);
    if (!all_finite(s->x, nx)) return KC_ERR_NONFINITE;
    return record_row(s);
}

int kc_sim_advance(kc_sim *s, long max_steps) {
    if (s->method == KC_RADAU5) return advance_radau5(s, max_steps);
    return s->method == KC_DOPRI5 ? advance_dopri5(s, max_steps) : advance_rk4(s, max_steps);
}

/* ---- the Jacobian of the state derivative ------------------------------------ */

/* d([BN] v)/d sigma (transpose = 0) or d([BN]^T v)/d sigma (transpose = 1), column k for sigma_k:
 * [BN] v = v + P, P = (8 [s~]^2 v - 4 g (1 - s^2) [s~] v) / (1 + s^2)^2, g = +1 ([BN]) or -1 ([NB]) */
static void dcm_vec_jacobian(const double s[3], const double v[3], int transpose, double J[9]) {
    const double g = transpose ? -1.0 : 1.0, s2 = dot3(s, s), d = 1.0 + s2, c = 1.0 - s2, sv = dot3(s, v);
    double Sv[3], SSv[3], P[3];
    cross3(s, v, Sv);
    cross3(s, Sv, SSv);
    for (int i = 0; i < 3; ++i) P[i] = (8.0 * SSv[i] - 4.0 * g * c * Sv[i]) / (d * d);
    const double vt[9] = {0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0};
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) {
            /* d [s~]^2 v = (s.v) I + s v^T - 2 v s^T;  d (1 - s^2) [s~] v = -2 [s~]v s^T - (1 - s^2) [v~] */
            double dSS = (i == k ? sv : 0.0) + s[i] * v[k] - 2.0 * v[i] * s[k];
            double dcS = -2.0 * Sv[i] * s[k] - c * vt[3 * i + k];
            J[3 * i + k] = (8.0 * dSS - 4.0 * g * dcS) / (d * d) - 4.0 * P[i] * s[k] / d;
        }
}

/* d sigma_dot / d sigma and d sigma_dot / d omega of mrp_rate */
static void mrp_rate_jacobian(const double s[3], const double w[3], double Js[9], double Jw[9]) {
    const double s2 = dot3(s, s), sw = dot3(s, w);
    const double st[9] = {0.0, -s[2], s[1], s[2], 0.0, -s[0], -s[1], s[0], 0.0};
    const double wt[9] = {0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0};
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) {
            const double id = i == k ? 1.0 : 0.0;
            Jw[3 * i + k] = 0.25 * ((1.0 - s2) * id + 2.0 * st[3 * i + k] + 2.0 * s[i] * s[k]);
            Js[3 * i + k] = 0.25 * (-2.0 * w[i] * s[k] - 2.0 * wt[3 * i + k] + 2.0 * sw * id + 2.0 * s[i] * w[k]);
        }
}

/* d(-v / |v|^2)/dv, the shadow set's map */
static void shadow_jacobian(const double v[3], double J[9]) {
    const double v2 = dot3(v, v);
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) J[3 * i + k] = (2.0 * v[i] * v[k] - (i == k ? v2 : 0.0)) / (v2 * v2);
}

/* d sigma_BR / d sigma_BN of mrp_subtract, on the branch it takes (its shadow-set switches
 * are not differentiated: they change the MRPs of the same attitude) */
static void mrp_subtract_jacobian(const double sBN[3], const double sRN[3], double J[9]) {
    double b[3] = {sBN[0], sBN[1], sBN[2]}, Jb[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}, T[9];
    const double r2 = dot3(sRN, sRN);
    double den = 1.0 + r2 * dot3(b, b) + 2.0 * dot3(sRN, b);
    if (fabs(den) < 0.1) {
        shadow_jacobian(b, Jb);
        mrp_shadow(b);
        den = 1.0 + r2 * dot3(b, b) + 2.0 * dot3(sRN, b);
    }
    const double b2 = dot3(b, b);
    double out[3], bxr[3];
    cross3(b, sRN, bxr);
    for (int i = 0; i < 3; ++i) out[i] = ((1.0 - r2) * b[i] - (1.0 - b2) * sRN[i] + 2.0 * bxr[i]) / den;
    const double rt[9] = {0.0, -sRN[2], sRN[1], sRN[2], 0.0, -sRN[0], -sRN[1], sRN[0], 0.0};
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) {
            double dnum = (i == k ? 1.0 - r2 : 0.0) + 2.0 * sRN[i] * b[k] - 2.0 * rt[3 * i + k];
            double dden = 2.0 * r2 * b[k] + 2.0 * sRN[k];
            T[3 * i + k] = (dnum - out[i] * dden) / den;
        }
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            J[3 * i + k] = T[3 * i] * Jb[k] + T[3 * i + 1] * Jb[3 + k] + T[3 * i + 2] * Jb[6 + k];
    if (dot3(out, out) > 1.0) {
        double S[9];
        shadow_jacobian(out, S);
        memcpy(T, J, sizeof T);
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k)
                J[3 * i + k] = S[3 * i] * T[k] + S[3 * i + 1] * T[3 + k] + S[3 * i + 2] * T[6 + k];
    }
}

/* gravity_part and its tangent along (dR, dI, dg_C): F, tau and dF, dtau (dI may be NULL: zero) */
static void gravity_part_tangent(double mu, double m, const double I[9], const double dI[9], const double R[3],
                                 const double dR[3], const double g_C[3], const double dg_C[3], double F[3],
                                 double tau[3], double dF[3], double dtau[3]) {
    double IR[3], dIR[3], RxIR[3], t[3];
    const double r2 = dot3(R, R), r = sqrt(r2), r5 = r2 * r2 * r, dr2 = 2.0 * dot3(R, dR);
    mat_vec(I, R, IR);
    mat_vec(I, dR, dIR);
    if (dI) {
        mat_vec(dI, R, t);
        for (int i = 0; i < 3; ++i) dIR[i] += t[i];
    }
    const double a = I[0] + I[4] + I[8], da = dI ? dI[0] + dI[4] + dI[8] : 0.0;
    const double b = dot3(R, IR), db = dot3(dR, IR) + dot3(R, dIR);
    const double d_inv_r5 = -2.5 * dr2 / (r2 * r5);                  /* d (1 / r^5) */
    const double k_pm = -mu * m / (r2 * r), dk_pm = 1.5 * mu * m * dr2 / (r2 * r2 * r);
    const double q = 3.0 * a - 15.0 * b / r2, dq = 3.0 * da - 15.0 * (db / r2 - b * dr2 / (r2 * r2));
    const double k_r = -0.5 * mu * q / r5, dk_r = -0.5 * mu * (dq / r5 + q * d_inv_r5);
    const double k_i = -3.0 * mu / r5, dk_i = -3.0 * mu * d_inv_r5;
    for (int i = 0; i < 3; ++i) {
        F[i] = (k_pm + k_r) * R[i] + k_i * IR[i] - m * g_C[i];
        dF[i] = (dk_pm + dk_r) * R[i] + (k_pm + k_r) * dR[i] + dk_i * IR[i] + k_i * dIR[i] - m * dg_C[i];
    }
    cross3(R, IR, RxIR);
    cross3(dR, IR, dtau);
    cross3(R, dIR, t);
    for (int i = 0; i < 3; ++i) {
        tau[i] = 3.0 * mu / r5 * RxIR[i];
        dtau[i] = 3.0 * mu / r5 * (dtau[i] + t[i]) + 3.0 * mu * d_inv_r5 * RxIR[i];
    }
}

/* The tangent of gravity_gradient's F_B, L_B and hinge torques along dr_B, dg_B and, when
 * jrot >= 0, the rotation of bodies jrot.. of its chain about s_jrot through S_jrot (a change of
 * theta_jrot); after kinematics. */
static void gravity_gradient_tangent(const kc_sim *s, const double r_B[3], const double g_B[3],
                                     const double dr_B[3], const double dg_B[3], int jrot, double dF_B[3],
                                     double dL_B[3], double *du) {
    const kc_model *m = s->model;
    const kc_layout *w = &s->layout;
    double R[3], F[3], tau[3], dF[3], dtau[3], t[3];
    for (int i = 0; i < 3; ++i) R[i] = r_B[i] + m->hub_r_BcB_B[i];
    gravity_part_tangent(s->mu, m->hub_mass, m->hub_I_Bc_B, NULL, R, dr_B, g_B, dg_B, F, tau, dF, dtau);
    cross3(m->hub_r_BcB_B, dF, t);
    for (int i = 0; i < 3; ++i) { dF_B[i] = dF[i]; dL_B[i] = dtau[i] + t[i]; }
    for (int j = 0; j < m->n_total; ++j) du[j] = 0.0;
    for (int c = 0; c < m->n_chains; ++c) {
        const int first = m->chain_offset[c], end = m->chain_offset[c + 1];
        const int rot = jrot >= first && jrot < end;
        const double *bj = rot ? s->ws + w->hub + (size_t)jrot * w->body : NULL;
        double Fs[3] = {0.0, 0.0, 0.0}, Ns[3] = {0.0, 0.0, 0.0}, dFs[3] = {0.0, 0.0, 0.0}, dNs[3] = {0.0, 0.0, 0.0};
        for (int j = end - 1; j >= first; --j) {
            const double *b = s->ws + w->hub + (size_t)j * w->body;
            const double *r_Sc = b + w->r_sc, *r_S = b + w->r_s, *s_hat = b + w->s, *I = b + w->i_sc;
            double d_rSc[3] = {0.0, 0.0, 0.0}, d_rS[3] = {0.0, 0.0, 0.0}, d_s[3] = {0.0, 0.0, 0.0}, dI[9] = {0};
            double dRj[3], rxF[3], arm[3];
            if (rot && j >= jrot) {   /* s_j x v for directions, s_j x (p - r_{S_j}) for points */
                const double *ax = bj + w->s, *piv = bj + w->r_s;
                double p[3];
                for (int i = 0; i < 3; ++i) p[i] = r_Sc[i] - piv[i];
                cross3(ax, p, d_rSc);
                for (int i = 0; i < 3; ++i) p[i] = r_S[i] - piv[i];
                cross3(ax, p, d_rS);
                cross3(ax, s_hat, d_s);
                for (int col = 0; col < 3; ++col) {    /* [a~] I - I [a~] */
                    const double Ic[3] = {I[col], I[3 + col], I[6 + col]};
                    double aI[3];
                    cross3(ax, Ic, aI);
                    for (int i = 0; i < 3; ++i) dI[3 * i + col] += aI[i];
                }
                for (int row = 0; row < 3; ++row) {
                    double Ia[3];
                    cross3(I + 3 * row, ax, Ia);        /* row of I [a~]: I_row x a */
                    for (int k = 0; k < 3; ++k) dI[3 * row + k] -= Ia[k];
                }
            }
            for (int i = 0; i < 3; ++i) { R[i] = r_B[i] + r_Sc[i]; dRj[i] = dr_B[i] + d_rSc[i]; }
            gravity_part_tangent(s->mu, m->mass[j], I, dI, R, dRj, g_B, dg_B, F, tau, dF, dtau);
            cross3(r_Sc, F, rxF);
            for (int i = 0; i < 3; ++i) { Fs[i] += F[i]; Ns[i] += rxF[i] + tau[i]; dFs[i] += dF[i]; dNs[i] += dtau[i]; }
            cross3(d_rSc, F, t);
            for (int i = 0; i < 3; ++i) dNs[i] += t[i];
            cross3(r_Sc, dF, t);
            for (int i = 0; i < 3; ++i) dNs[i] += t[i];
            if (!(m->locked && m->locked[j])) {
                /* u_j = s_j . (Ns - r_S x Fs) */
                cross3(r_S, Fs, arm);
                for (int i = 0; i < 3; ++i) arm[i] = Ns[i] - arm[i];
                double dv[3], q[3];
                cross3(d_rS, Fs, q);
                cross3(r_S, dFs, dv);
                for (int i = 0; i < 3; ++i) dv[i] = dNs[i] - q[i] - dv[i];
                du[j] = dot3(d_s, arm) + dot3(s_hat, dv);
            }
        }
        for (int i = 0; i < 3; ++i) { dF_B[i] += dFs[i]; dL_B[i] += dNs[i]; }
    }
}

/* The tangent of body_loads' F_B, L_B and hinge torques (after kinematics and body_frames; the
 * loads as constant + profile + command, which depend on t only) along sigma_ksig (ksig 0..2:
 * components in N turn with the hub, d([BN] v) / d sigma) or, when jrot >= 0, along theta_jrot:
 * bodies jrot.. of its chain turn about s_jrot through S_jrot, so a point p of theirs moves by
 * s_jrot x (p - r_{S_jrot}) and a vector fixed in them (a body's axis, components in its frame) by
 * s_jrot x v; components in N do not turn.  A load changes the hinge torques on its body's path
 * (u_i = s_i . ((r_P - r_{S_i}) x F + T), i <= its body), the hub's force and its moment about B. */
static void body_loads_tangent(const kc_sim *s, double t, const double sigma[3], const double BN[9], int ksig,
                               int jrot, double dF_B[3], double dL_B[3], double *du) {
    const kc_model *m = s->model;
    const kc_layout *w = &s->layout;
    const double *bj = jrot >= 0 ? s->ws + w->hub + (size_t)jrot * w->body : NULL;
    const double *ax = bj ? bj + w->s : NULL, *piv = bj ? bj + w->r_s : NULL;
    for (int i = 0; i < 3; ++i) dF_B[i] = dL_B[i] = 0.0;
    for (int i = 0; i < m->n_total; ++i) du[i] = 0.0;
    for (int k = 0; k < s->in.n_loads; ++k) {
        const kc_body_load *ld = &s->in.loads[k];
        const int j = ld->body;
        int first = 0;
        if (j >= 0) {
            int c = 0;
            while (m->chain_offset[c + 1] <= j) ++c;
            first = m->chain_offset[c];
        }
        if (ax && (j < jrot || jrot < first)) continue;   /* body jrot is not on the load's path */
        double F[3], T[3], r_P[3], dF[3] = {0.0, 0.0, 0.0}, dT[3] = {0.0, 0.0, 0.0}, dr_P[3] = {0.0, 0.0, 0.0};
        double t1[3], t2[3];
        load_vectors(s, k, t, BN, NULL, F, T, r_P);
        if (ax) {
            for (int i = 0; i < 3; ++i) t1[i] = r_P[i] - piv[i];
            cross3(ax, t1, dr_P);
            if (!ld->F_in_N) cross3(ax, F, dF);
            if (!ld->T_in_N) cross3(ax, T, dT);
        } else if (ld->F_in_N || ld->T_in_N) {
            double Fc[3], Tc[3], J[9];
            load_components(s, k, t, Fc, Tc);
            if (ld->F_in_N) {
                dcm_vec_jacobian(sigma, Fc, 0, J);
                for (int i = 0; i < 3; ++i) dF[i] = J[3 * i + ksig];
            }
            if (ld->T_in_N) {
                dcm_vec_jacobian(sigma, Tc, 0, J);
                for (int i = 0; i < 3; ++i) dT[i] = J[3 * i + ksig];
            }
        } else {
            continue;
        }
        /* the hub: F, and r_P x F + T about B */
        cross3(dr_P, F, t1);
        cross3(r_P, dF, t2);
        for (int i = 0; i < 3; ++i) {
            dF_B[i] += dF[i];
            dL_B[i] += t1[i] + t2[i] + dT[i];
        }
        for (int i = first; i <= j; ++i) {
            if (m->locked && m->locked[i]) continue;
            const double *b = s->ws + w->hub + (size_t)i * w->body, *s_hat = b + w->s, *r_S = b + w->r_s;
            double d[3], dd[3], ds[3] = {0.0, 0.0, 0.0}, dr_S[3] = {0.0, 0.0, 0.0}, arm[3], darm[3];
            if (ax && i > jrot) {     /* hinge i turns with the bodies (at i = jrot it is the axis) */
                for (int q = 0; q < 3; ++q) t1[q] = r_S[q] - piv[q];
                cross3(ax, t1, dr_S);
                cross3(ax, s_hat, ds);
            }
            for (int q = 0; q < 3; ++q) { d[q] = r_P[q] - r_S[q]; dd[q] = dr_P[q] - dr_S[q]; }
            cross3(d, F, arm);
            cross3(dd, F, darm);
            cross3(d, dF, t2);
            for (int q = 0; q < 3; ++q) { arm[q] += T[q]; darm[q] += t2[q] + dT[q]; }
            du[i] += dot3(ds, arm) + dot3(s_hat, darm);
        }
    }
}

size_t kc_sim_jacobian_doubles(const kc_sim *s) {
    const size_t n = (size_t)s->model->n_total;
    return s->api->jacobian_workspace_doubles(s->model) + (6 + n) * (9 + 3 * n) + 3 * (6 + n);
}

/* the kernel's columns: omega_BN_B, theta, theta_dot, F_B, L_B, u */
#define JK_W 0
#define JK_TH 3
#define JK_THD(n) (3 + (n))
#define JK_F(n) (3 + 2 * (n))
#define JK_L(n) (6 + 2 * (n))
#define JK_U(n) (9 + 2 * (n))

/* column col of M (ld columns) += the state derivative's change for accelerations da (kernel
 * rows: rddot_BN_B, omegadot_BN_B, theta_ddot; stride apart): v_dot gets [NB] rddot_B */
static void add_acceleration_column(const double BN[9], int n, const double *da, size_t stride, double *M,
                                    int ld, int col) {
    double r[3] = {da[0], da[stride], da[2 * stride]}, rN[3];
    mat_T_vec(BN, r, rN);
    for (int i = 0; i < 3; ++i) {
        M[(size_t)(X_V + i) * ld + col] += rN[i];
        M[(size_t)(X_OMEGA + i) * ld + col] += da[(3 + i) * stride];
    }
    for (int i = 0; i < n; ++i) M[(size_t)(X_THETA + n + i) * ld + col] += da[(6 + i) * stride];
}

/* da = the kernel's d a / d (F_B, L_B, u) times (dF, dL, du) (du NULL: zero) */
static void load_column(const double *Jk, int n, const double dF[3], const double dL[3], const double *du, double *da) {
    const int ncol = 9 + 3 * n;
    for (int r = 0; r < 6 + n; ++r) {
        const double *row = Jk + (size_t)r * ncol;
        double acc = 0.0;
        for (int k = 0; k < 3; ++k) acc += row[JK_F(n) + k] * dF[k] + row[JK_L(n) + k] * dL[k];
        if (du)
            for (int j = 0; j < n; ++j) acc += row[JK_U(n) + j] * du[j];
        da[r] = acc;
    }
}

/* The Jacobian of kc_sim_derivative at (t, x); see integrator.h for what is and is not differentiated. */
int kc_sim_jacobian(kc_sim *s, double t, const double *x, double *A, double *B) {
    const kc_model *m = s->model;
    const int n = m->n_total, nx = kc_sim_nx(s), nu = 6 + n, ncol = 9 + 3 * n;
    const kc_hinges *h = &s->hinges;
    const double *sigma = x + X_SIGMA, *omega = x + X_OMEGA, *theta = x + X_THETA, *theta_dot = x + X_THETA + n;
    double *jws = s->jac_scratch, *Jk = jws + s->api->jacobian_workspace_doubles(m);
    double *da = Jk + (size_t)(6 + n) * ncol, *du = da + 6 + n, *thdd = du + 6 + n;
    double L_in[3], F_N[3], BN[9], F_B[3], L_B[3], g_N[3], rddot_B[3], acc[3], Jd[9];
    const double zero3[3] = {0.0, 0.0, 0.0};
    if (!jws) return KC_ERR_FACTOR;

    /* the stage's inputs as derivative() takes them, the Stribeck flags read, not changed */
    stage_motor_torques(s, t, s->u_stage);
    hinge_torques(s, t, s->u_stage, theta, theta_dot, s->rate_before, 0, s->u);
    hub_loads(s, t, x, L_in, F_N);
    stage_loads(s, t, x, L_in, F_N, NULL, BN, F_B, L_B, g_N);
    if (s->api->jacobian(m, s->ws, jws, omega, theta, theta_dot, F_B, L_B, s->u, rddot_B, acc, thdd, Jk) != 0)
        return KC_ERR_FACTOR;
    memset(A, 0, sizeof(double) * (size_t)nx * nx);
    if (B) memset(B, 0, sizeof(double) * (size_t)nx * nu);

    /* r_dot = v, theta_dot rows, sigma_dot = 1/4 [B(sigma)] omega */
    for (int i = 0; i < 3; ++i) A[(size_t)(X_R + i) * nx + X_V + i] = 1.0;
    for (int i = 0; i < n; ++i) A[(size_t)(X_THETA + i) * nx + X_THETA + n + i] = 1.0;
    {
        double Js[9], Jw[9];
        mrp_rate_jacobian(sigma, omega, Js, Jw);
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) {
                A[(size_t)(X_SIGMA + i) * nx + X_SIGMA + k] = Js[3 * i + k];
                A[(size_t)(X_SIGMA + i) * nx + X_OMEGA + k] = Jw[3 * i + k];
            }
    }
    /* the controller's torque (sampled at every stage; a held one is constant over the step) */
    double dLc_dsigma[9] = {0}, P_gain = 0.0;
    if (s->controller && !(s->ctrl_period > 0.0)) {
        mrp_subtract_jacobian(sigma, s->sigma_RN, dLc_dsigma);
        for (int k = 0; k < 9; ++k) dLc_dsigma[k] *= -s->K;
        P_gain = s->P;
    }
    /* omega: the kernel's columns, the controller's -P omega */
    for (int k = 0; k < 3; ++k) {
        double dL[3] = {0.0, 0.0, 0.0};
        dL[k] = -P_gain;
        load_column(Jk, n, zero3, dL, NULL, da);
        for (int r = 0; r < 6 + n; ++r) da[r] += Jk[(size_t)r * ncol + JK_W + k];
        add_acceleration_column(BN, n, da, 1, A, nx, X_OMEGA + k);
    }
    /* theta, theta_dot: the kernel's columns, the spring -k, the damper -c and the friction slope */
    for (int j = 0; j < n; ++j) {
        double slope = -h->c[j];
        if (h->act && kc_has_friction(&h->act[j]))
            slope += kc_friction_slope(&h->act[j], theta_dot[j], s->rate_before[j], s->stribeck[j]);
        for (int r = 0; r < 6 + n; ++r) {
            const double *row = Jk + (size_t)r * ncol;
            da[r] = row[JK_TH + j] - h->k[j] * row[JK_U(n) + j];
            du[r] = row[JK_THD(n) + j] + slope * row[JK_U(n) + j];
        }
        add_acceleration_column(BN, n, da, 1, A, nx, X_THETA + j);
        add_acceleration_column(BN, n, du, 1, A, nx, X_THETA + n + j);
    }
    /* sigma: F_B = [BN] F_N, the controller's -K sigma_BR, and v_dot = [NB] rddot_B */
    {
        double dF[9];
        dcm_vec_jacobian(sigma, F_N, 0, dF);
        dcm_vec_jacobian(sigma, rddot_B, 1, Jd);
        for (int k = 0; k < 3; ++k) {
            const double dFk[3] = {dF[k], dF[3 + k], dF[6 + k]}, dLk[3] = {dLc_dsigma[k], dLc_dsigma[3 + k], dLc_dsigma[6 + k]};
            load_column(Jk, n, dFk, dLk, NULL, da);
            add_acceleration_column(BN, n, da, 1, A, nx, X_SIGMA + k);
            for (int i = 0; i < 3; ++i) A[(size_t)(X_V + i) * nx + X_SIGMA + k] += Jd[3 * i + k];
        }
    }
    /* gravity: g_N = -mu r_CN / |r_CN|^3 at r_CN = r_BN + [NB] c_B(theta); with the gradient, each
     * body's share of F_B, L_B, u through r_B = [BN] r_BN, g_B = [BN] g_N and the bodies' frames */
    if (s->mu > 0.0) {
        const kc_layout *w = &s->layout;
        double m_sc, c_B[3], cdot_B[3], c_N[3], r_CN[3], G[9], dc_N[9], dcdth[3], r_B[3], g_B[3];
        s->api->mass_props(m, s->ws, &m_sc, c_B, cdot_B);
        mat_T_vec(BN, c_B, c_N);
        for (int i = 0; i < 3; ++i) r_CN[i] = x[X_R + i] + c_N[i];
        const double r2 = dot3(r_CN, r_CN), r = sqrt(r2), r3 = r2 * r;
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k)
                G[3 * i + k] = -s->mu * ((i == k ? 1.0 : 0.0) / r3 - 3.0 * r_CN[i] * r_CN[k] / (r3 * r2));
        dcm_vec_jacobian(sigma, c_B, 1, dc_N);
        mat_vec(BN, x + X_R, r_B);
        mat_vec(BN, g_N, g_B);
        double dBr[9], dBg[9];
        dcm_vec_jacobian(sigma, x + X_R, 0, dBr);
        dcm_vec_jacobian(sigma, g_N, 0, dBg);
        /* directions: r_BN (3), sigma (3), theta (n): d r_CN, then d g_N = G d r_CN */
        for (int dir = 0; dir < 6 + n; ++dir) {
            double drCN[3] = {0.0, 0.0, 0.0}, dg[3], dgB[3], drB[3] = {0.0, 0.0, 0.0};
            int col, jrot = -1;
            if (dir < 3) {
                drCN[dir] = 1.0;
                for (int i = 0; i < 3; ++i) drB[i] = BN[3 * i + dir];
                col = X_R + dir;
            } else if (dir < 6) {
                for (int i = 0; i < 3; ++i) { drCN[i] = dc_N[3 * i + dir - 3]; drB[i] = dBr[3 * i + dir - 3]; }
                col = X_SIGMA + dir - 3;
            } else {
                /* d c_B / d theta_j = s_j x sum_{i >= j} m_i (r_Sc_i - r_S_j) / m_sc */
                const int j = dir - 6;
                int c = 0;
                while (m->chain_offset[c + 1] <= j) ++c;
                const double *bj = s->ws + w->hub + (size_t)j * w->body;
                double mom[3] = {0.0, 0.0, 0.0};
                for (int i = j; i < m->chain_offset[c + 1]; ++i) {
                    const double *bi = s->ws + w->hub + (size_t)i * w->body;
                    for (int k = 0; k < 3; ++k) mom[k] += m->mass[i] * (bi[w->r_sc + k] - bj[w->r_s + k]);
                }
                cross3(bj + w->s, mom, dcdth);
                for (int k = 0; k < 3; ++k) dcdth[k] /= m_sc;
                mat_T_vec(BN, dcdth, drCN);
                jrot = j;
                col = X_THETA + j;
            }
            mat_vec(G, drCN, dg);
            for (int i = 0; i < 3; ++i) A[(size_t)(X_V + i) * nx + col] += dg[i];
            if (s->gradient) {
                double dFg[3], dLg[3];
                mat_vec(BN, dg, dgB);
                if (dir >= 3 && dir < 6)
                    for (int i = 0; i < 3; ++i) dgB[i] += dBg[3 * i + dir - 3];
                gravity_gradient_tangent(s, r_B, g_B, drB, dgB, jrot, dFg, dLg, du);
                load_column(Jk, n, dFg, dLg, du, da);
                add_acceleration_column(BN, n, da, 1, A, nx, col);
            }
        }
    }
    /* loads on bodies: through the hub's attitude (components in N) and the angles of the
     * hinges on their bodies' paths */
    if (s->in.n_loads)
        for (int dir = 0; dir < 3 + n; ++dir) {
            double dF[3], dL[3];
            body_loads_tangent(s, t, sigma, BN, dir < 3 ? dir : -1, dir < 3 ? -1 : dir - 3, dF, dL, du);
            load_column(Jk, n, dF, dL, du, da);
            add_acceleration_column(BN, n, da, 1, A, nx, dir < 3 ? X_SIGMA + dir : X_THETA + dir - 3);
        }
    if (B) {
        /* inputs: L_B (B components), F_N (N components, F_B = [BN] F_N), each hinge's applied motor torque */
        for (int k = 0; k < 3; ++k) {
            const double eF[3] = {BN[k], BN[3 + k], BN[6 + k]};
            add_acceleration_column(BN, n, Jk + JK_L(n) + k, (size_t)ncol, B, nu, k);
            load_column(Jk, n, eF, zero3, NULL, da);
            add_acceleration_column(BN, n, da, 1, B, nu, 3 + k);
        }
        for (int j = 0; j < n; ++j) add_acceleration_column(BN, n, Jk + JK_U(n) + j, (size_t)ncol, B, nu, 6 + j);
    }
    return 0;
}
