# libanchordem — one GNU Makefile.
#   make               static + shared library (soname on the major) + anchordem.pc
#   make check         unit and physics tests (Check);  make check SANITIZE=1 under ASan+UBSan
#   make check-valgrind the Check binary under valgrind memcheck (slow; CK_RUN_SUITE selects)
#   make fuzz          libFuzzer harnesses (clang);  make fuzz-seeds  the checkpoint seeds
#   make demo          the main job at its embedded default scale
#   make examples      example programs;  make bench  benchmarks (-O3 -march=native)
#   make install PREFIX=/usr/local DESTDIR=   make uninstall   make installcheck
#   make deps          install missing Debian packages (apt-get; needs root)
#   make MPI=1 examples   build with OpenMPI's mpicc into build/mpi: stable_region, calibrate and
#                      diagnose --prove spread their directions/seeds/labs over `mpirun` ranks
#                      (docs/cluster.md)
#   make check-mpi     serial vs `mpirun -np 2`: the test-scale sweep, compression calibration
#                      and diagnosis proof, outputs byte for byte

VERSION_MAJOR := $(shell sed -n 's/^\#define AD_VERSION_MAJOR \([0-9]*\).*/\1/p' include/anchordem/base.h)
VERSION_MINOR := $(shell sed -n 's/^\#define AD_VERSION_MINOR \([0-9]*\).*/\1/p' include/anchordem/base.h)
VERSION_PATCH := $(shell sed -n 's/^\#define AD_VERSION_PATCH \([0-9]*\).*/\1/p' include/anchordem/base.h)
VERSION := $(VERSION_MAJOR).$(VERSION_MINOR).$(VERSION_PATCH)

PREFIX ?= /usr/local
DESTDIR ?=
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include

CC ?= gcc
ifeq ($(CC),cc)
CC := gcc
endif
WARN := -Wall -Wextra -Wpedantic
# -fno-math-errno: sqrt is one instruction; -fno-trapping-math: FP operations may be
# computed speculatively, so the contact loop's selects vectorise (results unchanged)
STD := -std=c11 -D_POSIX_C_SOURCE=200809L -fno-math-errno -fno-trapping-math
OPT ?= -O2 -g
DEP_PKGS := gsl
# CHOLMOD (SuiteSparse) and GLPK: Debian 12 ships no cholmod.pc or glpk.pc, so fall back to the plain flags.
HAVE_CHOLMOD_PC := $(shell pkg-config --exists cholmod 2>/dev/null && echo 1)
ifeq ($(HAVE_CHOLMOD_PC),1)
CHOLMOD_CFLAGS := $(shell pkg-config --cflags cholmod)
CHOLMOD_LIBS := $(shell pkg-config --libs cholmod)
PC_REQUIRES := gsl cholmod
PC_CHOLMOD_LIBS := -lglpk
else
CHOLMOD_CFLAGS := -I/usr/include/suitesparse
CHOLMOD_LIBS := -lcholmod -lsuitesparseconfig
PC_REQUIRES := gsl
PC_CHOLMOD_LIBS := $(CHOLMOD_LIBS) -lglpk
endif
# MPI=1: the same sources through mpicc (Debian libopenmpi-dev); the examples see AD_MPI. The
# library itself calls no MPI.
MPI ?= 0
ifeq ($(MPI),1)
CC := mpicc
BUILD ?= build/mpi
MPI_CPPFLAGS := -DAD_MPI=1
endif
SANITIZE ?= 0
ifeq ($(SANITIZE),1)
BUILD ?= build/sanitize
OPT := -O2 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined
SANLDFLAGS := -fsanitize=address,undefined
else
BUILD ?= build
SANLDFLAGS :=
endif

CPPFLAGS_ALL := $(MPI_CPPFLAGS) -Iinclude -Ilib $(shell pkg-config --cflags $(DEP_PKGS) 2>/dev/null) $(CHOLMOD_CFLAGS)
CFLAGS_ALL := $(STD) $(WARN) $(OPT) -fopenmp -fPIC $(CFLAGS)
LIBS_DEP := $(CHOLMOD_LIBS) -lglpk $(shell pkg-config --libs $(DEP_PKGS) 2>/dev/null || echo -lgsl -lgslcblas) -lm
LDFLAGS_ALL := -fopenmp $(SANLDFLAGS) $(LDFLAGS)

LIB_SRC := $(sort $(wildcard lib/*/*.c))
LIB_OBJ := $(patsubst lib/%.c,$(BUILD)/obj/%.o,$(LIB_SRC))
STATIC := $(BUILD)/libanchordem.a
SHARED := $(BUILD)/libanchordem.so.$(VERSION)
SONAME := libanchordem.so.$(VERSION_MAJOR)
PCFILE := $(BUILD)/anchordem.pc

TEST_SRC := $(sort $(wildcard tests/*.c))
TEST_BIN := $(BUILD)/tests/check_anchordem
EXAMPLE_SRC := $(sort $(wildcard examples/*.c))
EXAMPLE_BIN := $(patsubst examples/%.c,$(BUILD)/examples/%,$(EXAMPLE_SRC))

BENCH_BUILD := build/bench
BENCH_OPT := -O3 -march=native -g
BENCH_SRC := $(sort $(wildcard bench/*.c))

DEMO_SCALE ?= demo
DEMO_OUT ?= demo_out

.PHONY: all deps check demo prove examples bench install uninstall installcheck clean lib fuzz fuzz-seeds check-valgrind check-mpi

all: deps lib

lib: $(STATIC) $(SHARED) $(PCFILE)

deps:
	@sh .ci/deps.sh

$(BUILD)/obj/%.o: lib/%.c $(wildcard include/anchordem/*.h) $(wildcard lib/*/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(CFLAGS_ALL) -c $< -o $@

$(STATIC): $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(SHARED): $(LIB_OBJ)
	$(CC) -shared -Wl,-soname,$(SONAME) $(LDFLAGS_ALL) -o $@ $^ $(LIBS_DEP)
	ln -sf libanchordem.so.$(VERSION) $(BUILD)/$(SONAME)
	ln -sf $(SONAME) $(BUILD)/libanchordem.so

$(PCFILE): pkgconfig/anchordem.pc.in include/anchordem/base.h Makefile
	@mkdir -p $(dir $@)
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@LIBDIR@|$(LIBDIR)|g' \
	    -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|g' -e 's|@VERSION@|$(VERSION)|g' \
	    -e 's|@REQUIRES_PRIVATE@|$(PC_REQUIRES)|g' -e 's|@CHOLMOD_LIBS@|$(PC_CHOLMOD_LIBS)|g' $< > $@

CHECK_CFLAGS = $(shell pkg-config --cflags check 2>/dev/null)
CHECK_LIBS = $(shell pkg-config --libs check 2>/dev/null || echo -lcheck -lsubunit -lrt -lpthread)

$(TEST_BIN): $(TEST_SRC) $(wildcard tests/*.h) $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(CFLAGS_ALL) $(CHECK_CFLAGS) -Itests $(TEST_SRC) $(STATIC) \
	    $(LDFLAGS_ALL) $(CHECK_LIBS) $(LIBS_DEP) -o $@

# CK_TIMEOUT_MULTIPLIER stretches the per-case timeouts under the sanitizers. The suites run
# as CHECK_SHARDS processes side by side (one per core by default; tests/check_main.c).
CHECK_SHARDS ?= $(shell nproc 2>/dev/null || echo 1)
check: deps $(TEST_BIN)
	OMP_WAIT_POLICY=PASSIVE CK_TIMEOUT_MULTIPLIER=$(if $(filter 1,$(SANITIZE)),6,1) \
	    sh tests/run_shards.sh $(TEST_BIN) $(CHECK_SHARDS)

$(BUILD)/examples/%: examples/%.c $(STATIC)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(CFLAGS_ALL) $< $(STATIC) $(LDFLAGS_ALL) $(LIBS_DEP) -o $@

examples: deps $(EXAMPLE_BIN)

demo: deps $(BUILD)/examples/stable_region
	$(BUILD)/examples/stable_region --scale $(DEMO_SCALE) --out $(DEMO_OUT)

# The diagnosis proof (docs/diagnosis.md §12): planted, concealed effects, diagnosed blind
PROVE_CASES ?= 30
PROVE_OUT ?= prove_out
PROVE_ARGS ?= --lab-casts model
prove: deps $(BUILD)/examples/diagnose
	$(BUILD)/examples/diagnose --prove --cases $(PROVE_CASES) --out $(PROVE_OUT) $(PROVE_ARGS)

# The MPI build's bit-identity check (needs libopenmpi-dev): the sweep (CHECK_MPI_DIRECTIONS=10
# for all of Table 4, default 3), the compression calibration's seeds (CHECK_MPI_SEEDS, default
# 2) and the proof's labs (CHECK_MPI_CASES, default 4); minutes.
check-mpi: deps examples
	$(MAKE) --no-print-directory MPI=1 examples
	sh tests/check_mpi.sh build/mpi/examples/stable_region

# Benchmarks: a separate optimised build of the library and the bench programs.
bench: deps
	$(MAKE) --no-print-directory BUILD=$(BENCH_BUILD) OPT="$(BENCH_OPT)" lib
	@mkdir -p $(BENCH_BUILD)/bin
	for s in $(BENCH_SRC); do \
	  $(CC) $(CPPFLAGS_ALL) $(STD) $(WARN) $(BENCH_OPT) -fopenmp $$s $(BENCH_BUILD)/libanchordem.a \
	    -fopenmp $(LIBS_DEP) -o $(BENCH_BUILD)/bin/$$(basename $$s .c) || exit 1; done

install: lib
	install -d $(DESTDIR)$(LIBDIR) $(DESTDIR)$(INCLUDEDIR)/anchordem $(DESTDIR)$(LIBDIR)/pkgconfig
	install -m 644 include/anchordem/*.h $(DESTDIR)$(INCLUDEDIR)/anchordem/
	install -m 644 $(STATIC) $(DESTDIR)$(LIBDIR)/
	install -m 755 $(SHARED) $(DESTDIR)$(LIBDIR)/
	ln -sf libanchordem.so.$(VERSION) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(LIBDIR)/libanchordem.so
	install -m 644 $(PCFILE) $(DESTDIR)$(LIBDIR)/pkgconfig/anchordem.pc

uninstall:
	rm -f $(DESTDIR)$(LIBDIR)/libanchordem.a $(DESTDIR)$(LIBDIR)/libanchordem.so \
	      $(DESTDIR)$(LIBDIR)/$(SONAME) $(DESTDIR)$(LIBDIR)/libanchordem.so.$(VERSION) \
	      $(DESTDIR)$(LIBDIR)/pkgconfig/anchordem.pc
	rm -rf $(DESTDIR)$(INCLUDEDIR)/anchordem

# Install into a stage folder, then build and run an example with pkg-config only.
STAGE := $(CURDIR)/build/stage
installcheck: deps
	rm -rf $(STAGE) build/installcheck
	$(MAKE) --no-print-directory BUILD=build/installcheck PREFIX=$(STAGE) install
	mkdir -p build/installcheck/bin
	PKG_CONFIG_PATH=$(STAGE)/lib/pkgconfig sh -c '$(CC) examples/hello_bed.c \
	    $$(pkg-config --cflags --libs anchordem) -o build/installcheck/bin/hello_bed'
	LD_LIBRARY_PATH=$(STAGE)/lib build/installcheck/bin/hello_bed
	readelf -d $(STAGE)/lib/libanchordem.so | grep -q 'SONAME.*\[$(SONAME)\]'
	PKG_CONFIG_PATH=$(STAGE)/lib/pkgconfig sh -c '$(CC) examples/hello_bed.c \
	    $$(pkg-config --cflags anchordem) $(STAGE)/lib/libanchordem.a \
	    $$(pkg-config --libs-only-other --libs-only-l --static anchordem | sed "s/-lanchordem//") \
	    -o build/installcheck/bin/hello_bed_static'
	build/installcheck/bin/hello_bed_static
	$(MAKE) --no-print-directory BUILD=build/installcheck PREFIX=$(STAGE) uninstall
	test ! -e $(STAGE)/lib/pkgconfig/anchordem.pc
	@echo "installcheck: OK"

# libFuzzer harnesses (clang; Debian clang + libclang-rt-14-dev): build/fuzz/<name>, one per
# reader (recording CSV, materials file, STL mesh, checkpoint, study journal); run e.g.
# build/fuzz/fuzz_materials -max_total_time=60 (seeds: data/materials.txt, fuzz/seeds_stl/,
# fuzz/seeds_recording/, fuzz/seeds_checkpoint/, fuzz/seeds_journal/; .ci/run shows the CI
# invocations)
# The library is compiled once for all harnesses (coverage-instrumented objects in
# build/fuzz/obj, -fsanitize=fuzzer-no-link), each harness linked against them.
FUZZ_SRC := $(sort $(wildcard fuzz/*.c))
FUZZ_BIN := $(patsubst fuzz/%.c,build/fuzz/%,$(FUZZ_SRC))
FUZZ_OBJ := $(patsubst lib/%.c,build/fuzz/obj/%.o,$(LIB_SRC))
FUZZ_CFLAGS := $(CPPFLAGS_ALL) -std=c11 -D_POSIX_C_SOURCE=200809L -g -O1 -fopenmp -Wno-pass-failed
fuzz: $(FUZZ_BIN)
.SECONDARY: $(FUZZ_OBJ)

build/fuzz/obj/%.o: lib/%.c $(wildcard include/anchordem/*.h) $(wildcard lib/*/*.h)
	@mkdir -p $(dir $@)
	clang $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link,address,undefined -c $< -o $@

build/fuzz/%: fuzz/%.c $(FUZZ_OBJ)
	clang $(FUZZ_CFLAGS) -fsanitize=fuzzer,address,undefined $< $(FUZZ_OBJ) $(LIBS_DEP) -o $@

# Seed checkpoints of fuzz/fuzz_checkpoint.c (small valid files covering every section; made
# again whenever the checkpoint format changes): fuzz/seeds_checkpoint/*.adck
fuzz-seeds: deps $(STATIC)
	@mkdir -p $(BUILD)/fuzz-seeds
	$(CC) $(CPPFLAGS_ALL) $(CFLAGS_ALL) fuzz/seeds_checkpoint/make_seeds.c $(STATIC) $(LDFLAGS_ALL) \
	    $(LIBS_DEP) -o $(BUILD)/fuzz-seeds/make_seeds
	$(BUILD)/fuzz-seeds/make_seeds fuzz/seeds_checkpoint

# The whole Check binary under valgrind memcheck (apt-get install valgrind): no fork, so
# valgrind sees the cases; definite and indirect leaks are errors; tests/valgrind.supp holds
# the suppressions (libgomp's thread pool). Some 30-100x slower than natively: the full suite
# takes hours on 2 cores (calib's compression and repose cases, validate's rig and scenario's
# probe dominate), so it is not part of .ci/run; select with CK_RUN_SUITE=<suite> and
# CK_RUN_CASE=<case>, as for make check. Measured 2026-12-13 (one suite at a time on a loaded
# host), 0 errors and 0 bytes definitely or indirectly lost each: common 3 s, contact 2 s,
# materials 2 s, shapes 4 s, record 2 s, study 4 s, recording 11 s, probe 73 s, checkpoint
# 104 s, bond 106 s, physics 484 s, diagnose 31 min, validate's "surface" case 58 s; journal:
# one uninitialised read (a refusal message quoted past its line; fixed, with a test); bed
# 1660 s and diagnose (with the emulator noise term) 1544 s (evening, beside other jobs);
# scenario 6286 s (niced); 2026-12-14 (niced, beside other jobs): calib's ucs case 4328 s,
# its repose case 1692 s, validate's rig case 6082 s, diagnose's recovery case (with the
# emulator-beyond-its-bank test) 1265 s; journal: 0 errors, 0 leaks, but its kill-and-resume
# test ran out of its 200 s wait for the child's labs under valgrind (wait raised to an hour);
# 2026-12-23 (niced, beside a proof run): journal 8 of 8 checks, 0 errors, 0 bytes definitely
# or indirectly lost, 35 min: each suite has passed under valgrind once, on its day's code.
VALGRIND ?= valgrind
VALGRIND_FLAGS ?= --tool=memcheck --leak-check=full --errors-for-leak-kinds=definite,indirect \
    --error-exitcode=1 --num-callers=30 --suppressions=tests/valgrind.supp
check-valgrind: deps $(TEST_BIN)
	@command -v $(VALGRIND) >/dev/null || { echo "check-valgrind: $(VALGRIND) not found (apt-get install valgrind)" >&2; exit 1; }
	CK_FORK=no OMP_NUM_THREADS=2 OMP_WAIT_POLICY=PASSIVE $(VALGRIND) $(VALGRIND_FLAGS) $(TEST_BIN)

clean:
	rm -rf build $(DEMO_OUT)
