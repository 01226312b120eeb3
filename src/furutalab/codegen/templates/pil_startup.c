/* Start-up for the processor-in-the-loop run on QEMU's mps2-an386 (Cortex-M4F): a two-entry vector table at
 * address 0, the FPU enabled, then newlib's semihosting C runtime (rdimon), which sets up the stack and heap,
 * calls main and passes its return value to the host as the exit status. */
extern void _start(void);
void pil_reset(void);

__attribute__((section(".vectors"), used)) const void *const pil_vectors[2] = {(void *)0x20400000, (void *)pil_reset};

void pil_reset(void)
{
    *(volatile unsigned long *)0xE000ED88UL |= 0xFUL << 20; /* CPACR: full access to CP10/CP11 (the FPU) */
    __asm volatile("dsb\n\tisb");
    _start();
}
