/* The reference plant's equations: see lf_plant_model.h. Each block names the Python it mirrors. */
#include <math.h>
#include <stdio.h>

#include "lf_plant_model.h"

#define G0 9.80665            /* standard gravity, m/s² (chassis.G) */
#define PI 3.141592653589793  /* math.pi */
#define SEPARATION_NM 1e-9    /* gear flanks part when the transmitted torque reverses past this */
#define MAX_SUBSTEPS 1000000  /* a step needing more is refused */

/* Per-substep constants of one drive (world.World._steps: rme, fre, frf, ie, if, jmw). */
typedef struct {
    double rme, fre, frf, inv_engaged, inv_free, jmw;
} DriveStep;

static void drive_init(Drive *d, double radius_m, double jm, double jw, double tau_c, double backlash_rad,
                       double angle, double gap, double engaged, double alpha) {
    d->radius_m = radius_m;
    d->jm = jm;
    d->jw = jw;
    d->tau_c = tau_c;
    d->half_play = 0.5 * backlash_rad;
    d->md_engaged = (jm + jw) / pow(radius_m, 2.0);
    d->md_free = jw / pow(radius_m, 2.0);
    d->omega_motor = d->omega_wheel = 0.0;
    d->angle = angle;
    d->gap = gap;
    d->alpha = alpha;
    d->engaged = backlash_rad > 0.0 ? engaged : 1.0;
    d->current_a = d->supply_a = 0.0;
}

static DriveStep drive_step_constants(const Drive *d, double dt) {
    DriveStep k;
    k.rme = d->radius_m * d->md_engaged;
    k.fre = dt * d->tau_c / k.rme;     /* Coulomb friction as a bounded velocity change, engaged */
    k.frf = dt * d->tau_c / d->jm;     /* the rotor alone */
    k.inv_engaged = 1.0 / d->md_engaged;
    k.inv_free = 1.0 / d->md_free;
    k.jmw = d->jm + d->jw;
    return k;
}

/* motor.Motor.torque: V = d·V_bat (drive/brake PWM); i = (V − k_e ω)/R clamped; τ = k_t i.
 * Zero duty with brake: terminals shorted (V = 0); without: coast, no current. */
static double motor_torque(const Plant *m, Drive *d, double duty, int brake) {
    double i;
    if (duty != 0.0) {
        i = (duty * m->vbat - m->k_e * d->omega_motor) / m->r_ohm;
        i = i > m->i_lim ? m->i_lim : (i < -m->i_lim ? -m->i_lim : i);
        d->supply_a = duty * i;
    } else if (brake) {
        i = -m->k_e * d->omega_motor / m->r_ohm;
        i = i > m->i_lim ? m->i_lim : (i < -m->i_lim ? -m->i_lim : i);
        d->supply_a = 0.0;
    } else {
        d->current_a = d->supply_a = 0.0;
        return 0.0;
    }
    d->current_a = i;
    return m->k_t * i;
}

/* chassis.Drive._engage: the play is taken up, motor and wheel merge (inelastic, momentum kept). */
static void drive_engage(Drive *d, double gap, double jmw) {
    d->engaged = gap > 0.0 ? 1.0 : -1.0;
    d->gap = d->half_play * d->engaged;
    d->omega_motor = d->omega_wheel = (d->jm * d->omega_motor + d->jw * d->omega_wheel) / jmw;
}

/* chassis.Drive.trial: the rim speed after the motor torque and friction, before the tyre acts;
 * returns 1 / (the inertia seen at the rim). In the play the motor steps alone (τ_g = τ − τ_f − J_m α
 * decides when the flanks part). */
static double drive_trial(Drive *d, const DriveStep *k, double tau, double dt, double *rim) {
    if (d->engaged != 0.0 && d->half_play > 0.0) {
        double tf, tc = d->tau_c, w = d->omega_wheel;
        if (w > 0.0) {
            tf = tc;
        } else if (w < 0.0) {
            tf = -tc;
        } else {
            double lo = tau < tc ? tau : tc; /* max(−τ_c, min(τ_c, τ)) */
            tf = lo > -tc ? lo : -tc;
        }
        if ((tau - tf - d->jm * d->alpha) * d->engaged < -SEPARATION_NM) d->engaged = 0.0;
    }
    if (d->engaged != 0.0) {
        double rt = d->omega_wheel * d->radius_m + dt * tau / k->rme;
        *rim = rt > k->fre ? rt - k->fre : (rt < -k->fre ? rt + k->fre : 0.0);
        return k->inv_engaged;
    }
    double wm = d->omega_motor + dt * tau / d->jm;
    wm = wm > k->frf ? wm - k->frf : (wm < -k->frf ? wm + k->frf : 0.0);
    d->omega_motor = wm;
    double g = d->gap + dt * (wm - d->omega_wheel);
    double inv = k->inv_free;
    if (g >= d->half_play || g <= -d->half_play) {
        drive_engage(d, g, k->jmw);
        inv = k->inv_engaged;
    }
    *rim = d->omega_wheel * d->radius_m;
    return inv;
}

/* chassis.Drive.finish: take the rim speed after the tyre impulse P; advance the play and the angle. */
static void drive_finish(Drive *d, const DriveStep *k, double rim, double impulse, double inv, double dt) {
    double old = d->omega_wheel;
    d->omega_wheel = (rim - impulse * inv) / d->radius_m;
    if (d->engaged != 0.0) {
        d->omega_motor = d->omega_wheel;
    } else {
        double g = d->gap + dt * (d->omega_motor - d->omega_wheel);
        if (g >= d->half_play || g <= -d->half_play) drive_engage(d, g, k->jmw);
        else d->gap = g;
    }
    d->alpha = (d->omega_wheel - old) / dt;
    d->angle += dt * d->omega_wheel;
}

/* chassis._box: active-set solution of the 2×2 rolling problem with |P| ≤ cap. */
static void tyre_box(double *pl, double *pr, double sl, double sr, double all, double arr, double q, double cap) {
    int out_l = *pl > cap || *pl < -cap, out_r = *pr > cap || *pr < -cap;
    if (out_l && out_r) {
        *pl = copysign(cap, *pl);
        *pr = copysign(cap, *pr);
    } else if (out_l) {
        *pl = copysign(cap, *pl);
        double p = (sr - q * *pl) / arr;
        double lo = cap < p ? cap : p; /* max(−cap, min(cap, p)) */
        *pr = -cap > lo ? -cap : lo;
    } else {
        *pr = copysign(cap, *pr);
        double p = (sl - q * *pr) / all;
        double lo = cap < p ? cap : p;
        *pl = -cap > lo ? -cap : lo;
    }
}

static void publish(Plant *m) {
    double *r = m->r;
    r[R_x_m] = m->x;
    r[R_y_m] = m->y;
    r[R_theta_rad] = m->theta;
    r[R_v_mps] = m->v;
    r[R_omega_radps] = m->w;
    r[R_v_lat_mps] = m->vy;
    r[R_accel_x_mps2] = m->acc_x;
    r[R_accel_y_mps2] = m->acc_y;
    r[R_wheel_angle_left_rad] = m->left.angle;
    r[R_wheel_angle_right_rad] = m->right.angle;
    r[R_motor_angle_left_rad] = m->left.angle + m->left.gap;
    r[R_motor_angle_right_rad] = m->right.angle + m->right.gap;
    r[R_slip_left_mps] = m->slip_left;
    r[R_slip_right_mps] = m->slip_right;
    r[R_current_left_a] = m->left.current_a;
    r[R_current_right_a] = m->right.current_a;
    r[R_vbat_v] = m->vbat;
    r[R_gap_left_rad] = m->left.gap;
    r[R_gap_right_rad] = m->right.gap;
    r[R_engaged_left] = m->left.engaged;
    r[R_engaged_right] = m->right.engaged;
    r[R_alpha_left_radps2] = m->left.alpha;
    r[R_alpha_right_radps2] = m->right.alpha;
    m->b[B_sliding] = m->sliding;
}

int plant_init(Plant *m) {
    const double *r = m->r;
    static const int positive[] = {
        R_mass_kg, R_yaw_inertia_kgm2, R_wheel_inertia_kgm2, R_wheel_diameter_left_mm, R_wheel_diameter_right_mm,
        R_wheel_base_mm, R_motor_rated_voltage_v, R_motor_free_speed_rpm, R_motor_stall_torque_nm,
        R_motor_stall_current_a, R_motor_gear_ratio, R_motor_current_limit_a, R_motor_rotor_inertia_kgm2,
        R_battery_voltage_v, R_tyre_mu_lateral, R_tyre_mu_longitudinal,
    };
    for (unsigned k = 0; k < sizeof positive / sizeof positive[0]; k++)
        if (!(r[positive[k]] > 0.0) || !isfinite(r[positive[k]])) return positive[k];
    if (!(r[R_motor_backlash_deg] >= 0.0)) return R_motor_backlash_deg;
    if (!(r[R_battery_internal_resistance_ohm] >= 0.0)) return R_battery_internal_resistance_ohm;
    if (!(r[R_motor_free_current_a] >= 0.0 && r[R_motor_free_current_a] < r[R_motor_stall_current_a]))
        return R_motor_free_current_a;

    /* motor.MotorConstants: R = V/I_stall, k_e = (V − R I_free)/ω_free, k_t = τ_stall/(I_stall − I_free),
     * τ_c = k_t I_free, J_m = J_rotor G² */
    double volts = r[R_motor_rated_voltage_v], i_free = r[R_motor_free_current_a];
    double omega_free = r[R_motor_free_speed_rpm] * 2.0 * PI / 60.0;
    m->r_ohm = volts / r[R_motor_stall_current_a];
    m->k_e = (volts - m->r_ohm * i_free) / omega_free;
    m->k_t = r[R_motor_stall_torque_nm] / (r[R_motor_stall_current_a] - i_free);
    double tau_c = m->k_t * i_free;
    double jm = r[R_motor_rotor_inertia_kgm2] * pow(r[R_motor_gear_ratio], 2.0);
    m->i_lim = r[R_motor_current_limit_a];
    m->voc = r[R_battery_voltage_v];
    m->rint = r[R_battery_internal_resistance_ohm];
    m->damping_per_s = m->k_t * m->k_e / (m->r_ohm * jm);  /* world._substeps */

    /* chassis.Chassis: the mass matrix in the contact speeds, [[a, c], [c, a]], and its inverse [[p, q], [q, p]] */
    double backlash = r[R_motor_backlash_deg] * (PI / 180.0);
    double jw = r[R_wheel_inertia_kgm2];
    drive_init(&m->left, r[R_wheel_diameter_left_mm] / 2000.0, jm, jw, tau_c, backlash,
               r[R_wheel_angle_left_start_rad], r[R_gap_left_start_rad], r[R_engaged_left_start],
               r[R_alpha_left_start_radps2]);
    drive_init(&m->right, r[R_wheel_diameter_right_mm] / 2000.0, jm, jw, tau_c, backlash,
               r[R_wheel_angle_right_start_rad], r[R_gap_right_start_rad], r[R_engaged_right_start],
               r[R_alpha_right_start_radps2]);
    double b = r[R_wheel_base_mm] / 1000.0, mass = r[R_mass_kg], jz = r[R_yaw_inertia_kgm2];
    double a = mass / 4.0 + jz / pow(b, 2.0), c = mass / 4.0 - jz / pow(b, 2.0);
    m->base_m = b;
    m->p = a / (a * a - c * c);
    m->q = -c / (a * a - c * c);
    m->cap_long_n = r[R_tyre_mu_longitudinal] * mass * G0 / 2.0;
    m->cap_lat_mps2 = r[R_tyre_mu_lateral] * G0;

    /* Chassis.place and Battery.update(0): at the start pose, at rest */
    m->x = r[R_x_start_m];
    m->y = r[R_y_start_m];
    m->theta = r[R_theta_start_rad];
    m->v = m->vy = m->w = m->acc_x = m->acc_y = m->slip_left = m->slip_right = 0.0;
    m->sliding = 0;
    m->vbat = m->voc - m->rint * 0.0;
    m->vbat = m->vbat > 0.0 ? m->vbat : 0.0;
    publish(m);
    return -1;
}

const char *plant_step(Plant *m, double h, char *message, int size) {
    double duty_l = m->r[R_duty_left], duty_r = m->r[R_duty_right];
    int brake = m->b[B_brake];
    if (!(duty_l >= -1.0 && duty_l <= 1.0) || !(duty_r >= -1.0 && duty_r <= 1.0)) {
        snprintf(message, size, "duty_left = %g, duty_right = %g: a duty must lie in [-1, 1]", duty_l, duty_r);
        return message;
    }
    double n = ceil(h * m->damping_per_s / 0.5);
    if (!(n <= MAX_SUBSTEPS)) {
        snprintf(message, size, "step of %g s needs %g substeps (the limit is %d)", h, n, MAX_SUBSTEPS);
        return message;
    }
    int substeps = n > 1.0 ? (int)n : 1;
    double dt = h / substeps;
    Drive *left = &m->left, *right = &m->right;
    DriveStep kl = drive_step_constants(left, dt), kr = drive_step_constants(right, dt);
    double p = m->p, q = m->q, qq = q * q, base = m->base_m, hb = 0.5 * base, hdt = 0.5 * dt;
    double cap = m->cap_long_n * dt, lim = m->cap_lat_mps2 * dt;
    double ul = 0.0, ur = 0.0;
    for (int k = 0; k < substeps; k++) {
        /* battery (Battery.update), from the last substep's supply currents */
        if (m->rint != 0.0) {
            double v = m->voc - m->rint * (left->supply_a + right->supply_a);
            m->vbat = v > 0.0 ? v : 0.0;
        }
        double tau_l = motor_torque(m, left, duty_l, brake);
        double tau_r = motor_torque(m, right, duty_r, brake);
        double rt_l, rt_r;
        double il = drive_trial(left, &kl, tau_l, dt, &rt_l);
        double ir = drive_trial(right, &kr, tau_r, dt, &rt_r);
        /* tyres (Chassis.step): rolling impulses (M⁻¹ + diag(1/m_d)) P = w* − u* within μ_long N dt */
        double v0 = m->v, vy0 = m->vy, w = m->w;
        double dv = dt * w * m->vy;  /* the ω·v_y transport term */
        ul = m->v - w * hb + dv;
        ur = m->v + w * hb + dv;
        double sl = rt_l - ul, sr = rt_r - ur;
        double all = p + il, arr = p + ir;
        double det = all * arr - qq;
        double pl = (arr * sl - q * sr) / det, pr = (all * sr - q * sl) / det;
        if (pl > cap || pl < -cap || pr > cap || pr < -cap) tyre_box(&pl, &pr, sl, sr, all, arr, q, cap);
        ul += p * pl + q * pr;
        ur += q * pl + p * pr;
        double v = 0.5 * (ul + ur);
        w = (ur - ul) / base;
        /* lateral: cancel the sideslip within μ_lat g dt */
        double vy = vy0 - dt * v * w;
        m->sliding = vy > lim || vy < -lim;
        vy = vy > lim ? vy - lim : (vy < -lim ? vy + lim : 0.0);
        drive_finish(left, &kl, rt_l, pl, il, dt);
        drive_finish(right, &kr, rt_r, pr, ir, dt);
        m->acc_x = (v - v0) / dt - w * vy;
        m->acc_y = (vy - vy0) / dt + w * v;
        double th = m->theta + hdt * w; /* midpoint heading */
        double c = cos(th), s = sin(th);
        m->x += dt * (v * c - vy * s);
        m->y += dt * (v * s + vy * c);
        m->theta += dt * w;
        m->v = v;
        m->vy = vy;
        m->w = w;
    }
    m->slip_left = left->omega_wheel * left->radius_m - ul;
    m->slip_right = right->omega_wheel * right->radius_m - ur;
    if (!isfinite(m->x) || !isfinite(m->y) || !isfinite(m->theta) || !isfinite(m->v) || !isfinite(m->w)) {
        snprintf(message, size, "the state is not finite (x = %g, y = %g, v = %g)", m->x, m->y, m->v);
        return message;
    }
    publish(m);
    return NULL;
}
