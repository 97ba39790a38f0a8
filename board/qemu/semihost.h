/* The board's byte stream over ARM semihosting instead of USART1 (QEMU only, docs/qemu.md):
 * SYS_OPEN ":tt" gives QEMU's own stdin (mode "r") and stdout (mode "w"), SYS_READ and
 * SYS_WRITE move a whole frame per call where QEMU's USART model hands over one byte per main-
 * loop iteration. Semihosting is a debugger service: on silicon without one the BKPT locks the
 * core up, so this is for QEMU builds (LF_CHANNEL_SEMIHOST) only. */
#ifndef LF_SEMIHOST_H
#define LF_SEMIHOST_H

#include <stdint.h>

int semihost_open(void);                            /* 0, or −1 if ":tt" cannot be opened */
int semihost_read(uint8_t *buf, int max);           /* blocks until ≥ 1 byte; bytes read, or −1 at EOF */
int semihost_write(const uint8_t *buf, int len);    /* all of buf; len, or −1 if the host refused */
void semihost_write0(const char *text);             /* a NUL-terminated text to the debug console */

#endif
