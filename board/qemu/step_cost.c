/* See step_cost.h. Only built into LF_STEP_COST ELFs. */
#include "step_cost.h"

#include <stdint.h>

#include "lf_controller.h"
#include "semihost.h"

#define REG(addr) (*(volatile uint32_t *)(addr))
#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)
#define SYST_MASK 0xFFFFFFu                     /* a 24-bit down-counter */
#define CAL_LOOPS 500000u                       /* two instructions each */
#define REPORT_EVERY 1024u

lf_status __real_lf_controller_step(lf_controller *ctl, const lf_sensor_frame *in, lf_actuator_frame *out);
lf_status __real_lf_controller_set_mode(lf_controller *ctl, lf_mode mode);
lf_status __wrap_lf_controller_step(lf_controller *ctl, const lf_sensor_frame *in, lf_actuator_frame *out);
lf_status __wrap_lf_controller_set_mode(lf_controller *ctl, lf_mode mode);

typedef struct {
    uint32_t n, max;
    uint64_t sum;
} cost_stat;

static cost_stat steps[LF_MODE_FAST + 1];
static int last_mode = -1;                      /* the mode of the last step */

static uint32_t ticks_since(uint32_t t0) { return (t0 - SYST_CVR) & SYST_MASK; }

static char *put_text(char *p, const char *s)
{
    while (*s)
        *p++ = *s++;
    return p;
}

static char *put_u64(char *p, uint64_t v)
{
    char digits[20];
    int n = 0;
    do
        digits[n++] = (char)('0' + v % 10u);
    while ((v /= 10u) != 0);
    while (n)
        *p++ = digits[--n];
    return p;
}

static char *put_field(char *p, const char *name, uint64_t v) { return put_u64(put_text(p, name), v); }

static void emit(char *line, char *end)
{
    *end++ = '\n';
    *end = 0;
    semihost_write0(line);
}

static void report_steps(int mode)
{
    char line[128], *p = line;
    const cost_stat *s = &steps[mode];
    p = put_field(p, "lf_cost step mode=", (uint64_t)mode);
    p = put_field(p, " n=", s->n);
    p = put_field(p, " sum=", s->sum);
    emit(line, put_field(p, " max=", s->max));
}

void step_cost_init(void)
{
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0;
    SYST_CSR = (1u << 2) | 1u;                  /* the processor clock, counting, no interrupt */
    uint32_t n = CAL_LOOPS, t0 = SYST_CVR;
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    uint32_t ticks = ticks_since(t0);
    char line[96];
    emit(line, put_field(put_field(line, "lf_cost cal insns=", 2u * CAL_LOOPS), " ticks=", ticks));
}

lf_status __wrap_lf_controller_step(lf_controller *ctl, const lf_sensor_frame *in, lf_actuator_frame *out)
{
    uint32_t t0 = SYST_CVR;
    lf_status status = __real_lf_controller_step(ctl, in, out);
    uint32_t ticks = ticks_since(t0);
    int mode = lf_controller_telemetry(ctl)->mode;
    if (mode >= 0 && mode <= LF_MODE_FAST) {
        cost_stat *s = &steps[mode];
        s->n++;
        s->sum += ticks;
        if (ticks > s->max)
            s->max = ticks;
        if (s->n % REPORT_EVERY == 0u)
            report_steps(mode);
        last_mode = mode;
    }
    return status;
}

lf_status __wrap_lf_controller_set_mode(lf_controller *ctl, lf_mode mode)
{
    if (last_mode >= 0 && steps[last_mode].n % REPORT_EVERY != 0u)
        report_steps(last_mode);                /* the lap that ends: its figures so far */
    uint32_t t0 = SYST_CVR;
    lf_status status = __real_lf_controller_set_mode(ctl, mode);
    uint32_t ticks = ticks_since(t0);
    char line[96];
    emit(line, put_field(put_field(line, "lf_cost set_mode mode=", (uint64_t)mode), " ticks=", ticks));
    return status;
}
