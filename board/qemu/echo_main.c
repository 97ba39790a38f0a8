/* Phase-1 board: echo every byte on USART1 (raw round-trip measurements, smoke test); with
 * LF_CHANNEL_SEMIHOST the same echo over semihosting (QEMU's stdin/stdout, semihost.h), a
 * block per call, until the rig closes the stream. */
#ifdef LF_CHANNEL_SEMIHOST
#include "semihost.h"

int main(void)
{
    static uint8_t buf[512];
    if (semihost_open() != 0)
        return 1;
    for (;;) {
        int n = semihost_read(buf, (int)sizeof buf);
        if (n < 0 || semihost_write(buf, n) < 0)
            return 0;
    }
}
#else
#include "usart.h"

int main(void)
{
    usart_init();
    for (;;)
        usart_putc((uint8_t)usart_getc_wait());
}
#endif
