/* mps2-an500 (Cortex-M7) under QEMU, sized like the Pixhawk 4's STM32F765: code and constants in
   2 MB at 0x0 (QEMU's 4 MB ZBT SSRAM1 there), data, bss and stack in 512 KB at 0x20000000 (ZBT
   SSRAM2/3). A program that would not fit the F765 fails to link. */
MEMORY
{
  FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 2048K
  RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 512K
}
STACK_SIZE = 32K;
ENTRY(Reset_Handler)

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
  .text : { *(.text*) *(.glue_7) *(.glue_7t) } > FLASH
  .rodata : { *(.rodata*) } > FLASH
  /* The recorded trial: kept apart so that the controllers' flash can be stated without it. */
  .inputs : { KEEP(*(.inputs*)) } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  .init_array : {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH
  _sidata = LOADADDR(.data);
  .data : { . = ALIGN(4); _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  .bss (NOLOAD) : { . = ALIGN(4); _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > RAM
  .stack (NOLOAD) : { . = ALIGN(8); __stack_limit = .; . += STACK_SIZE; _estack = .; } > RAM
}
