/* Cortex-M4F startup for the STM32F405 (QEMU netduinoplus2): vector table, .data/.bss,
 * FPU on, main. A fault ends the QEMU process with exit code LF_EXIT_FAULT through
 * semihosting (QEMU run with -semihosting-config enable=on,target=native; built with
 * LF_SEMIHOSTING), so the rig sees the board die at once instead of waiting for a timeout. */
#include <stdint.h>

#include "usart.h"

extern uint32_t _stack_top, _data_load, _data_start, _data_end, _bss_start, _bss_end;
int main(void);
void reset_handler(void);
void fault_handler(void);

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)

#define LF_EXIT_FAULT 86

void lf_board_exit(int code)
{
#ifdef LF_SEMIHOSTING
    /* SYS_EXIT_EXTENDED (0x20): {ADP_Stopped_ApplicationExit, exit code} → QEMU exits with the code */
    static uint32_t block[2];
    block[0] = 0x20026u;
    block[1] = (uint32_t)code;
    register uint32_t r0 __asm__("r0") = 0x20u;
    register uint32_t *r1 __asm__("r1") = block;
    __asm__ volatile("bkpt 0xAB" : : "r"(r0), "r"(r1) : "memory");
#else
    (void)code;
#endif
    for (;;)
        __asm__ volatile("wfi");
}

void fault_handler(void) { lf_board_exit(LF_EXIT_FAULT); }

void reset_handler(void)
{
    SCB_CPACR |= 0xFu << 20;                 /* CP10, CP11 full access: the FPU, before any float */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    const uint32_t *src = &_data_load;
    for (uint32_t *dst = &_data_start; dst < &_data_end;)
        *dst++ = *src++;
    for (uint32_t *dst = &_bss_start; dst < &_bss_end;)
        *dst++ = 0;
    lf_board_exit(main());
}

/* initial SP, reset, NMI, HardFault, MemManage, BusFault, UsageFault, then the 82 IRQs of
 * the F405; only USART1 (IRQ 37) is used */
__attribute__((section(".isr_vector"), used))
static void (*const vectors[16 + 82])(void) = {
    [0] = (void (*)(void))(uintptr_t)&_stack_top,
    [1] = reset_handler,
    [2] = fault_handler, [3] = fault_handler, [4] = fault_handler, [5] = fault_handler, [6] = fault_handler,
    [16 + 37] = usart1_irq_handler,
};
