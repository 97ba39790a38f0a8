/* LF_STEP_COST builds: the controller's step (and its mode changes) timed on the emulated core.
 * Linked with -Wl,--wrap=lf_controller_step,--wrap=lf_controller_set_mode, so the controller
 * and lf_app.c are the shipped code; the wrappers read SysTick around the real calls. Run under
 * QEMU with -icount shift=0 (one instruction = 1 ns of virtual time, so SysTick counts
 * instructions × its clock); the figures go to the semihosting console (QEMU's stderr):
 *
 *   lf_cost cal insns=1000000 ticks=T           a loop of known length, once at boot
 *   lf_cost step mode=M n=N sum=S max=X         per mode, every 1024 steps and on a mode change
 *   lf_cost set_mode mode=M ticks=X             each mode change (mode 3: the fast lap's planning)
 *
 * The rig turns ticks into instructions with the calibration (hil/targets/qemu.py, cost=on). */
#ifndef LF_STEP_COST_H
#define LF_STEP_COST_H

void step_cost_init(void);

#endif
