/* The MPS2 FPGA images AN386 (Cortex-M4) and AN500 (Cortex-M7) as QEMU emulates them:
   4 MiB of ZBT SSRAM at 0 (code, vector table) and 4 MiB at 0x20000000 (data, stack). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}
