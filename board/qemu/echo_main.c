/* Phase-1 board: echo every byte on USART1 (raw round-trip measurements, smoke test). */
#include "usart.h"

int main(void)
{
    usart_init();
    for (;;)
        usart_putc((uint8_t)usart_getc_wait());
}
