#!/bin/sh
# The MPI build's bit-identity check (make check-mpi). 1. stable_region: the test-scale sweep (the first
# CHECK_MPI_DIRECTIONS directions of Table 4, default 3; no report) run serially by the plain
# build and over 2 ranks by the MPI build must write byte-identical region files; run again
# over 2 ranks on its journal, it must run no trial and write the same files again.
# 2. calibrate: the test-scale compression calibration's seeds, serial and over 2 ranks:
# the same materials file, seed-1 curve and figures.
#   sh tests/check_mpi.sh [MPI_BINARY] [SERIAL_BINARY]
set -eu
MPI_BIN=${1:-build/mpi/examples/stable_region}
SERIAL_BIN=${2:-build/examples/stable_region}
DIRS=${CHECK_MPI_DIRECTIONS:-3}
OUT=${CHECK_MPI_OUT:-build/check_mpi}
# containers run as root; OpenMPI refuses that unless told
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_WAIT_POLICY=PASSIVE
# CHECK_MPI_ONLY: the parts to run (default "stable_region calibrate diagnose")
ONLY=${CHECK_MPI_ONLY:-stable_region calibrate diagnose}
part() { case " $ONLY " in *" $1 "*) return 0 ;; esac; return 1; }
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

if part stable_region; then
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
echo "check-mpi: stable_region OK: $DIRS directions, $(sed -n 's/^trials_run: //p' "$OUT/serial.txt") trials;" \
     "serial $((t1 - t0)) s, 2 ranks $((t2 - t1)) s; region files byte-identical;" \
     "resumed over 2 ranks and serially on the ranks' journal: 0 trials"
fi

# calibrate: the compression test's seeds over 2 ranks (seed s on rank (s - 1) mod 2). The
# sigma_c fit is rank 0's sequential part: the MPI run reads it back from a copy of the
# serial run's journal, so what runs over the ranks is what is spread, the seeds.
if part calibrate; then
CAL_MPI=$(dirname "$MPI_BIN")/calibrate
CAL_SERIAL=$(dirname "$SERIAL_BIN")/calibrate
cal="--test compression --material regolith --scale test --seeds ${CHECK_MPI_SEEDS:-2}"
mkdir -p "$OUT/cal_journal" "$OUT/cal_serial" "$OUT/cal_mpi2"
t0=$(date +%s)
rc_serial=0
"$CAL_SERIAL" $cal --threads 2 --journal-dir "$OUT/cal_journal" --out "$OUT/cal_serial" \
  > "$OUT/cal_serial.txt" 2> "$OUT/cal_serial.err" || rc_serial=$?
t1=$(date +%s)
cp -r "$OUT/cal_journal" "$OUT/cal_journal_mpi2"
rc_mpi=0
OMP_NUM_THREADS=1 mpirun --oversubscribe -np 2 "$CAL_MPI" $cal --threads 1 --journal-dir "$OUT/cal_journal_mpi2" \
  --out "$OUT/cal_mpi2" > "$OUT/cal_mpi2.txt" 2> "$OUT/cal_mpi2.err" || rc_mpi=$?
t2=$(date +%s)
# exit status 3: the seeds' mean UCS missed the target by > 5 % (a figure, the same on both)
[ "$rc_serial" = "$rc_mpi" ] && { [ "$rc_serial" = 0 ] || [ "$rc_serial" = 3 ]; } ||
  { echo "check-mpi: calibrate exit status: serial $rc_serial, 2 ranks $rc_mpi" >&2; exit 1; }
grep -q 'runs from the journal' "$OUT/cal_mpi2.err" ||
  { echo "check-mpi: calibrate over 2 ranks did not read its fit from the journal" >&2; exit 1; }
for f in materials.txt regolith_ucs_seed1.csv; do
  cmp "$OUT/cal_serial/$f" "$OUT/cal_mpi2/$f" || { echo "check-mpi: calibrate: $f differs" >&2; exit 1; }
done
grep -v '^materials_file:' "$OUT/cal_serial.txt" > "$OUT/figures_a" # the --out paths differ
grep -v '^materials_file:' "$OUT/cal_mpi2.txt" > "$OUT/figures_b"
cmp "$OUT/figures_a" "$OUT/figures_b" || { echo "check-mpi: calibrate: stdout figures differ" >&2; exit 1; }
echo "check-mpi: calibrate OK: $(sed -n 's/^seeds: //p' "$OUT/cal_serial.txt") seeds," \
     "ucs_Pa $(sed -n 's/^ucs_Pa: //p' "$OUT/cal_serial.txt"); serial $((t1 - t0)) s (with the fit)," \
     "2 ranks $((t2 - t1)) s; materials file, seed-1 curve and figures byte-identical"
fi

# diagnose --prove: the proof's labs over 2 ranks (rank 0 the bank and the answers, each rank
# its share of the labs, rank 0 the diagnoses). Regolith, whose soft bonds make a test-scale
# DEM run a few seconds; 4 cases, one model seed, two T effects.
if part diagnose; then
DG_MPI=$(dirname "$MPI_BIN")/diagnose
DG_SERIAL=$(dirname "$SERIAL_BIN")/diagnose
prove="--prove --scale test --material regolith --cases ${CHECK_MPI_CASES:-4} --seeds 1 --bootstrap 10 --effects sensor,rope"
t0=$(date +%s)
"$DG_SERIAL" $prove --threads 2 --out "$OUT/prove_serial" > "$OUT/prove_serial.txt" 2> "$OUT/prove_serial.err"
t1=$(date +%s)
OMP_NUM_THREADS=1 mpirun --oversubscribe -np 2 "$DG_MPI" $prove --threads 1 --out "$OUT/prove_mpi2" \
  > "$OUT/prove_mpi2.txt" 2> "$OUT/prove_mpi2.err"
t2=$(date +%s)
grep -v -e '^proof_seconds' -e '^report:' "$OUT/prove_serial.txt" > "$OUT/figures_a"
grep -v -e '^proof_seconds' -e '^report:' "$OUT/prove_mpi2.txt" > "$OUT/figures_b"
cmp "$OUT/figures_a" "$OUT/figures_b" || { echo "check-mpi: diagnose --prove: stdout figures differ" >&2; exit 1; }
grep -v -e '^proof_seconds' -e '^Wall time' "$OUT/prove_serial/proof.md" > "$OUT/figures_a"
grep -v -e '^proof_seconds' -e '^Wall time' "$OUT/prove_mpi2/proof.md" > "$OUT/figures_b"
cmp "$OUT/figures_a" "$OUT/figures_b" || { echo "check-mpi: diagnose --prove: proof.md differs" >&2; exit 1; }
for f in answers.csv $(cd "$OUT/prove_serial" && ls cases/*.csv); do
  cmp "$OUT/prove_serial/$f" "$OUT/prove_mpi2/$f" || { echo "check-mpi: diagnose --prove: $f differs" >&2; exit 1; }
done
# every lab run once, over both ranks (no rank ran another's, none ran twice)
labs=$(grep -c '^diagnose: proof: lab [0-9]* of' "$OUT/prove_mpi2.err" || true)
[ "$labs" = "${CHECK_MPI_CASES:-4}" ] ||
  { echo "check-mpi: diagnose --prove: $labs labs run over 2 ranks; want ${CHECK_MPI_CASES:-4}" >&2; exit 1; }
echo "check-mpi: diagnose --prove OK: $(sed -n 's/^cases: //p' "$OUT/prove_serial.txt") cases; serial $((t1 - t0)) s," \
     "2 ranks $((t2 - t1)) s; proof.md, answers, case files and figures byte-identical"
fi
