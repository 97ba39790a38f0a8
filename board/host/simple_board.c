/*
 * A host program that speaks the rig's protocol through lfproto on a serial port or pty:
 * the example of putting a C firmware into the rig. Its controller is deliberately simple
 * (no map): calibrate the background, then steer by the centroid of the line reading with
 * a proportional term on top of a constant duty.
 *
 *   simple_board PORT        e.g. one end of `socat -d -d pty,raw,echo=0 pty,raw,echo=0`
 */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>
#include <termios.h>
#include <unistd.h>

#include "lfproto.h"

/* ------------------------------------------------------------------ the controller */
typedef struct {
    unsigned n;             /* sensors */
    double pitch_m;         /* sensor pitch */
    int white_line;         /* config line_color: 0 black, 1 white */
    double mapping_speed_mps;
    uint8_t mode;
    double background[LFP_MAX_SENSORS];
    unsigned calibration_frames;
    float h_m;
    int line_found;
    double last_h_m;
    uint32_t last_t_us;
} simple_controller;

enum { BASE_DUTY_PER_MPS = 3000, MIN_CONTRAST = 250 };
static const double STEER_KP = 120000.0;   /* duty difference per metre of line offset */
static const double STEER_KD = 5000.0;  /* ... per metre per second of its change */

static void config_value(void *ctx, const char *key, double value)
{
    simple_controller *c = ctx;
    if (strcmp(key, "sensor_count") == 0) c->n = value >= 3.0 && value <= LFP_MAX_SENSORS ? (unsigned)value : 0;
    else if (strcmp(key, "sensor_pitch_m") == 0) c->pitch_m = value;
    else if (strcmp(key, "line_color") == 0) c->white_line = value != 0.0;
    else if (strcmp(key, "mapping_speed_mps") == 0) c->mapping_speed_mps = value;
}

static int config_apply(void *ctx)
{
    simple_controller *c = ctx;
    return c->n >= 3 && c->n <= LFP_MAX_SENSORS ? 0 : -1;
}

static int set_mode(void *ctx, uint8_t mode)
{
    simple_controller *c = ctx;
    c->mode = mode;
    if (mode == LFP_MODE_CALIBRATE) {
        memset(c->background, 0, sizeof c->background);
        c->calibration_frames = 0;
    }
    return 0;
}

static void step(void *ctx, const lfp_sensor_frame *in, lfp_actuator_frame *out)
{
    simple_controller *c = ctx;
    out->duty_left = out->duty_right = 0;
    out->brake = c->mode == LFP_MODE_CALIBRATE;
    if (c->mode == LFP_MODE_CALIBRATE) {
        c->calibration_frames++;
        for (unsigned k = 0; k < c->n; k++)  /* running mean of the bare background */
            c->background[k] += (in->adc[k] - c->background[k]) / c->calibration_frames;
        return;
    }
    if (c->mode != LFP_MODE_MAPPING && c->mode != LFP_MODE_FAST) return;
    double sum = 0.0, moment = 0.0, peak = 0.0;
    for (unsigned k = 0; k < c->n; k++) {
        double contrast = c->white_line ? c->background[k] - in->adc[k] : in->adc[k] - c->background[k];
        if (contrast < 0.0) contrast = 0.0;
        double y = ((double)k - (c->n - 1) / 2.0) * c->pitch_m;  /* k = 0 is the rightmost sensor */
        sum += contrast;
        moment += contrast * y;
        if (contrast > peak) peak = contrast;
    }
    c->line_found = peak >= MIN_CONTRAST;
    if (!c->line_found) { out->brake = 1; return; }
    c->h_m = (float)(moment / sum);                      /* + = line to the left */
    double dt_s = (uint32_t)(in->t_us - c->last_t_us) * 1e-6;
    double rate = c->last_t_us && dt_s > 0.0 ? (c->h_m - c->last_h_m) / dt_s : 0.0;
    c->last_h_m = c->h_m;
    c->last_t_us = in->t_us;
    double base = c->mapping_speed_mps * BASE_DUTY_PER_MPS;
    double steer = STEER_KP * c->h_m + STEER_KD * rate;
    out->duty_left = (int16_t)(base - steer);
    out->duty_right = (int16_t)(base + steer);
}

static int telemetry(void *ctx, uint32_t *mask, float values[LFP_TEL_COUNT])
{
    simple_controller *c = ctx;
    *mask = 1u << LFP_TEL_H_M | 1u << LFP_TEL_LINE_FOUND;
    values[LFP_TEL_H_M] = c->h_m;
    values[LFP_TEL_LINE_FOUND] = (float)c->line_found;
    return 1;
}

/* ------------------------------------------------------------------ the HAL on a POSIX tty */
static int tty_read(void *ctx, uint8_t *buf, int max)
{
    int fd = *(int *)ctx;
    fd_set ready;
    struct timeval wait = { 0, 200000 };
    FD_ZERO(&ready);
    FD_SET(fd, &ready);
    int n = select(fd + 1, &ready, NULL, NULL, &wait);
    if (n <= 0) return n < 0 && errno != EINTR ? -1 : 0;
    n = (int)read(fd, buf, (size_t)max);
    return n > 0 ? n : -1;  /* readable but nothing: the other end is gone */
}

static int tty_write(void *ctx, const uint8_t *buf, int len)
{
    int fd = *(int *)ctx, done = 0;
    while (done < len) {
        ssize_t n = write(fd, buf + done, (size_t)(len - done));
        if (n < 0 && errno != EINTR) return -1;
        if (n > 0) done += (int)n;
    }
    return done;
}

static lfp_board board;  /* ~5 KB of buffers: static, as on an MCU */

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s PORT\n", argv[0]);
        return 2;
    }
    int fd = open(argv[1], O_RDWR | O_NOCTTY);
    if (fd < 0) {
        fprintf(stderr, "simple_board: %s: %s\n", argv[1], strerror(errno));
        return 2;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(fd, TCSANOW, &tio);
    }
    simple_controller controller = { .n = 10, .pitch_m = 0.012, .mapping_speed_mps = 0.5 };
    lfp_app app = {
        .name = "lfproto-simple-board", .version = "1.0.0", .build_id = "simple-p-1",
        .capabilities = LFP_CAP_TELEMETRY, .sensor_count = 10,
        .sensor_omit = LFP_OMIT_GYRO | LFP_OMIT_ACCEL | LFP_OMIT_MAG, /* it steers by the line sensors alone */
        .ctx = &controller,
        .config_value = config_value, .config_apply = config_apply, .set_mode = set_mode,
        .step = step, .telemetry = telemetry,
    };
    lfp_hal hal = { tty_read, tty_write, &fd };
    lfp_board_init(&board, hal, &app);
    fprintf(stderr, "simple_board: %s %s on %s\n", app.name, app.version, argv[1]);
    lfp_board_boot(&board);
    while (lfp_board_poll(&board) >= 0) {
    }
    fprintf(stderr, "simple_board: port closed after %u sensor frames\n", (unsigned)board.sensor_frames);
    return 0;
}
