/* Link script of tiny.S: flash at 0x80000, RAM at 0x20070000 (as the SAM3X8E). */
SECTIONS {
  . = 0x80000;
  .text : { KEEP(*(.vectors)) *(.text*) }
  _ebss = 0x20070100;
}
