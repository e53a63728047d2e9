/* QEMU mps2-an385 (Cortex-M3, AN385 FPGA image), where the thumbv6m (Cortex-M0) code runs: a
   micro:bit's 16 KiB of RAM do not hold the reference solve and the agent loop. 4 MiB SSRAM1
   at 0 holds the code (our "flash"), SSRAM2/3 at 0x2000_0000 the data. 256 KiB of RAM is
   plenty: the footprint check measures what is used (scripts/firmware.sh, sizes.toml). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 256K
}
