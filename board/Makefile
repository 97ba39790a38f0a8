# Board-side C: the controller port (controller/), the QEMU netduinoplus2 firmware (qemu/),
# and the host builds of the same sources. One command builds everything:
#
#   make -C board            # = all: host + qemu
#   make -C board host       # host/liblf_controller.so (ctypes tests), host/lf_board (the board on a pty/stdio)
#   make -C board qemu       # qemu/lf_board.elf (the board on USART1), qemu/lf_echo.elf (raw UART echo),
#                            # qemu/lf_board_semihost.elf, qemu/lf_echo_semihost.elf (the same over semihosting)
#   make -C board qemu CFLAGS_EXTRA=-DLF_STEP_COST   # the QEMU boards time the controller's step (step_cost.h)
#   make -C board sil        # sil/liblf_controller_sil.so (the controller to the SIL ABI, sil/lf_sil.h),
#                            # sil/lf_sil_board (any SIL library as a board on stdio or a pty)
#   make -C board BUILD=/tmp/x qemu CFLAGS_EXTRA=-DLF_FAULT_SILENT_AFTER=500   # a board that hangs
#   make -C board simple-board   # the lead's example board (board/host/Makefile) into BUILD/host
#
# BUILD (default board/build) is the output folder; every object goes under it.
# `hil firmware build [--out DIR]` runs this Makefile.

BUILD        ?= build
ifeq ($(origin CC),default)
CC           := gcc
endif
ARM_CC       ?= arm-none-eabi-gcc
CFLAGS_EXTRA ?=
LF_MAP_CAPACITY_QEMU ?= 2000

THIS     := $(lastword $(MAKEFILE_LIST))
HERE     := $(dir $(THIS))
CTRL     := $(HERE)controller
QEMU_DIR := $(HERE)qemu
LFP      := $(HERE)lfproto
SIL      := $(HERE)sil
CTRL_SRC := $(CTRL)/lf_line.c $(CTRL)/lf_motion.c $(CTRL)/lf_map.c $(CTRL)/lf_controller.c $(CTRL)/lf_config_keys.c
CTRL_HDR := $(CTRL)/lf_controller.h $(CTRL)/lf_parts.h $(CTRL)/lf_config_keys.h

APP_SRC  := $(CTRL)/lf_app.c $(LFP)/lfproto.c $(QEMU_DIR)/lf_board.c
APP_HDR  := $(CTRL)/lf_app.h $(LFP)/lfproto.h

# the build id: 8 hex digits of a SHA-256 over the sources and the flags that change behaviour
BUILD_ID := $(shell cat $(CTRL_SRC) $(CTRL_HDR) $(wildcard $(LFP)/*.[ch] $(QEMU_DIR)/*.[ch] $(SIL)/*.[ch]) | \
              { cat; echo '$(CFLAGS_EXTRA) $(LF_MAP_CAPACITY_QEMU)'; } | sha256sum | cut -c1-8)

# the outputs depend on the flags and on this file too: other CFLAGS_EXTRA in the same BUILD rebuilds
FLAGS_STAMP := $(BUILD)/.cflags
DEPS_ALL := $(FLAGS_STAMP) $(THIS)
$(shell mkdir -p $(BUILD) && (echo '$(CFLAGS_EXTRA)' | cmp -s - $(FLAGS_STAMP) || echo '$(CFLAGS_EXTRA)' > $(FLAGS_STAMP)))

WARN     := -std=c99 -Wall -Wextra -Werror -Wshadow
COMMON   := $(WARN) -O2 -ffp-contract=off -I$(CTRL) -I$(LFP) $(CFLAGS_EXTRA)

HOST_CFLAGS := $(COMMON) -fPIC -DLF_BUILD_ID='"$(BUILD_ID)-host"'
SIL_CFLAGS  := $(COMMON) -fPIC -I$(SIL) -DLF_BUILD_ID='"$(BUILD_ID)-sil"'
ARM_ARCH    := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
ARM_CFLAGS  := $(COMMON) $(ARM_ARCH) -ffunction-sections -fdata-sections -fno-common \
               -DLF_MAP_CAPACITY=$(LF_MAP_CAPACITY_QEMU) -DLF_SEMIHOSTING -I$(QEMU_DIR) \
               -DLF_BUILD_ID='"$(BUILD_ID)-f405"'
# the byte stream over semihosting (board/qemu/semihost.c) instead of USART1; build id -f405sh
ARM_SH_CFLAGS := $(filter-out -DLF_BUILD_ID=%,$(ARM_CFLAGS)) -DLF_CHANNEL_SEMIHOST \
               -DLF_BUILD_ID='"$(BUILD_ID)-f405sh"'
ARM_LDFLAGS := $(ARM_ARCH) -nostartfiles --specs=nano.specs -T$(QEMU_DIR)/stm32f405.ld \
               -Wl,--gc-sections -Wl,--no-warn-rwx-segments

.PHONY: all host qemu sil simple-board clean

all: host qemu sil

# ------------------------------------------------------------------ host
host: $(BUILD)/host/liblf_controller.so $(BUILD)/host/lf_board

$(BUILD)/host/liblf_controller.so: $(CTRL_SRC) $(CTRL_HDR) $(DEPS_ALL)
	@mkdir -p $(@D)
	$(CC) $(HOST_CFLAGS) -shared -o $@ $(CTRL_SRC) -lm

$(BUILD)/host/lf_board: $(CTRL_SRC) $(CTRL_HDR) $(APP_SRC) $(APP_HDR) $(DEPS_ALL)
	@mkdir -p $(@D)
	$(CC) $(HOST_CFLAGS) -DLF_HOST -o $@ $(CTRL_SRC) $(APP_SRC) -lm

# ------------------------------------------------------------------ SIL: the controller as a library of lf_sil.h
SIL_SRC := $(CTRL_SRC) $(CTRL)/lf_app.c $(SIL)/lf_sil_controller.c

sil: $(BUILD)/sil/liblf_controller_sil.so $(BUILD)/sil/lf_sil_board

$(BUILD)/sil/liblf_controller_sil.so: $(SIL_SRC) $(CTRL_HDR) $(APP_HDR) $(SIL)/lf_sil.h $(DEPS_ALL)
	@mkdir -p $(@D)
	$(CC) $(SIL_CFLAGS) -shared -o $@ $(SIL_SRC) -lm

SIL_BOARD_SRC := $(SIL)/lf_sil_board.c $(SIL)/lf_sil_app.c $(LFP)/lfproto.c

$(BUILD)/sil/lf_sil_board: $(SIL_BOARD_SRC) $(LFP)/lfproto.h $(SIL)/lf_sil.h $(SIL)/lf_sil_app.h $(DEPS_ALL)
	@mkdir -p $(@D)
	$(CC) $(SIL_CFLAGS) -o $@ $(SIL_BOARD_SRC) -ldl

# ------------------------------------------------------------------ the lead's host example (board/host/)
simple-board:
	$(MAKE) -f $(HERE)host/Makefile BUILD=$(abspath $(BUILD))/host

# ------------------------------------------------------------------ QEMU netduinoplus2 (STM32F405)
QEMU_BASE := $(QEMU_DIR)/startup.c $(QEMU_DIR)/usart.c $(QEMU_DIR)/semihost.c
QEMU_HDR  := $(QEMU_DIR)/usart.h $(QEMU_DIR)/semihost.h $(QEMU_DIR)/stm32f405.ld
# LF_STEP_COST: the step timer, wrapped around the controller's calls (the controller is unchanged)
ifneq ($(findstring -DLF_STEP_COST,$(CFLAGS_EXTRA)),)
BOARD_COST := $(QEMU_DIR)/step_cost.c -Wl,--wrap=lf_controller_step,--wrap=lf_controller_set_mode
endif
BOARD_DEPS := $(QEMU_BASE) $(QEMU_HDR) $(QEMU_DIR)/step_cost.c $(QEMU_DIR)/step_cost.h $(CTRL_SRC) $(CTRL_HDR) \
              $(APP_SRC) $(APP_HDR) $(DEPS_ALL)
ECHO_DEPS  := $(QEMU_BASE) $(QEMU_HDR) $(QEMU_DIR)/echo_main.c $(DEPS_ALL)

qemu: $(BUILD)/qemu/lf_board.elf $(BUILD)/qemu/lf_echo.elf $(BUILD)/qemu/lf_board_semihost.elf \
      $(BUILD)/qemu/lf_echo_semihost.elf

$(BUILD)/qemu/lf_board.elf: $(BOARD_DEPS)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(ARM_LDFLAGS) -o $@ $(QEMU_BASE) $(CTRL_SRC) $(APP_SRC) $(BOARD_COST) -lm

$(BUILD)/qemu/lf_board_semihost.elf: $(BOARD_DEPS)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_SH_CFLAGS) $(ARM_LDFLAGS) -o $@ $(QEMU_BASE) $(CTRL_SRC) $(APP_SRC) $(BOARD_COST) -lm

$(BUILD)/qemu/lf_echo.elf: $(ECHO_DEPS)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_CFLAGS) $(ARM_LDFLAGS) -o $@ $(QEMU_BASE) $(QEMU_DIR)/echo_main.c

$(BUILD)/qemu/lf_echo_semihost.elf: $(ECHO_DEPS)
	@mkdir -p $(@D)
	$(ARM_CC) $(ARM_SH_CFLAGS) $(ARM_LDFLAGS) -o $@ $(QEMU_BASE) $(QEMU_DIR)/echo_main.c

clean:
	rm -rf $(BUILD)
