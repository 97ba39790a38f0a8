/* The reference plant of the default robot: two DC gearmotors behind H-bridges, a battery,
 * gears with backlash, a differential-drive chassis on two tyres (docs/device-models.md).
 *
 * The same model, equations and order of operations as the Python plant (device_models/
 * motor.py, chassis.py, and their fused form in world.py), in C doubles, so that the rig's
 * sensors read the same motion from either (docs/fmu.md, tolerances).
 */
#ifndef LF_PLANT_MODEL_H
#define LF_PLANT_MODEL_H

#include "lf_plant_vars.h" /* generated from modelDescription.xml: value references, start values */

/* One wheel and its motor, coupled through a gear with a dead band (chassis.Drive). */
typedef struct {
    double radius_m, jm, jw, tau_c, half_play; /* constants */
    double md_engaged, md_free;                /* inertia seen at the rim, kg */
    double omega_motor, omega_wheel, angle, gap, alpha, engaged; /* state; engaged = +1, -1, 0 (in the play) */
    double current_a, supply_a;                /* the motor's winding and battery currents */
} Drive;

typedef struct {
    double r[N_REAL]; /* every Real variable, by value reference */
    int b[N_BOOLEAN]; /* every Boolean variable, by value reference */
    /* constants from the parameters (motor.MotorConstants, chassis.Chassis) */
    double r_ohm, k_e, k_t, i_lim, voc, rint, base_m, p, q, cap_long_n, cap_lat_mps2, damping_per_s;
    Drive left, right;
    /* chassis state */
    double x, y, theta, v, vy, w, acc_x, acc_y, vbat, slip_left, slip_right;
    int sliding;
} Plant;

/* Derive the constants from the parameters and put the robot at its start pose, at rest.
 * -1, or the value reference of a parameter out of its range. */
int plant_init(Plant *m);

/* Advance one communication step of h seconds under the inputs; NULL, or why it failed. */
const char *plant_step(Plant *m, double h, char *message, int size);

#endif
