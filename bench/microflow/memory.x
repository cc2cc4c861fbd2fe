/* Memory of QEMU's mps2-an386 (Cortex-M4, AN386 FPGA image), as QEMU maps it:
 *   0x0000_0000 .. 0x003f_ffff  ZBT SSRAM1, 4 MiB: the image and the vector table
 *   0x2000_0000 .. 0x203f_ffff  ZBT SSRAM2&3, 4 MiB
 * Both are RAM in QEMU. The lengths below are cut to an STM32F4-class part
 * (1 MiB flash, 128 KiB SRAM) so that the linker enforces a realistic budget.
 */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
