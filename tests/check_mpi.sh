#!/bin/sh
# The MPI build's bit-identity check (make check-mpi): the test-scale sweep (the first
# CHECK_MPI_DIRECTIONS directions of Table 4, default 3; no report) run serially by the plain
# build and over 2 ranks by the MPI build must write byte-identical region files; run again
# over 2 ranks on its journal, it must run no trial and write the same files again.
#   sh tests/check_mpi.sh [MPI_BINARY] [SERIAL_BINARY]
set -eu
MPI_BIN=${1:-build/mpi/examples/stable_region}
SERIAL_BIN=${2:-build/examples/stable_region}
DIRS=${CHECK_MPI_DIRECTIONS:-3}
OUT=${CHECK_MPI_OUT:-build/check_mpi}
# containers run as root; OpenMPI refuses that unless told
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_WAIT_POLICY=PASSIVE
FILES="stable_region.csv table4.md stable_region.vtk region_horizontal.dat region_vertical.dat region_3d.dat"
rm -rf "$OUT"
mkdir -p "$OUT"
args="--scale test --directions $DIRS --no-report"

same() { # $1 $2: the region files and the stdout figures (not the timings and counts) agree
  for f in $FILES; do
    cmp "$1/$f" "$2/$f" || { echo "check-mpi: $2/$f differs from $1/$f" >&2; exit 1; }
  done
  grep -v -e '^wall_time_s' -e '^ranks' -e '^trials_' "$1.txt" > "$OUT/figures_a"
  grep -v -e '^wall_time_s' -e '^ranks' -e '^trials_' "$3" > "$OUT/figures_b"
  cmp "$OUT/figures_a" "$OUT/figures_b" || { echo "check-mpi: stdout figures differ ($3)" >&2; exit 1; }
}

t0=$(date +%s)
"$SERIAL_BIN" $args --threads 2 --out "$OUT/serial" > "$OUT/serial.txt" 2> "$OUT/serial.err"
t1=$(date +%s)
OMP_NUM_THREADS=1 mpirun --oversubscribe -np 2 "$MPI_BIN" $args --threads 1 --out "$OUT/mpi2" \
  > "$OUT/mpi2.txt" 2> "$OUT/mpi2.err"
t2=$(date +%s)
same "$OUT/serial" "$OUT/mpi2" "$OUT/mpi2.txt"
# started again with the journal the first MPI run left: everything from it
OMP_NUM_THREADS=1 mpirun --oversubscribe -np 2 "$MPI_BIN" $args --threads 1 --out "$OUT/mpi2" \
  > "$OUT/mpi2_again.txt" 2> "$OUT/mpi2_again.err"
grep -q '^trials_run: 0$' "$OUT/mpi2_again.txt" || { echo "check-mpi: the resumed run ran trials" >&2; exit 1; }
same "$OUT/serial" "$OUT/mpi2" "$OUT/mpi2_again.txt"
# and the plain build on the ranks' journal: one process resumes what two ranks did
"$SERIAL_BIN" $args --threads 2 --journal "$OUT/mpi2/journal.txt" --out "$OUT/serial_again" \
  > "$OUT/serial_again.txt" 2> "$OUT/serial_again.err"
grep -q '^trials_run: 0$' "$OUT/serial_again.txt" || { echo "check-mpi: the serial resume ran trials" >&2; exit 1; }
same "$OUT/serial" "$OUT/serial_again" "$OUT/serial_again.txt"
echo "check-mpi: OK: $DIRS directions, $(sed -n 's/^trials_run: //p' "$OUT/serial.txt") trials;" \
     "serial $((t1 - t0)) s, 2 ranks $((t2 - t1)) s; region files byte-identical;" \
     "resumed over 2 ranks and serially on the ranks' journal: 0 trials"
