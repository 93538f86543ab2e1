/* kanechain runtime: the motor limits and the friction of one hinge
 * (docs/components.md, "Motor limits and friction").  Two laws: a reaction
 * wheel's, with the semantics of Basilisk's reactionWheelStateEffector (its
 * ConfigureRWRequests and the friction block of its updateContributions),
 * and a VSCMG part's, with those of Basilisk's VSCMGStateEffector (its
 * ConfigureVSCMGRequests), both read from their sources.
 *
 * The integration loop calls kc_limit_motor once per step, from the rate at
 * the start of the step, and holds the result over the step (for a VSCMG
 * part that includes its Coulomb friction, as Basilisk's u_s_current and
 * u_g_current do); it calls kc_friction at every stage, from that stage's
 * rate.  A limit or friction term whose parameter is 0 is off.
 */
#ifndef KANECHAIN_ACTUATORS_H
#define KANECHAIN_ACTUATORS_H

typedef struct kc_actuator {
    double u_max;        /* > 0: clamp the command to +-u_max, N m */
    double u_min;        /* > 0: a command smaller in magnitude is zero (deadband), N m */
    double P_max;        /* > 0: |u Omega| <= P_max, W */
    double Omega_max;    /* > 0: no torque that speeds the hinge up once |Omega| >= Omega_max, rad/s */
    double f_coulomb;    /* Coulomb friction torque, N m */
    double f_static;     /* static (breakaway) friction torque of the Stribeck branch, N m */
    double beta_static;  /* > 0: the Stribeck branch near rest, its speed scale, rad/s */
    double Omega_lc;     /* > 0: below this speed friction is a linear ramp (Basilisk's omegaLimitCycle), rad/s */
    double law;          /* KC_LAW_*: whose semantics */
} kc_actuator;

/* kc_actuator.law */
#define KC_LAW_WHEEL 0.0        /* reactionWheelStateEffector */
#define KC_LAW_VSCMG_WHEEL 1.0  /* VSCMGStateEffector's wheel */
#define KC_LAW_VSCMG_GIMBAL 2.0 /* VSCMGStateEffector's gimbal */

/* the applied motor torque for command u at rate Omega (clamp, deadband,
 * power limit, speed cut, in Basilisk's order; for a VSCMG part then its
 * Coulomb friction) */
double kc_limit_motor(const kc_actuator *a, double u, double Omega);

/* the friction torque at rate Omega, without the viscous term (that is the
 * hinge damper c); Omega_before is the rate at the start of the step and
 * *stribeck the Stribeck flag, which this call updates as Basilisk does */
double kc_friction(const kc_actuator *a, double Omega, double Omega_before, int *stribeck);

/* d kc_friction / d Omega at this stage's Stribeck flag (from Omega_before and the flag held,
 * which it does not change): the slope of the branch in force; zero for the Coulomb constant
 * beyond the ramp, and at Omega = 0 without a ramp (the jump is not differentiated) */
double kc_friction_slope(const kc_actuator *a, double Omega, double Omega_before, int stribeck);

/* 1 when a limits the motor command */
int kc_has_limits(const kc_actuator *a);
/* 1 when a has friction kc_friction evaluates at every stage */
int kc_has_friction(const kc_actuator *a);

#endif
