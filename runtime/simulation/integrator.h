/* kanechain runtime: the compiled integration loop.
 *
 * Integrates x = [r_BN_N, v_BN_N, sigma_BN, omega_BN_B, theta, theta_dot]
 * with classic RK4 (fixed step), Dormand-Prince 5(4) (adaptive) or, for
 * stiff chains, the implicit Radau IIA method of order 5 (adaptive, Hairer &
 * Wanner's RADAU5 with the exact Jacobian kc_sim_jacobian), calling
 * the generated kernel through its kc_api table (generated/kanechain_kernel.h).
 * Once per step: each hinge's motor command through its limits (actuators.h),
 * from the rates at the start of the step, held over the step.
 * At every stage: hinge torques from the held motor torques, the
 * spring-damper and the reference profiles at the stage time and friction, the hub controller torque, gravity at the
 * system center of mass C, the external force rotated into B, the loads on
 * bodies (force at a point, torque) as generalized forces; then the
 * kernel's accelerations.  MRPs switch to the shadow set after each full step.
 * At the recorded times it writes the state and the conserved quantities.
 */
#ifndef KANECHAIN_INTEGRATOR_H
#define KANECHAIN_INTEGRATOR_H

#include <stddef.h>
#include "actuators.h"
#include "kanechain_kernel.h"

#define KC_RK4 0
#define KC_DOPRI5 1
#define KC_RADAU5 2

/* status of kc_sim_advance */
#define KC_DONE 0
#define KC_MORE 1             /* step budget used up, call again */
#define KC_ERR_FACTOR (-1)    /* the kernel could not factor a mass matrix */
#define KC_ERR_NONFINITE (-2) /* the state became NaN or infinite */
#define KC_ERR_STEP (-3)      /* dopri5: the step size fell below round-off */
#define KC_PAUSED 2           /* reached the pause (flight software, events) */
#define KC_ERR_DRIFT (-4)     /* a watched conserved quantity moved more than drift_bound per step */
#define KC_ERR_SINGULAR (-6)  /* radau5: the Newton matrix stayed singular as the step was halved */

/* bits of kc_sim.watch: the conserved quantities of this motion */
#define KC_WATCH_E_ORB 1
#define KC_WATCH_H_ORB 2
#define KC_WATCH_E_ROT 4
#define KC_WATCH_H_ROT 8

#define KC_PROFILE_COEFS 6    /* theta_ref = sum_k c_k (t - t0)^k, k = 0..5 */

/* recorded quantities per row besides the state, in this order */
#define KC_AUX_R_CN 0
#define KC_AUX_V_CN 3
#define KC_AUX_E_ORB 6
#define KC_AUX_H_ORB 7
#define KC_AUX_E_ROT 10
#define KC_AUX_H_ROT 11
#define KC_AUX_L_CTRL 14
#define KC_AUX_SIGMA_BR 17
#define KC_AUX_M_SC 20
#define KC_AUX_L_EXT 21       /* total torque about B applied to the hub (B components) */
#define KC_AUX_F_EXT 24       /* total force at B applied to the hub (N components) */
#define KC_AUX_V_GG 27        /* gravity gradient: potential of all parts less -mu m_sc / |r_CN| */
#define KC_AUX_N 28

/* piecewise polynomials of time, one per channel: channel i owns segments
 * start[i] .. start[i+1]-1, each sum_k coef[k] (t - t0)^k; before the first
 * segment the first holds, after the last the last */
typedef struct kc_piecewise {
    const int *start;
    const double *t0;
    const double *coef;             /* KC_PROFILE_COEFS per segment, increasing powers */
} kc_piecewise;

/* A load on one body: a force F at the point P of body j and a torque T on
 * it, each the sum of its constant, its profile and its held command (all in
 * the same components); body loads are evaluated at every stage (body_loads,
 * integrator.c) */
typedef struct kc_body_load {
    int body;                       /* the body's DOF index; -1: the hub (frame B, point B) */
    int F_in_N, T_in_N;             /* components of F and of T: 0 the body's frame S_j, 1 N */
    double r_PS_S[3];               /* P from the hinge point S_j, S_j components (hub: from B, B) */
    double F[3], T[3];              /* constant */
    double F_cmd[3], T_cmd[3];      /* held command (flight software) */
} kc_body_load;

/* per load in a recorded row: F and T in N components, then r_{P/N} */
#define KC_LOAD_ROW 9

/* time-varying inputs besides the references: profiles and held commands */
typedef struct kc_inputs {
    int has_u_profile;              /* motor torque profile per hinge (n_total channels) */
    kc_piecewise u_profile;
    int has_hub_profile;            /* 6 channels: torque about B (B), then force at B (N) */
    kc_piecewise hub_profile;
    double *u_cmd;                  /* n_total: held motor command (flight software), owned by the caller */
    double L_cmd[3];                /* held torque about B (B components) */
    double F_cmd[3];                /* held force at B (N components) */
    int n_loads;                    /* loads on bodies */
    kc_body_load *loads;            /* n_loads, owned by the caller (its commands change between calls) */
    int has_load_profile;           /* 6 channels per load, F then T, in the load's components */
    kc_piecewise load_profile;
} kc_inputs;

/* where the kernel keeps what the gravity gradient and the body loads read
 * (templates/layout.py): the hub block's length, a body block's length, and
 * the offsets in a body block of its spin axis, hinge point, center of mass
 * and inertia (B components) */
typedef struct kc_layout {
    long hub, body, s, r_s, r_sc, i_sc;
} kc_layout;

typedef struct kc_hinges {
    const double *k, *c, *u_motor;  /* n_total each */
    const double *rate_bias;        /* constant theta_dot_ref added to the profile's rate */
    const int *seg_start;           /* n_total + 1: DOF i owns segments seg_start[i] .. seg_start[i+1]-1 */
    const double *seg_t0;           /* start time of each segment */
    const double *seg_coef;         /* KC_PROFILE_COEFS per segment, increasing powers */
    const kc_actuator *act;         /* n_total motor limits and friction, or NULL: none */
} kc_hinges;

/* radau5's state between steps (integrator.c, advance_radau5).  Its arrays
 * are carved from the caller's implicit scratch (kc_sim_implicit_doubles
 * long) and pivots (kc_sim_implicit_ints) by kc_sim_init. */
typedef struct kc_radau {
    double *J;                      /* d xdot / d x (nx x nx), kc_sim_jacobian */
    double *E1, *E2r, *E2i;         /* the Newton matrices, reduced to m = 9 + n_total rows (factored) */
    double *z[3], *w[3];            /* stage increments Z_i and their transform W = T^-1 Z */
    double *cont[3];                /* the collocation polynomial of the last step (extrapolation) */
    double *scal, *rq, *rqi;        /* error weights; reduced right-hand sides (re, im) */
    int *piv1, *piv2;
    int *locked_jac;                /* n_total: the locked flags J was taken with */
    double h_lu;                    /* the step the Newton matrices were factored for */
    double rtol, atol, fnewt;       /* internal tolerances (0.1 rtol^(2/3)) and the Newton stop */
    double faccon, theta, h_old, h_acc, err_acc;
    int jac_ok, jac_fresh, lu_ok, cont_ok, first, reject, nsing;
    long n_accepted;
    long n_jac, n_lu, n_fev, n_newton;  /* Jacobians, factorization pairs, derivatives, Newton iterations */
} kc_radau;

typedef struct kc_sim {
    /* model and inputs (owned by the caller) */
    const kc_api *api;
    const kc_model *model;          /* its locked flags may change between calls (lock events) */
    kc_hinges hinges;
    double mu;                      /* 0: no gravity */
    int gradient;                   /* with gravity: each body at its own CoM, through its own inertia */
    kc_layout layout;
    double L_B[3];                  /* constant torque about B, B components */
    double F_N[3];                  /* constant force at B, N components */
    int controller;                 /* 0: none, 1: MRP PD */
    double K, P, sigma_RN[3];
    double ctrl_period;             /* 0: every stage; > 0: zero-order hold */
    kc_inputs in;

    /* time grid */
    int method;                     /* KC_RK4, KC_DOPRI5 or KC_RADAU5 */
    double dt, duration;
    long n_steps;                   /* rk4: number of steps, the last one last_h long */
    double last_h;
    long out_stride;                /* rk4: steps between rows */
    long ctrl_stride;               /* rk4: steps between controller samples (0: every stage) */
    double rtol, atol;              /* dopri5, radau5 */

    /* divergence watch at each recorded row (0: off): between two rows a
     * watched quantity may change by at most drift_bound per step taken,
     * relative to its scale (record_row, integrator.c) */
    int watch;                      /* KC_WATCH_* bits */
    double drift_bound;
    double I_scale;                 /* kg m^2, bound on the largest principal inertia about B */

    /* recorded rows (owned by the caller) */
    long n_out;
    const double *t_out;            /* the recorded times (dopri5 lands on them) */
    double *out_t;                  /* n_out */
    double *out_x;                  /* n_out x nx */
    double *out_aux;                /* n_out x KC_AUX_N */
    double *out_ref;                /* n_out x 2 n_total: theta_ref, then theta_dot_ref */
    double *out_motor;              /* n_out x 2 n_total: motor command, then applied motor torque */
    int *stribeck;                  /* n_total Stribeck flags of the friction law (actuators.h) */
    unsigned char *out_locked;      /* n_out x n_total: the locked flags */
    double *out_loads;              /* n_out x n_loads x KC_LOAD_ROW (with body loads) */

    /* scratch (owned by the caller, kc_sim_scratch_doubles long) */
    double *scratch;
    /* scratch of kc_sim_jacobian (owned by the caller, kc_sim_jacobian_doubles long) */
    double *jac_scratch;

    /* radau5 only (else NULL): kc_sim_implicit_doubles and kc_sim_implicit_ints long */
    double *implicit;
    int *implicit_ints;
    kc_radau radau;

    /* pieces of scratch, set by kc_sim_init */
    double *ws, *u, *x, *xtmp, *k[7], *xnew;
    double *u_held, *rate_before;   /* n_total: applied motor torque and rate at the step's start */
    double *u_stage, *u_prev;       /* n_total: a stage's motor torques; dopri5: the last step's u_held */
    double *dcm_BS;                 /* 9 n_total: [B S_i] of every body (kc_api.body_frames), with body loads */

    /* progress (set by kc_sim_start, advanced by kc_sim_advance) */
    double t;
    long step;                      /* steps taken (accepted) */
    long rejected;
    long next_row;
    double h;                       /* dopri5: proposed step */
    double next_sample;             /* dopri5 with hold: time of the next controller sample */
    int k1_valid;                   /* dopri5: FSAL derivative at (t, x) is current */
    double L_hold[3];
    double failed_t;                /* time of a failure */
    long pause_step;                /* rk4: pause after this step (<= 0: never) */
    double t_pause;                 /* dopri5: pause at this time (<= 0: never) */
    int failed_what;                /* KC_ERR_DRIFT: the KC_WATCH_* bit that moved */
    double failed_change;           /* KC_ERR_DRIFT: its change / (scale * steps) */
    int watching;                   /* the watch bits in force (a zero scale drops its bit) */
    double watch_scale[4];          /* set from row 0 */
    long row_step;                  /* steps taken at the last recorded row */
} kc_sim;

int kc_sim_nx(const kc_sim *s);
size_t kc_sim_scratch_doubles(const kc_model *m, size_t ws_doubles);
/* radau5's scratch beside the common one */
size_t kc_sim_implicit_doubles(const kc_model *m);
size_t kc_sim_implicit_ints(const kc_model *m);
/* after api, model and scratch (and implicit, implicit_ints for radau5) are set: carve them */
void kc_sim_init(kc_sim *s);
/* x0 copied in; records row 0. Returns 0 or an error status. */
int kc_sim_start(kc_sim *s, const double *x0);
/* advance by at most max_steps steps (<= 0: no limit) */
int kc_sim_advance(kc_sim *s, long max_steps);
/* state derivative at (t, x) with the controller as the loop would apply it;
 * for tests of the stage computation */
int kc_sim_derivative(kc_sim *s, double t, const double *x, double *xdot);
/* The exact Jacobian of kc_sim_derivative at (t, x): A = d xdot / d x (nx x nx, row-major) and,
 * unless B is NULL, B = d xdot / d p (nx x (6 + n_total), row-major) for the inputs
 * p = (L_B: torque about B, B components; F_N: force at B, N components; the applied motor torque
 * of every hinge), each added to what the stage already applies.  Differentiated: the kernel's
 * accelerations (the generated kc_jacobian), the MRP kinematics, F_N's rotation into B and the
 * output's into N, point-mass gravity at C (through r_BN, sigma and c(theta)) and, when on, the
 * gravity gradient on every body, the hinge springs and dampers about the references at t, the
 * attitude controller sampled at every stage (-K sigma_BR - P omega).  Not state-dependent within
 * a stage, so contributing nothing to A: the profiles and held commands (functions of t), a held
 * controller torque (ctrl_period > 0), motor limits (the applied torque is held over the step
 * from its start).  Non-smooth terms, on the branch they are on: Coulomb friction beyond its ramp
 * is a constant (slope 0), in the ramp and on the Stribeck branch its slope at this stage's flag
 * (kc_friction_slope; the flags are read, not changed); the shadow-set switches of sigma_BR;
 * locked hinges as they are locked now (their theta_ddot rows zero; a lock event is not
 * differentiated).  Loads on bodies (kc_inputs.loads) through the hub's attitude (components in
 * N) and the bodies' frames and points (the angles of the hinges on their paths); their values
 * are functions of t.  Needs jac_scratch.  Returns 0 or KC_ERR_FACTOR. */
int kc_sim_jacobian(kc_sim *s, double t, const double *x, double *A, double *B);
size_t kc_sim_jacobian_doubles(const kc_sim *s);
/* the recorded quantities at (t, x) */
void kc_sim_record(kc_sim *s, double t, const double *x, double *x_row, double *aux, double *ref,
                   double *motor);
/* state derivative at a recorded row (t, x) with its applied motor torques, hub
 * loads and body loads (load_row as kc_sim_load_row writes it; NULL: evaluated
 * at t); spring-damper from the references at t, friction from the row's rates
 * (the Stribeck flags read, not changed) */
int kc_sim_derivative_with(kc_sim *s, double t, const double *x, const double *motor,
                           const double L_B[3], const double F_N[3], const double *load_row,
                           double *xdot);
/* the body loads at (t, x) as a recorded row: per load F_N, T_N, r_PN_N (KC_LOAD_ROW doubles) */
void kc_sim_load_row(kc_sim *s, double t, const double *x, double *row);
/* with the gravity gradient on: each body's share of gravity beyond the uniform field at C
 * (gravity_gradient) at state x, per body F (at its center of mass) then tau (about it), B
 * components, 6 doubles a body (zeros without the gradient); for the hinge reaction loads */
void kc_sim_gravity_parts(kc_sim *s, const double *x, double *parts);
/* replace the state at the current time (after an event); rows already written stay */
void kc_sim_set_state(kc_sim *s, const double *x);
/* after new commands or locks at the current time: the derivative at (t, x) is
 * recomputed, held motor torques are taken again, and a row already written at
 * this time is written again with them */
void kc_sim_inputs_changed(kc_sim *s);
/* reference theta_ref, theta_dot_ref of DOF i at time t */
void kc_reference(const kc_hinges *h, int i, double t, double *theta_ref, double *theta_dot_ref);
/* channel i of a piecewise polynomial and its time derivative at t */
void kc_piecewise_eval(const kc_piecewise *pw, int i, double t, double *p, double *dp);
/* the motor command of every hinge at t, before its limits: u_motor + profile + held command */
void kc_motor_command(const kc_sim *s, double t, double *u);

#endif
