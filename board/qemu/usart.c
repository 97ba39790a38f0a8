/* USART1 at 0x40011000. QEMU's stm32f2xx_usart implements SR, DR, BRR, CR1–CR3 and GTPR:
 * RX needs CR1.UE and CR1.RE; a byte sets SR.RXNE (and the IRQ with CR1.RXNEIE) and QEMU
 * offers the next byte only after DR is read, so bytes are taken in the interrupt and the
 * main loop sleeps in WFI meanwhile: a busy-polling vCPU contends with QEMU's I/O thread
 * and is several times slower (docs/qemu.md). TX writes DR straight to the host character
 * device (TXE is always set). QEMU ignores the baud rate and the clocks; BRR is set for
 * 115 200 b/s at the 16 MHz HSI reset clock, and PA9/PA10 to AF7, so the driver also runs
 * on a real F405. */
#include "usart.h"

#define REG(addr) (*(volatile uint32_t *)(addr))
#define RCC_AHB1ENR REG(0x40023830u)
#define RCC_APB2ENR REG(0x40023844u)
#define GPIOA_MODER REG(0x40020000u)
#define GPIOA_AFRH REG(0x40020024u)
#define USART1_SR REG(0x40011000u)
#define USART1_DR REG(0x40011004u)
#define USART1_BRR REG(0x40011008u)
#define USART1_CR1 REG(0x4001100Cu)
#define NVIC_ISER1 REG(0xE000E104u)
#define USART1_IRQN 37u

#define SR_RXNE (1u << 5)
#define SR_TXE (1u << 7)
#define CR1_RE (1u << 2)
#define CR1_TE (1u << 3)
#define CR1_RXNEIE (1u << 5)
#define CR1_UE (1u << 13)

#define RX_SIZE 512u                                     /* a power of two */
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint32_t rx_head, rx_tail;               /* written by the IRQ / by the main loop */

void usart_init(void)
{
    RCC_AHB1ENR |= 1u << 0;                              /* GPIOA clock (QEMU: unimplemented, ignored) */
    RCC_APB2ENR |= 1u << 4;                              /* USART1 clock */
    GPIOA_MODER = (GPIOA_MODER & ~(0xFu << 18)) | (0xAu << 18);   /* PA9, PA10: alternate function */
    GPIOA_AFRH = (GPIOA_AFRH & ~(0xFFu << 4)) | (0x77u << 4);     /* AF7 = USART1 */
    USART1_BRR = 0x8Bu;                                  /* 16 MHz / 115 200 = 8 + 11/16 */
    rx_head = rx_tail = 0;
    USART1_CR1 = CR1_UE | CR1_TE | CR1_RE | CR1_RXNEIE;
    NVIC_ISER1 = 1u << (USART1_IRQN - 32u);
}

void usart1_irq_handler(void)
{
    while (USART1_SR & SR_RXNE) {
        uint8_t c = (uint8_t)USART1_DR;
        uint32_t next = (rx_head + 1u) & (RX_SIZE - 1u);
        if (next != rx_tail) {                           /* full: the byte is dropped (the CRC tells) */
            rx_buf[rx_head] = c;
            rx_head = next;
        }
    }
}

int usart_getc(void)
{
    if (rx_tail == rx_head)
        return -1;
    uint8_t c = rx_buf[rx_tail];
    rx_tail = (rx_tail + 1u) & (RX_SIZE - 1u);
    return c;
}

int usart_getc_wait(void)
{
    for (;;) {
        __asm__ volatile("cpsid i" ::: "memory");        /* no byte can slip in between test and sleep */
        if (rx_tail != rx_head) {
            __asm__ volatile("cpsie i" ::: "memory");
            return usart_getc();
        }
        __asm__ volatile("wfi\n\tcpsie i\n\tisb" ::: "memory");   /* WFI wakes on the pending IRQ */
    }
}

void usart_putc(uint8_t c)
{
    while (!(USART1_SR & SR_TXE))
        ;
    USART1_DR = c;
}

void usart_write(const uint8_t *buf, size_t n)
{
    for (size_t i = 0; i < n; ++i)
        usart_putc(buf[i]);
}
