# fgslam build. Respects CC, CFLAGS, LDFLAGS, PREFIX, DESTDIR; the project's
# own flags live in FGS_CFLAGS. Every src/*.c goes into libfgslam.a (the core),
# port/*.c into libfgslam-port.a, tools/lib/*.c into libfgstools.a (host only),
# each tools/*.c is one program in build/bin, each tests/test_*.c one cmocka
# test in build/tests.
#
# Configurations (each in its own BUILD directory, so they never clobber each
# other; `make clean` of the default removes them all):
#   make                                        host, float       -> build/
#   make FIXED=1                                host, Q16.16      -> build/fixed/
#   make CROSS=i686-linux-gnu- MARCH=pentium3   32-bit x86 PC104  -> build/i686-pentium3/
#   (combinations too: build/i686-pentium3-fixed/). `make ... test` runs the
#   suite of that configuration; cross builds run it under $(EMU) (qemu-user).
# `make size`, `make stack`, `make check-core`: the bare-metal core checks
# (.ci/core.py: arm-none-eabi-gcc, i686-linux-gnu-gcc), independent of the configuration.

CROSS    ?=
MARCH    ?=
FIXED    ?= 0
ifneq ($(CROSS),)
ifeq ($(origin CC),default)
CC       := $(CROSS)gcc
endif
ifeq ($(origin AR),default)
AR       := $(CROSS)ar
endif
endif
CC       ?= cc
AR       ?= ar
PREFIX   ?= /usr/local
CFLAGS   ?= -O2 -g

# configuration name: [arch][-march][-fixed]
fgs_empty :=
fgs_space := $(fgs_empty) $(fgs_empty)
FGS_CONF := $(subst $(fgs_space),-,$(strip $(firstword $(subst -, ,$(CROSS))) $(MARCH) $(if $(filter 1,$(FIXED)),fixed)))
BUILD    ?= $(if $(FGS_CONF),build/$(FGS_CONF),build)

# Cross pkg-config: the triplet's wrapper if installed, else the Debian
# multiarch directory of the compiler's target.
ifneq ($(CROSS),)
FGS_MULTIARCH := $(shell $(CC) -print-multiarch 2>/dev/null)
PKG      ?= $(if $(shell command -v $(CROSS)pkg-config 2>/dev/null),$(CROSS)pkg-config,PKG_CONFIG_LIBDIR=/usr/lib/$(FGS_MULTIARCH)/pkgconfig:/usr/share/pkgconfig pkg-config)
# the emulator that runs this configuration's tests (and the tools they start)
FGS_QEMU_ARCH := $(patsubst i%86,i386,$(firstword $(subst -, ,$(CROSS))))
QEMU_CPU ?= $(if $(MARCH),$(MARCH),pentium2)
EMU      ?= qemu-$(FGS_QEMU_ARCH) -cpu $(QEMU_CPU)
else
PKG      ?= pkg-config
EMU      ?=
endif

FGS_CONF_CFLAGS := $(if $(MARCH),-march=$(MARCH)) $(if $(filter 1,$(FIXED)),-DFGS_FIXED=1)

# make SANITIZE=1 test: the whole tree with ASan + UBSan, stopping at the
# first report, in its own build directory (float-cast-overflow named: gcc
# leaves it out of "undefined").
ifeq ($(SANITIZE),1)
BUILD    := $(if $(FGS_CONF),build/san-$(FGS_CONF),build/san)
export FGS_SAN := -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer
override CFLAGS  += $(FGS_SAN)
override LDFLAGS += $(FGS_SAN)
endif
# tests that run the tools take them from this build; in a cross build
# through wrappers that start each one under the emulator
ifneq ($(EMU),)
FGS_EMU_BIN := $(BUILD)/emu-bin
export FGS_BIN_DIR ?= $(FGS_EMU_BIN)
endif
export FGS_BIN_DIR ?= $(BUILD)/bin

FGS_WARN   := -std=c99 -Wall -Wextra -Werror -pedantic
FGS_CFLAGS := $(FGS_WARN) $(FGS_CONF_CFLAGS) -Iinclude -MMD -MP
# The libraries (src/, port/) export only what FGS_API marks (common.h):
# every other external symbol is hidden, so a shared build exports the API
# and nothing else, and the static archives' objects carry the same mark
# (tests/check_api.sh checks both).
FGS_LIB_CFLAGS := -fvisibility=hidden
# 64-bit file offsets on 32-bit targets too: logs past 2 GiB, and readdir()
# on filesystems with 64-bit directory cookies
HOST_CFLAGS := $(FGS_CFLAGS) -D_POSIX_C_SOURCE=200809L -D_FILE_OFFSET_BITS=64 -Itools/lib -Iport

DEP_PKGS   := zlib libserialport
DEP_CFLAGS := $(shell $(PKG) --cflags $(DEP_PKGS) 2>/dev/null)
DEP_LIBS   := $(shell $(PKG) --libs $(DEP_PKGS) 2>/dev/null) -lstb -lm
TEST_CFLAGS := $(shell $(PKG) --cflags cmocka 2>/dev/null)
TEST_LIBS   := $(shell $(PKG) --libs cmocka 2>/dev/null)

CORE_SRC  := $(wildcard src/*.c)
PORT_SRC  := $(wildcard port/*.c)
TLIB_SRC  := $(wildcard tools/lib/*.c)
TOOL_SRC  := $(wildcard tools/*.c)
TEST_SRC  := $(wildcard tests/test_*.c)
TSUP_SRC  := $(wildcard tests/support/*.c)

CORE_OBJ  := $(CORE_SRC:%.c=$(BUILD)/obj/%.o)
PORT_OBJ  := $(PORT_SRC:%.c=$(BUILD)/obj/%.o)
TLIB_OBJ  := $(TLIB_SRC:%.c=$(BUILD)/obj/%.o)
TSUP_OBJ  := $(TSUP_SRC:%.c=$(BUILD)/obj/%.o)
TOOLS     := $(TOOL_SRC:tools/%.c=$(BUILD)/bin/%)
TESTS     := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)

LIB       := $(BUILD)/libfgslam.a
PORTLIB   := $(BUILD)/libfgslam-port.a
TOOLLIB   := $(BUILD)/libfgstools.a
HOSTLIBS  := $(TOOLLIB) $(PORTLIB) $(LIB)

.PHONY: all lib portlib tools tests test check-api bench bench-spread demo install install-core install-port clean size stack check-core
.SECONDARY:
all: lib tools

lib: $(LIB)
portlib: $(PORTLIB)
tools: $(TOOLS)
tests: $(TESTS)

# the libraries' objects also depend on this file: their flags (visibility) live here
$(BUILD)/obj/src/%.o: src/%.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(FGS_CFLAGS) $(FGS_LIB_CFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/obj/port/%.o: port/%.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(FGS_LIB_CFLAGS) $(DEP_CFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/obj/tools/%.o: tools/%.c
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(DEP_CFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/obj/tests/%.o: tests/%.c
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -Itests/support $(DEP_CFLAGS) $(TEST_CFLAGS) $(CFLAGS) -c $< -o $@

$(LIB): $(CORE_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && $(AR) rcs $@ $^

$(PORTLIB): $(PORT_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && $(AR) rcs $@ $^

$(TOOLLIB): $(TLIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && $(AR) rcs $@ $^

$(BUILD)/bin/%: $(BUILD)/obj/tools/%.o $(HOSTLIBS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(LDFLAGS) $< $(HOSTLIBS) $(DEP_LIBS) -o $@

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(TSUP_OBJ) $(HOSTLIBS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(LDFLAGS) $< $(TSUP_OBJ) $(HOSTLIBS) $(DEP_LIBS) $(TEST_LIBS) -o $@

# The test runner prints each cmocka summary and one closing line.
test: $(TESTS) $(TOOLS) $(if $(EMU),$(TOOLS:$(BUILD)/bin/%=$(FGS_EMU_BIN)/%)) check-api
	@FGS_TEST_RUNNER="$(EMU)" CC="$(CC)" sh tests/run.sh $(TESTS)

# Each library exports its FGS_API functions and nothing else (static
# archives and a -shared build of the core): tests/check_api.py.
check-api: $(LIB) $(PORTLIB)
	@python3 tests/check_api.py $(BUILD) --cc "$(CC)" --cflags "$(FGS_WARN) $(FGS_CONF_CFLAGS) -O2"

ifneq ($(EMU),)
$(FGS_EMU_BIN)/%: $(BUILD)/bin/%
	@mkdir -p $(dir $@)
	@printf '#!/bin/sh\nexec %s "%s" "$$@"\n' "$(EMU)" "$(abspath $<)" >$@ && chmod +x $@
endif

# make fuzz FUZZ_SECONDS=N: each fuzz/fuzz_*.c harness for N seconds (clang + libFuzzer).
FUZZ_SECONDS ?= 60
.PHONY: fuzz
fuzz:
	@FUZZ_SECONDS=$(FUZZ_SECONDS) sh fuzz/run.sh

bench: all
	@BUILD=$(BUILD) sh bench/bench.sh

bench-spread: all
	@BUILD=$(BUILD) sh bench/spread.sh

demo: all
	@BUILD=$(BUILD) sh tools/demo.sh

# make mutate [MUTATE_ARGS="-j 1 ga_*"]: each mutation of bench/mutations.txt
# in a scratch copy under build/mutate/, built and tested (docs/mutate.md).
.PHONY: mutate
mutate:
	@python3 bench/mutate.py $(MUTATE_ARGS)

# Bare-metal core (arm-none-eabi): per target .text/.data/.bss and sizeof of
# the big structs; the deepest stack of fgs_slam_update; the link checks
# (no heap, no libc beyond string.h, no float in the fixed build).
size:
	@python3 .ci/core.py size

stack:
	@python3 .ci/core.py stack

check-core:
	@python3 .ci/core.py check
	@python3 .ci/core.py check --opt=-Os

# make install: the core (libfgslam.a, its headers, fgslam.pc; builds with
# the compiler alone) and the port (libfgslam-port.a, lms200.h p2os.h
# serial.h, fgslam-port.pc; needs libserialport). install-core /
# install-port: one of them (a board without libserialport: install-core).
# No tool is built: zlib and stb are the tools' alone.
FGS_PORT_H := include/fgslam/lms200.h include/fgslam/p2os.h include/fgslam/serial.h
FGS_CORE_H := $(filter-out $(FGS_PORT_H),$(wildcard include/fgslam/*.h))
FGS_VERSION = $(shell sed -n 's/^#define FGS_VERSION_STRING "\(.*\)"/\1/p' include/fgslam/config.h)
fgs_pc = sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@CONF_CFLAGS@|$(if $(filter 1,$(FIXED)), -DFGS_FIXED=1)|' \
    -e 's|@CONF_LIBS@|$(if $(filter 1,$(FIXED)),, -lm)|' -e 's|@VERSION@|$(FGS_VERSION)|' $(1) > $(2)

install: install-core install-port

install-core: $(LIB)
	install -d $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/include/fgslam/internal
	install -m 644 $(LIB) $(DESTDIR)$(PREFIX)/lib/
	install -m 644 $(FGS_CORE_H) $(DESTDIR)$(PREFIX)/include/fgslam/
	install -m 644 include/fgslam/internal/*.h $(DESTDIR)$(PREFIX)/include/fgslam/internal/
	$(call fgs_pc,fgslam.pc.in,$(DESTDIR)$(PREFIX)/lib/pkgconfig/fgslam.pc)

install-port: $(PORTLIB)
	install -d $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/include/fgslam
	install -m 644 $(PORTLIB) $(DESTDIR)$(PREFIX)/lib/
	install -m 644 $(FGS_PORT_H) $(DESTDIR)$(PREFIX)/include/fgslam/
	$(call fgs_pc,fgslam-port.pc.in,$(DESTDIR)$(PREFIX)/lib/pkgconfig/fgslam-port.pc)

clean:
	rm -rf $(BUILD)

-include $(wildcard $(BUILD)/obj/*/*.d $(BUILD)/obj/*/*/*.d)
