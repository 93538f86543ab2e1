/* kanechain runtime: motor limits and friction of one hinge (see actuators.h). */
#include "actuators.h"

#include <math.h>

static double sign(double x) { return (double)((x > 0.0) - (x < 0.0)); }

static int vscmg(const kc_actuator *a) { return a->law != KC_LAW_WHEEL; }

/* a VSCMG part's Coulomb friction is folded into its held torque, unless the
 * Stribeck branch (a kanechain extension) takes it over at every stage */
static int held_coulomb(const kc_actuator *a) {
    return vscmg(a) && a->f_coulomb != 0.0 && !(a->beta_static > 0.0);
}

/* ConfigureVSCMGRequests' Coulomb friction: -f_c sign(Omega) beyond the
 * ramp half-width Omega_lc (Basilisk: Omega_max wheelLinearFrictionRatio,
 * gammaDot_max wheelLinearFrictionRatio for the gimbal), -f_c Omega / Omega_lc
 * inside it; without a ramp none at Omega = 0 */
static double vscmg_coulomb(const kc_actuator *a, double Omega) {
    if (fabs(Omega) > a->Omega_lc) return -a->f_coulomb * sign(Omega);
    return a->Omega_lc > 0.0 ? -a->f_coulomb * Omega / a->Omega_lc : 0.0;
}

/* ConfigureRWRequests (ConfigureVSCMGRequests): each step acts on the result
 * of the one before */
double kc_limit_motor(const kc_actuator *a, double u, double Omega) {
    if (a->u_max > 0.0) { /* torque saturation */
        if (u > a->u_max) u = a->u_max;
        else if (u < -a->u_max) u = -a->u_max;
    }
    if (fabs(u) < a->u_min) u = 0.0; /* deadband */
    if (a->P_max > 0.0 && fabs(u * Omega) >= a->P_max) /* power: Omega != 0 here */
        u = copysign(a->P_max / Omega, u);
    /* speed: a reaction wheel's (and, as a kanechain extension, a gimbal's)
     * torque that decelerates the hinge still passes; a VSCMG wheel's is cut
     * too; no hysteresis */
    if (a->Omega_max > 0.0 && fabs(Omega) >= a->Omega_max &&
        (Omega * u >= 0.0 || a->law == KC_LAW_VSCMG_WHEEL))
        u = 0.0;
    if (held_coulomb(a)) u += vscmg_coulomb(a, Omega);
    return u;
}

int kc_has_limits(const kc_actuator *a) {
    return a->u_max > 0.0 || a->u_min > 0.0 || a->P_max > 0.0 || a->Omega_max > 0.0 ||
           held_coulomb(a);
}

int kc_has_friction(const kc_actuator *a) {
    return (a->f_coulomb != 0.0 && !held_coulomb(a)) || a->beta_static > 0.0;
}

/* Stribeck branch without the viscous term:
 * sqrt(2e) (f_s - f_c) exp(-(w/beta)^2 / 2) w / (beta sqrt 2) + f_c tanh(10 w / beta),
 * the formula Basilisk's code runs (its PDF prints another) */
static double stribeck_force(const kc_actuator *a, double w) {
    double q = w / a->beta_static;
    return sqrt(2.0 * exp(1.0)) * (a->f_static - a->f_coulomb) * exp(-q * q / 2.0) * w /
               (a->beta_static * sqrt(2.0)) +
           a->f_coulomb * tanh(w * 10.0 / a->beta_static);
}

/* the Stribeck flag at this stage: set near rest, kept while the speed magnitude does not fall
 * (sign of Omega and of its change since the step began not opposite) */
static int stribeck_flag(const kc_actuator *a, double Omega, double Omega_before, int flag) {
    int on = a->beta_static > 0.0;
    if (fabs(Omega) < 0.1 * a->Omega_lc && on) flag = 1;
    double s_w = sign(Omega), s_dw = sign(Omega - Omega_before);
    return (flag && fabs(s_w - s_dw) < 2.0 && on) ? 1 : 0;
}

double kc_friction(const kc_actuator *a, double Omega, double Omega_before, int *stribeck) {
    const double w_lc = a->Omega_lc;
    *stribeck = stribeck_flag(a, Omega, Omega_before, *stribeck);
    double f, f_lc;
    if (*stribeck) {
        f = stribeck_force(a, Omega);
        f_lc = stribeck_force(a, w_lc);
    } else {
        f = sign(Omega) * a->f_coulomb;
        f_lc = a->f_coulomb;
    }
    /* the ramp below the limit-cycle speed */
    if (fabs(Omega) < w_lc) f = f_lc / w_lc * Omega;
    return -f;
}

/* d stribeck_force / d w */
static double stribeck_slope(const kc_actuator *a, double w) {
    double q = w / a->beta_static, th = tanh(w * 10.0 / a->beta_static);
    return sqrt(2.0 * exp(1.0)) * (a->f_static - a->f_coulomb) * exp(-q * q / 2.0) * (1.0 - q * q) /
               (a->beta_static * sqrt(2.0)) +
           a->f_coulomb * (1.0 - th * th) * 10.0 / a->beta_static;
}

double kc_friction_slope(const kc_actuator *a, double Omega, double Omega_before, int stribeck) {
    const double w_lc = a->Omega_lc;
    int flag = stribeck_flag(a, Omega, Omega_before, stribeck);
    if (fabs(Omega) < w_lc) return -(flag ? stribeck_force(a, w_lc) : a->f_coulomb) / w_lc;
    return flag ? -stribeck_slope(a, Omega) : 0.0;   /* Coulomb: a constant beyond the ramp */
}
