@ A tiny SAM3X8E image for the virtual Due's own tests (tests_hil_sim/test_virtual_due_machine.py),
@ built by the test with arm-none-eabi-gcc. SysTick at 1 kHz counts milliseconds at 0x20070000;
@ the main loop counts its passes at 0x20070004 and, by the mode word the test writes at
@ 0x20070010 before the run, 0: spins without restarting the watchdog (66 ms), 1: restarts it
@ every pass, 2: restarts it and sleeps in WFI. r2, r3, r12 (which the handler clobbers and the
@ exception frame must restore) and the flags of each compare are checked every pass; a
@ mismatch writes 1 at 0x20070008.
.syntax unified
.thumb
.section .vectors, "a"
.word 0x20088000
.word reset + 1
.fill 13, 4, 0
.word systick + 1

.text
.thumb_func
reset:
  ldr r0, =0xE000ED08      @ VTOR = 0x80000
  ldr r1, =0x00080000
  str r1, [r0]
  ldr r0, =0x400E1A54      @ WDT_MR: WDV = 15 (66 ms), WDD = 15, WDRSTEN
  ldr r1, =0x000F200F
  str r1, [r0]
  ldr r0, =0xE000E014      @ SYST_RVR = 83999 (1 ms at 84 MHz)
  ldr r1, =83999
  str r1, [r0]
  ldr r0, =0xE000E018
  movs r1, #0
  str r1, [r0]
  ldr r0, =0xE000E010      @ SYST_CSR: ENABLE | TICKINT | CLKSOURCE
  movs r1, #7
  str r1, [r0]
  ldr r0, =0x20070010
  ldr r7, [r0]
  movs r2, #0x11
  movs r3, #0x22
  mov r12, r2
loop:
  ldr r0, =0x20070004      @ passes
  ldr r1, [r0]
  adds r1, #1
  str r1, [r0]
  cmp r2, #0x11
  bne broken
  cmp r3, #0x22
  bne broken
  cmp r12, r2
  bne broken
  cmp r7, #0
  beq loop
  ldr r0, =0x400E1A50      @ WDT_CR: key 0xA5, WDRSTT
  ldr r1, =0xA5000001
  str r1, [r0]
  cmp r7, #2
  bne loop
  wfi
  b loop
broken:
  ldr r0, =0x20070008
  movs r1, #1
  str r1, [r0]
  b broken

.thumb_func
systick:
  ldr r0, =0x20070000      @ milliseconds
  ldr r1, [r0]
  adds r1, #1
  str r1, [r0]
  movs r2, #0              @ caller-saved registers and the flags: the frame restores them
  movs r3, #0
  mov r12, r3
  cmp r3, #1
  bx lr
.ltorg
