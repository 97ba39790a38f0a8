/* STM32F405 (QEMU netduinoplus2): 1 MB flash at 0x08000000, 128 KB SRAM at 0x20000000
 * (the main SRAM1 + SRAM2; the 64 KB CCM is not used). */
ENTRY(reset_handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    SRAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

_stack_top = ORIGIN(SRAM) + LENGTH(SRAM);
_stack_size = 8K;

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text : {
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _data_load = LOADADDR(.data);
    .data : {
        . = ALIGN(4);
        _data_start = .;
        *(.data*)
        . = ALIGN(4);
        _data_end = .;
    } > SRAM AT > FLASH
    .bss (NOLOAD) : {
        . = ALIGN(4);
        _bss_start = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        _bss_end = .;
    } > SRAM
    /* the stack below the top of SRAM; the link fails when .data + .bss leave it no room */
    ASSERT(_bss_end + _stack_size <= _stack_top, "SRAM overflow: lower LF_MAP_CAPACITY")
    end = _bss_end;
}
