/* The controller: modes and the step, composed from lf_parts as firmware_ref/composed.py.
 *
 * One step, in the thesis's order (3.2): line position (2.1–2.4) → wheel speeds (2.14) →
 * odometry (3.6–3.8) → line point (3.9) → curvature form and storage (3.2–3.7, mapping
 * lap) or self-localisation on the profile (fast lap) → line PID (2.16/2.20) → wheel-speed
 * targets → wheel PI (2.15) → voltages clamped to the measured V_bat keeping the turn
 * first → duty = V / V_bat · duty_max. */
#include <math.h>
#include <string.h>

#include "lf_parts.h"

#ifndef LF_BUILD_ID
#define LF_BUILD_ID "dev"
#endif

/* the map, struct of arrays as on the MCU: 41 B per sample + 8 B of profile */
static struct {
    uint32_t t_us[LF_MAP_CAPACITY];
    float rx[LF_MAP_CAPACITY], ry[LF_MAP_CAPACITY], rth[LF_MAP_CAPACITY], rs[LF_MAP_CAPACITY], rk[LF_MAP_CAPACITY];
    float lx[LF_MAP_CAPACITY], ly[LF_MAP_CAPACITY], ls[LF_MAP_CAPACITY], lk[LF_MAP_CAPACITY];
    uint8_t found[LF_MAP_CAPACITY];
    float pk[LF_MAP_CAPACITY], pv[LF_MAP_CAPACITY];   /* smoothed K_r, planned v (4.1, 4.2) */
    uint32_t n, capacity;
    uint8_t full, has_profile;
    float v_corner;
} map;

static struct {
    lf_config c;
    lf_line line;
    lf_wheel_speed wl, wr;
    lf_odometry odo;
    lf_line_pid pid;
    lf_pi pi_l, pi_r;
    lf_line_curvature curv;
    lf_telemetry tel;
    lf_mode mode;
    lf_stop stop;
    uint8_t started, halted, initialised;
    float dt, vbat_scale, gyro_rad_per_digit_step, dv_max;
    float gyro_bias;
    int64_t gyro_sum;
    uint32_t gyro_n;
    float v_base;
    uint32_t lost_n;               /* steps with the line lost */
    float seg_T, seg_R, last_s, last_theta;
    float xl, yl;
    uint32_t prof_i;
    float s_end, s_stop;
    uint32_t t0_us;
} st;

void lf_config_default(lf_config *c)
{
    memset(c, 0, sizeof *c);
    c->control_rate_hz = 1000.0f;
    c->sensor_count = 10;
    c->sensor_pitch_m = 0.012f;
    c->offset_m = 0.125f;
    c->counts_per_rev = 40960;
    c->wheel_diameter_m = 0.060f;
    c->wheel_base_m = 0.150f;
    c->line_white = 0;
    c->adc_max = 4095;
    c->line_threshold = 0.5f;
    c->max_line_sensors = 4;
    c->lost_stop_s = 1.0f;
    c->vbat_adc_max = 4095;
    c->adc_ref_v = 3.3f;
    c->vbat_divider = 3.0f;
    c->vbat_nominal_v = 7.4f;
    c->vbat_min_v = 3.0f;
    c->duty_max = 10000;
    c->gyro_dps_per_digit = 0.00875f;
    c->line_kp = 7.5f;
    c->line_ki = 0.0f;
    c->line_kd = 0.1f;
    c->line_d_filter_s = 0.01f;
    c->line_i_limit_mps = 0.3f;
    c->line_u_limit_mps = 1.0f;
    c->tuned_offset_m = 0.200f;
    c->offset_scheduling = 1;
    c->wheel_kp = 90.0f;
    c->wheel_ki = 900.0f;
    c->speed_window = 16;
    c->odometry_midpoint = 0;
    c->gyro_heading = 0;
    c->mapping_speed_mps = 0.5f;
    c->map_spacing_m = 0.005f;
    c->map_angle_step_rad = 0.05f;
    c->map_budget_bytes = 384u * 1024u;
    c->corner_accel_mps2 = 5.0f;
    c->max_accel_mps2 = 2.5f;
    c->top_speed_mps = 2.5f;
    c->curvature_window_m = 0.050f;
    c->profile_per_corner = 0;
    c->end_runout_fraction = 0.03f;
    c->end_runout_min_m = 0.10f;
}

uint32_t lf_map_capacity(uint32_t budget_bytes)
{
    uint32_t n = budget_bytes / (LF_MAP_SAMPLE_BYTES + LF_MAP_PROFILE_BYTES);
    return n < LF_MAP_CAPACITY ? n : LF_MAP_CAPACITY;
}

static int config_ok(const lf_config *c)
{
    return c->sensor_count >= 3 && c->sensor_count <= LF_MAX_SENSORS
        && c->speed_window >= 2 && c->speed_window <= LF_MAX_SPEED_WINDOW
        && c->control_rate_hz > 0.0f && c->sensor_pitch_m > 0.0f && c->offset_m > 0.0f
        && c->wheel_diameter_m > 0.0f && c->wheel_base_m > 0.0f && c->tuned_offset_m > 0.0f
        && c->mapping_speed_mps > 0.0f && c->map_spacing_m > 0.0f && c->top_speed_mps > 0.0f
        && c->line_threshold > 0.0f && c->line_threshold <= 1.0f
        && c->counts_per_rev > 0 && c->adc_max > 0 && c->vbat_adc_max > 0
        && c->line_white <= 1 && c->odometry_midpoint <= 1 && c->profile_per_corner <= 1;
}

/* controllers, odometry and the lap state start over; the encoders rebase at the next step */
static void begin(void)
{
    st.started = 0;
    lf_odometry_reset(&st.odo);
    lf_line_pid_reset(&st.pid);
    lf_pi_reset(&st.pi_l);
    lf_pi_reset(&st.pi_r);
    st.v_base = 0.0f;
    st.lost_n = 0;
    st.stop = LF_STOP_NONE;
    st.seg_T = st.seg_R = 0.0f;
    st.last_s = st.last_theta = 0.0f;
    st.xl = st.yl = 0.0f;
    st.prof_i = 0;
    st.t0_us = 0;
}

lf_status lf_controller_init(const lf_config *cfg)
{
    if (!config_ok(cfg))
        return LF_ERR_CONFIG;
    memset(&st, 0, sizeof st);
    st.c = *cfg;
    const lf_config *c = &st.c;
    float dt = 1.0f / c->control_rate_hz;
    float mpc = 3.14159265358979f * c->wheel_diameter_m / (float)c->counts_per_rev;
    st.dt = dt;
    lf_line_init(&st.line, c->sensor_count, c->sensor_pitch_m, c->line_white, c->adc_max,
                 c->line_threshold, c->max_line_sensors);
    lf_wheel_speed_init(&st.wl, c->speed_window, dt, mpc);
    lf_wheel_speed_init(&st.wr, c->speed_window, dt, mpc);
    lf_odometry_init(&st.odo, c->wheel_base_m, mpc, c->odometry_midpoint);
    lf_line_pid_init(&st.pid, lf_scheduled_kp(c->line_kp, c->tuned_offset_m, c->offset_m, c->offset_scheduling),
                     c->line_ki, c->line_kd, dt, c->line_i_limit_mps, c->line_u_limit_mps, c->line_d_filter_s);
    lf_pi_init(&st.pi_l, c->wheel_kp, c->wheel_ki, dt);
    lf_pi_init(&st.pi_r, c->wheel_kp, c->wheel_ki, dt);
    lf_line_curvature_reset(&st.curv, 0.0f, 0.0f, 0.0f);
    st.vbat_scale = c->adc_ref_v / (float)c->vbat_adc_max * c->vbat_divider;
    st.gyro_rad_per_digit_step = c->gyro_dps_per_digit * 3.14159265358979f / 180.0f * dt;
    st.dv_max = c->max_accel_mps2 * dt;
    map.n = 0;
    map.full = map.has_profile = 0;
    map.capacity = lf_map_capacity(c->map_budget_bytes);
    map.v_corner = NAN;
    st.mode = LF_MODE_IDLE;
    begin();
    st.initialised = 1;
    return LF_OK;
}

/* fast lap: the velocity profile (4.1, 4.2) along the robot path of the last mapping lap */
static void plan(void)
{
    map.has_profile = 0;
    if (map.n < 2) {
        st.stop = LF_STOP_NO_MAP;
        return;
    }
    const lf_config *c = &st.c;
    map.v_corner = lf_plan_profile(map.rs, map.rk, map.n, c->curvature_window_m, c->corner_accel_mps2,
                                   c->max_accel_mps2, c->top_speed_mps, c->mapping_speed_mps,
                                   c->profile_per_corner, map.pk, map.pv);
    map.has_profile = 1;
    st.s_end = map.rs[map.n - 1];                          /* run-out past the map's end (firmware.md) */
    float runout = c->end_runout_fraction * st.s_end;
    st.s_stop = st.s_end + (runout > c->end_runout_min_m ? runout : c->end_runout_min_m);
}

lf_status lf_controller_set_mode(lf_mode mode)
{
    if (!st.initialised)
        return LF_ERR_CONFIG;
    if ((unsigned)mode > LF_MODE_FAST)
        return LF_ERR_MODE;
    st.mode = mode;
    begin();
    if (mode == LF_MODE_CALIBRATE) {
        lf_line_start_calibration(&st.line);
        st.gyro_sum = 0;
        st.gyro_n = 0;
    } else if (mode == LF_MODE_MAPPING) {
        map.n = 0;
        map.full = map.has_profile = 0;
        map.v_corner = NAN;
    } else if (mode == LF_MODE_FAST) {
        plan();
    }
    return LF_OK;
}

/* mapping lap: one sample at the start, then after every spacing of travel or angle step */
static void store(uint32_t t_us, uint8_t measured)
{
    const lf_odometry *o = &st.odo;
    float k_r, k_l;
    if (st.started) {
        k_r = lf_path_curvature(st.seg_T, st.seg_R);                     /* 3.7 */
        k_l = lf_line_curvature_add(&st.curv, st.xl, st.yl);              /* 3.2–3.5 */
    } else {
        lf_line_curvature_reset(&st.curv, st.xl, st.yl, o->theta);
        k_r = k_l = 0.0f;
    }
    uint32_t i = map.n;
    if (i >= map.capacity) {
        map.full = 1;
    } else {
        map.t_us[i] = t_us - st.t0_us;
        map.rx[i] = o->x;
        map.ry[i] = o->y;
        map.rth[i] = o->theta;
        map.rs[i] = o->s;
        map.rk[i] = k_r;
        map.lx[i] = st.xl;
        map.ly[i] = st.yl;
        map.ls[i] = st.curv.s;
        map.lk[i] = k_l;
        map.found[i] = measured;
        map.n = i + 1;
    }
    st.seg_T = st.seg_R = 0.0f;
    st.last_s = o->s;
    st.last_theta = o->theta;
}

/* fast lap: the profile speed at travelled distance s (self-localisation by arc length);
 * past the map's end the mapping speed for the run-out, then 0 */
static float fast_speed(float s)
{
    if (s < st.s_end) {
        uint32_t i = st.prof_i, last = map.n - 1;
        while (i < last && map.rs[i + 1] <= s)
            ++i;
        st.prof_i = i;
        return map.pv[i];
    }
    return s < st.s_stop ? st.c.mapping_speed_mps : 0.0f;
}

static int16_t duty(float volts, float k, int16_t duty_max)
{
    long d = lrintf(volts * k);                 /* round half to even, as Python's round */
    return (int16_t)(d > duty_max ? duty_max : (d < -duty_max ? -duty_max : d));
}

lf_status lf_controller_step(const lf_sensor_frame *in, lf_actuator_frame *out)
{
    if (!st.initialised || st.halted) {
        out->duty_left = out->duty_right = 0;
        out->brake = 0;
        return st.initialised ? LF_ERR_HALTED : LF_ERR_CONFIG;
    }
    if (in->n_adc != st.c.sensor_count) {
        st.halted = 1;
        out->duty_left = out->duty_right = 0;
        out->brake = 0;
        return LF_ERR_FRAME;
    }
    const lf_config *c = &st.c;
    const lf_mode mode = st.mode;
    lf_line *line = &st.line;
    lf_odometry *odo = &st.odo;
    float h = lf_line_update(line, in->adc);                              /* 2.1–2.4 */
    uint8_t found = line->found;
    uint8_t measured = found && !line->crossing;                          /* h is measured */
    if (!st.started) {
        lf_wheel_speed_rebase(&st.wl, in->enc_left);
        lf_wheel_speed_rebase(&st.wr, in->enc_right);
        st.t0_us = in->t_us;
    }
    int32_t dl = lf_wheel_speed_push(&st.wl, in->enc_left);              /* 2.14 */
    int32_t dr = lf_wheel_speed_push(&st.wr, in->enc_right);
    float v_l = st.wl.v, v_r = st.wr.v;
    float vbat = (float)in->vbat_adc * st.vbat_scale;
    if (vbat < c->vbat_min_v)
        vbat = c->vbat_nominal_v;

    uint8_t driving = mode == LF_MODE_MAPPING || mode == LF_MODE_FAST;
    float v_goal = 0.0f;
    if (driving) {
        lf_odometry_update(odo, dl, dr, c->gyro_heading,                 /* 3.6–3.8 */
                           ((float)in->gyro[2] - st.gyro_bias) * st.gyro_rad_per_digit_step);
        if (measured)
            lf_line_point(odo->x, odo->y, odo->cos_t, odo->sin_t, c->offset_m, h, &st.xl, &st.yl);   /* 3.9 */
        if (mode == LF_MODE_MAPPING) {
            st.seg_T += odo->T;
            st.seg_R += odo->R;
            if (!st.started || odo->s - st.last_s >= c->map_spacing_m
                || fabsf(odo->theta - st.last_theta) >= c->map_angle_step_rad)
                store(in->t_us, measured);
            v_goal = c->mapping_speed_mps;
        } else {
            v_goal = map.has_profile ? fast_speed(odo->s) : 0.0f;
        }
        if (found) {
            st.lost_n = 0;
        } else {
            st.lost_n += 1;
            if ((float)st.lost_n * st.dt > c->lost_stop_s && st.stop == LF_STOP_NONE)
                st.stop = LF_STOP_LINE_LOST;
        }
    } else if (mode == LF_MODE_CALIBRATE) {
        lf_line_calibrate(line, in->adc);                                 /* 2.3 */
        st.gyro_sum += in->gyro[2];
        st.gyro_n += 1;
        st.gyro_bias = (float)st.gyro_sum / (float)st.gyro_n;
    }
    st.started = 1;

    float u = 0.0f, vt_l = 0.0f, vt_r = 0.0f;
    if (driving && st.stop == LF_STOP_NONE) {
        if (line->turn)
            v_goal = 0.0f;                                                /* right angle / line lost: brake, pivot */
        float v_base = st.v_base, dv = v_goal - v_base;                   /* base speed ramp, 4.2 */
        v_base += dv > st.dv_max ? st.dv_max : (dv < -st.dv_max ? -st.dv_max : dv);
        st.v_base = v_base;
        u = lf_line_pid_step(&st.pid, h, measured);                       /* 2.16 / 2.20 */
        vt_l = v_base - 0.5f * u;
        vt_r = v_base + 0.5f * u;
        float volt_l, volt_r;
        lf_wheel_pair_volts(&st.pi_l, &st.pi_r, vt_l - v_l, vt_r - v_r, vbat, &volt_l, &volt_r);   /* 2.15 */
        float k = (float)c->duty_max / vbat;
        out->duty_left = duty(volt_l, k, c->duty_max);
        out->duty_right = duty(volt_r, k, c->duty_max);
        out->brake = 0;
        if (v_base == 0.0f && mode == LF_MODE_FAST && odo->s >= st.s_stop)
            st.stop = LF_STOP_MAP_END;
    } else {
        if (st.stop != LF_STOP_NONE)
            st.v_base = 0.0f;
        out->duty_left = out->duty_right = 0;
        out->brake = mode != LF_MODE_IDLE;
    }

    lf_telemetry *t = &st.tel;
    t->mode = (uint8_t)mode;
    t->stop_reason = (uint8_t)st.stop;
    t->line_found = found;
    t->crossing = line->crossing;
    t->f[LF_TEL_T_S] = (float)(in->t_us - st.t0_us) * 1e-6f;
    t->f[LF_TEL_H_M] = h;
    t->f[LF_TEL_X_M] = odo->x;
    t->f[LF_TEL_Y_M] = odo->y;
    t->f[LF_TEL_THETA_RAD] = odo->theta;
    t->f[LF_TEL_S_M] = odo->s;
    t->f[LF_TEL_LINE_X_M] = st.xl;
    t->f[LF_TEL_LINE_Y_M] = st.yl;
    t->f[LF_TEL_V_BASE_MPS] = st.v_base;
    t->f[LF_TEL_U_LINE_MPS] = u;
    t->f[LF_TEL_V_TARGET_LEFT_MPS] = vt_l;
    t->f[LF_TEL_V_TARGET_RIGHT_MPS] = vt_r;
    t->f[LF_TEL_V_EST_LEFT_MPS] = v_l;
    t->f[LF_TEL_V_EST_RIGHT_MPS] = v_r;
    t->f[LF_TEL_VBAT_V] = vbat;
    return LF_OK;
}

const lf_telemetry *lf_controller_telemetry(void) { return &st.tel; }

uint32_t lf_controller_map_rows(void) { return map.n; }

void lf_controller_map_info(lf_map_info *info)
{
    info->rows = map.n;
    info->truncated = map.full;
    info->has_profile = map.has_profile;
    info->v_corner_mps = map.v_corner;
    info->offset_m = st.c.offset_m;
}

lf_status lf_controller_map_row(uint32_t i, lf_map_row *r)
{
    if (i >= map.n)
        return LF_ERR_RANGE;
    r->t_us = map.t_us[i];
    r->robot_x = map.rx[i];
    r->robot_y = map.ry[i];
    r->robot_theta = map.rth[i];
    r->robot_s = map.rs[i];
    r->robot_k = map.rk[i];
    r->line_x = map.lx[i];
    r->line_y = map.ly[i];
    r->line_s = map.ls[i];
    r->line_k = map.lk[i];
    r->line_found = map.found[i];
    r->profile_k = map.has_profile ? map.pk[i] : NAN;
    r->profile_v = map.has_profile ? map.pv[i] : NAN;
    return LF_OK;
}

const char *lf_controller_name(void) { return LF_CONTROLLER_NAME; }
const char *lf_controller_version(void) { return LF_CONTROLLER_VERSION; }
const char *lf_controller_build_id(void) { return LF_CONTROLLER_VERSION "+" LF_BUILD_ID; }
