# The C closed-loop example: `make run` builds it against the generated library and runs it.
#   PVTOL_DIR  the library folder written by `pvtol-sym codegen` (default: the committed generated/c)
#   OUT        where the program is built
#   CPPFLAGS   e.g. -DPVTOL_FLOAT for the single-precision build
PVTOL_DIR ?= ../../generated/c
OUT ?= build
CFLAGS ?= -std=c99 -pedantic -Wall -Wextra -Werror -O2
LDLIBS = -lm

LIB_SOURCES = $(PVTOL_DIR)/pvtol_controller.c
LIB_HEADERS = $(PVTOL_DIR)/pvtol_controller.h $(PVTOL_DIR)/pvtol_casadi_kernels.h $(PVTOL_DIR)/pvtol_params_default.h

all: $(OUT)/closed_loop

$(OUT)/closed_loop: closed_loop.c $(LIB_SOURCES) $(LIB_HEADERS)
	mkdir -p $(OUT)
	$(CC) $(CPPFLAGS) $(CFLAGS) -I$(PVTOL_DIR) -o $@ closed_loop.c $(LIB_SOURCES) $(LDLIBS)

run: $(OUT)/closed_loop
	$(OUT)/closed_loop

clean:
	rm -rf $(OUT)

.PHONY: all run clean
