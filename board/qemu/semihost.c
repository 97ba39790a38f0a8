/* ARM semihosting transport (see semihost.h). QEMU 7.2, target=native: SYS_OPEN(":tt") binds a
 * guest handle to QEMU's host stdin / stdout; SYS_READ is one read(2) on that descriptor (it
 * blocks the vCPU until the rig writes, then returns what the pipe holds: any chunk, which
 * lfproto's deframer takes as it comes), SYS_WRITE one write(2). Both return the number of
 * bytes NOT transferred; a read that transfers nothing is the end of the stream (the rig closed
 * it) or an error. */
#include "semihost.h"

#include <stddef.h>

#define SYS_OPEN 0x01u
#define SYS_WRITE0 0x04u
#define SYS_WRITE 0x05u
#define SYS_READ 0x06u

#define MODE_R 0u                                    /* fopen "r": ":tt" is stdin */
#define MODE_W 4u                                    /* fopen "w": ":tt" is stdout */

static int32_t in_handle = -1, out_handle = -1;

static int32_t semihost_call(uint32_t op, const void *args)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = args;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

static int32_t open_tt(uint32_t mode)
{
    static const char name[] = ":tt";
    uint32_t args[3] = { (uint32_t)(uintptr_t)name, mode, sizeof name - 1u };
    return semihost_call(SYS_OPEN, args);
}

int semihost_open(void)
{
    in_handle = open_tt(MODE_R);
    out_handle = open_tt(MODE_W);
    return in_handle < 0 || out_handle < 0 ? -1 : 0;
}

int semihost_read(uint8_t *buf, int max)
{
    uint32_t args[3] = { (uint32_t)in_handle, (uint32_t)(uintptr_t)buf, (uint32_t)max };
    int32_t left = semihost_call(SYS_READ, args);
    return left < 0 || left >= max ? -1 : max - left;
}

int semihost_write(const uint8_t *buf, int len)
{
    int done = 0;
    while (done < len) {
        uint32_t args[3] = { (uint32_t)out_handle, (uint32_t)(uintptr_t)(buf + done), (uint32_t)(len - done) };
        int32_t left = semihost_call(SYS_WRITE, args);
        if (left < 0 || left >= len - done)
            return -1;                               /* nothing written: the host end is gone */
        done = len - left;
    }
    return len;
}

void semihost_write0(const char *text) { semihost_call(SYS_WRITE0, text); }
