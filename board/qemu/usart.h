/* Clock-free USART1 driver for the STM32F405 (QEMU's stm32f2xx_usart model): RX by the
 * RXNE interrupt into a ring buffer, TX by polling; the CPU sleeps (WFI) while it waits. */
#ifndef LF_USART_H
#define LF_USART_H

#include <stddef.h>
#include <stdint.h>

void usart_init(void);
int usart_getc(void);                              /* a byte, or −1 when none is waiting */
int usart_getc_wait(void);                         /* a byte; sleeps until one arrives */
void usart_putc(uint8_t c);
void usart_write(const uint8_t *buf, size_t n);
void usart1_irq_handler(void);

#endif
