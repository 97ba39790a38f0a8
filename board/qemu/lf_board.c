/*
 * The board: lfproto (board/lfproto) + the controller (board/controller) on one byte stream.
 * The same main builds for the STM32F405 under QEMU (USART1, board/qemu/usart.c; with
 * LF_CHANNEL_SEMIHOST the stream goes over semihosting instead, board/qemu/semihost.c, a block
 * per call) and, with LF_HOST, for the host: stdin/stdout, or the serial port / pty given as the
 * argument. Only the byte transport differs: the same lfproto and controller code runs on each.
 * LF_STEP_COST (QEMU builds): the controller's step timed on the emulated core (step_cost.c).
 *
 * Faults for the rig's tests (compile time): LF_FAULT_SILENT_AFTER=N — after N sensor frames
 * the board stops answering, like a firmware that hangs; LF_FAULT_CRASH_AFTER=N — it executes
 * an undefined instruction (a HardFault on the MCU, SIGILL on the host). The rig must fail the
 * run with a clear message, never hang.
 */
#ifdef LF_HOST
#define _DEFAULT_SOURCE
#endif
#include "lf_app.h"
#include "lf_controller.h"
#include "lfproto.h"

static lfp_board board;                /* ~5 KB of buffers, static */
static lf_app app;                     /* the controller (its map: most of the RAM) */

#ifdef LF_HOST
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>
#include <termios.h>
#include <unistd.h>

typedef struct { int in, out; } fds;

#ifdef LF_FAULT_SILENT_AFTER
static void hang(void)
{
    for (;;)
        pause();
}
#endif

static int host_read(void *ctx, uint8_t *buf, int max)
{
    fds *f = ctx;
    fd_set ready;
    struct timeval wait = { 0, 200000 };
    FD_ZERO(&ready);
    FD_SET(f->in, &ready);
    int n = select(f->in + 1, &ready, NULL, NULL, &wait);
    if (n <= 0)
        return n < 0 && errno != EINTR ? -1 : 0;
    n = (int)read(f->in, buf, (size_t)max);
    return n > 0 ? n : -1;             /* readable but empty: the other end is gone */
}

static int host_write(void *ctx, const uint8_t *buf, int len)
{
    fds *f = ctx;
    int done = 0;
    while (done < len) {
        ssize_t n = write(f->out, buf + done, (size_t)(len - done));
        if (n < 0 && errno != EINTR)
            return -1;
        if (n > 0)
            done += (int)n;
    }
    return done;
}

static int open_hal(int argc, char **argv, fds *f)
{
    f->in = STDIN_FILENO;
    f->out = STDOUT_FILENO;
    if (argc < 2)
        return 0;
    int fd = open(argv[1], O_RDWR | O_NOCTTY);
    if (fd < 0) {
        fprintf(stderr, "lf_board: %s: %s\n", argv[1], strerror(errno));
        return -1;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(fd, TCSANOW, &tio);
    }
    f->in = f->out = fd;
    return 0;
}
#else
#ifdef LF_FAULT_SILENT_AFTER
static void hang(void)
{
    for (;;)
        __asm__ volatile("wfi");
}
#endif
#ifdef LF_STEP_COST
#include "step_cost.h"
#endif

#ifdef LF_CHANNEL_SEMIHOST
#include "semihost.h"

static int semihost_hal_read(void *ctx, uint8_t *buf, int max)
{
    (void)ctx;
    return semihost_read(buf, max);    /* blocks until bytes are in; −1 once the rig has closed the stream */
}

static int semihost_hal_write(void *ctx, const uint8_t *buf, int len)
{
    (void)ctx;
    return semihost_write(buf, len);
}
#else
#include "usart.h"

static int usart_read(void *ctx, uint8_t *buf, int max)
{
    (void)ctx;
    int n = 0, c = usart_getc_wait();  /* sleeps (WFI) until a byte is in, then takes what is there */
    do
        buf[n++] = (uint8_t)c;
    while (n < max && (c = usart_getc()) >= 0);
    return n;
}

static int usart_hal_write(void *ctx, const uint8_t *buf, int len)
{
    (void)ctx;
    usart_write(buf, (size_t)len);
    return len;
}
#endif
#endif

static void serve(lfp_hal hal)
{
    lfp_board_init(&board, hal, lf_app_init(&app));
    lfp_board_boot(&board);
    while (lfp_board_poll(&board) >= 0) {
#ifdef LF_FAULT_SILENT_AFTER
        if (board.sensor_frames >= (uint32_t)(LF_FAULT_SILENT_AFTER))
            hang();                    /* reads nothing, answers nothing */
#endif
#ifdef LF_FAULT_CRASH_AFTER
        if (board.sensor_frames >= (uint32_t)(LF_FAULT_CRASH_AFTER))
            __builtin_trap();
#endif
    }
}

#ifdef LF_HOST
int main(int argc, char **argv)
{
    fds f;
    if (open_hal(argc, argv, &f) != 0)
        return 2;
    fprintf(stderr, "lf_board: %s %s on %s\n", lf_controller_name(), lf_controller_build_id(),
            argc > 1 ? argv[1] : "stdin/stdout");
    serve((lfp_hal){ host_read, host_write, &f });
    return 0;
}
#else
int main(void)
{
#ifdef LF_STEP_COST
    step_cost_init();
#endif
#ifdef LF_CHANNEL_SEMIHOST
    if (semihost_open() != 0)
        return 1;
    serve((lfp_hal){ semihost_hal_read, semihost_hal_write, 0 });   /* returns when the rig closes */
#else
    usart_init();
    serve((lfp_hal){ usart_read, usart_hal_write, 0 });
#endif
    return 0;
}
#endif
