# The host example board: lfproto + a simple controller, for a serial port or pty.
#   make -C board/host [BUILD=DIR]      → DIR/simple_board (default board/host/build)
BUILD ?= build
CC    ?= gcc
HERE  := $(dir $(lastword $(MAKEFILE_LIST)))
LFP   := $(HERE)../lfproto
CFLAGS := -std=c99 -Wall -Wextra -Werror -Wshadow -O2 -I$(LFP)

$(BUILD)/simple_board: $(HERE)simple_board.c $(LFP)/lfproto.c $(LFP)/lfproto.h | $(BUILD)
	$(CC) $(CFLAGS) $(HERE)simple_board.c $(LFP)/lfproto.c -o $@

$(BUILD):
	mkdir -p $@
