/* Start-up of the C harness on the MPS2 boards: the vector table, .data and .bss, the FPU
 * enabled (CPACR), newlib's semihosting handles, main, and an exit through semihosting
 * whose status QEMU returns (0 when main returns 0, 1 otherwise or on a fault). */
#include <stdio.h>

extern unsigned int _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern void initialise_monitor_handles(void);
extern int main(void);

/* SYS_EXIT with ADP_Stopped_ApplicationExit (0x20026) or ADP_Stopped_RunTimeErrorUnknown
 * (0x20023) */
static void __attribute__((noreturn)) semihosting_exit(int failed) {
    register unsigned int r0 __asm__("r0") = 0x18;
    register unsigned int r1 __asm__("r1") = failed ? 0x20023u : 0x20026u;
    __asm__ volatile("bkpt 0xab" : : "r"(r0), "r"(r1) : "memory");
    for (;;) {
    }
}

void fault_handler(void) { semihosting_exit(1); }

void reset_handler(void) {
    unsigned int *src = &_sidata;
    unsigned int *dst = &_sdata;
    int rc;
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0;
    }
    /* CP10 and CP11 (the FPU): full access */
    *(volatile unsigned int *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" : : : "memory");
    initialise_monitor_handles();
    rc = main();
    fflush(stdout);
    semihosting_exit(rc != 0);
}

/* initial stack pointer, reset, NMI, HardFault, MemManage, BusFault, UsageFault */
__attribute__((section(".vectors"), used)) static void (*const vectors[7])(void) = {
    (void (*)(void))(&_estack), reset_handler, fault_handler, fault_handler,
    fault_handler,              fault_handler, fault_handler,
};
