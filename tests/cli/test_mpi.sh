#!/usr/bin/env bash
# `mpirun -np N otdf score` contract (docs/guide.md, "Scoring with MPI"): the score file of
# N = 1, 2, 3 ranks equals the single-process one bit for bit (every dataset and attribute, and
# the file's bytes);
# a failure on any rank (bad input everywhere, one rank that cannot read its input, one rank
# with an invalid value, one rank that reads other data) leaves no file and a non-zero exit; the library side
# (tests/mpi/mpi_scores.cpp) returns the single-process result on every rank.
# Skips when mpirun is missing or otdf was built without MPI (libopenmpi-dev).
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
probe=${OTDF_BINARY_DIR:?}/tests/mpi_scores
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

command -v mpirun > /dev/null || skip_script "mpirun not found (Debian: openmpi-bin)"
[ -x "$probe" ] || skip_script "built without MPI (no $probe; Debian: libopenmpi-dev)"
# --oversubscribe: more ranks than the machine's cores; --bind-to none: ranks share them.
mpi=(mpirun --oversubscribe --bind-to none)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)

$py "$src_dir/tests/cli/make_toy_data.py" "$work/src.hdf5" 2300 1
$py "$src_dir/tests/cli/make_toy_data.py" "$work/tar.hdf5" 400 2
$py "$src_dir/tests/cli/make_toy_data.py" "$work/src_other.hdf5" 2300 5
$py "$src_dir/tests/cli/make_toy_data.py" "$work/nan.hdf5" 50 3 nan
$py "$src_dir/tests/cli/make_toy_data.py" "$work/nokey.hdf5" 50 3 nokey
io=(--source "$work/src.hdf5" --target "$work/tar.hdf5" --quiet --next-obs stored)  # random rows, not episodes
args=("${io[@]}" --chunk 500)  # 5 chunks, the last of 300

# Every dataset (values as bytes, dtype, shape) and every attribute of the two files equal.
same_file() {
  $py - "$1" "$2" <<'PY'
import sys, h5py
a, b = (h5py.File(p, "r") for p in sys.argv[1:3])
def items(f):
    out = {}
    f.visititems(lambda k, v: out.__setitem__(k, (v.dtype.str, v.shape, v[()].tobytes()) if isinstance(v, h5py.Dataset) else None))
    return out
assert items(a) == items(b), "datasets differ"
assert dict(a.attrs) == dict(b.attrs), {k for k in a.attrs if a.attrs.get(k) != b.attrs.get(k)}
assert len(a["cost"]) == 2300 and list(a["chunks/rows"][()]) == [500, 500, 500, 500, 300]
PY
}

# 1. the library: every rank returns the single-process result, failures are agreed
for n in 2 3; do
  expect_exit 0 "library scoring on $n ranks" "${mpi[@]}" -np $n "$probe"
  grep -E "^(ok|FAIL)" "$work/out.txt"
done

# 2. otdf score on 1, 2, 3 ranks == the single process (1 thread; ranks with 1 or 2 threads)
expect_exit 0 "single-process score" "$bin" score "${args[@]}" --out "$work/single.hdf5" --threads 1
for n in 1 2 3; do
  threads=$(( n == 2 ? 2 : 1 ))
  expect_exit 0 "mpirun -np $n otdf score (--threads $threads)" "${mpi[@]}" -np $n "$bin" score "${args[@]}" --out "$work/mpi$n.hdf5" --threads $threads
  check "$n rank(s): the score file equals the single-process one bit for bit" same_file "$work/single.hdf5" "$work/mpi$n.hdf5"
  # HDF5 keeps no object times (data/h5file.hpp): the same content is the same bytes
  check "$n rank(s): the score file is byte-identical to the single-process one" cmp "$work/single.hdf5" "$work/mpi$n.hdf5"
done
expect_exit 0 "global mode (--chunk 0) on 2 ranks" "${mpi[@]}" -np 2 "$bin" score "${io[@]}" --chunk 0 --out "$work/g2.hdf5"
expect_exit 0 "global mode, one process" "$bin" score "${io[@]}" --chunk 0 --out "$work/g1.hdf5"
check "global mode: the same scores" $py -c "import h5py; a, b = (h5py.File(p)['cost'][()] for p in ('$work/g1.hdf5', '$work/g2.hdf5')); assert a.tobytes() == b.tobytes()"

# 3. failures: no file, non-zero exit, the cause named
expect_exit 1 "bad input on every rank" "${mpi[@]}" -np 2 "$bin" score --source "$work/nan.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5"
check_err "bad input: key and row named" "'observations'.*row 3"
# MPMD: rank 1 gets an unreadable source (no 'actions'), rank 0 a good one.
expect_exit 1 "one rank fails to read its input" "${mpi[@]}" -np 1 "$bin" score "${args[@]}" --out "$work/bad.hdf5" \
  : -np 1 "$bin" score --source "$work/nokey.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5" --quiet
check_err "rank 0 names the failing rank and its cause" "rank 1 of 2 failed: .*missing dataset 'actions'"
expect_exit 2 "one rank with an invalid value (exit 2 = bad usage on every rank)" "${mpi[@]}" -np 1 "$bin" score "${args[@]}" --out "$work/bad.hdf5" \
  : -np 1 "$bin" score "${args[@]}" --out "$work/bad.hdf5" --epsilon -1
check_err "the invalid value is named" "rank 1 of 2 failed: --epsilon must be finite"
# MPMD: rank 1 reads another source of the same shape (a node-local copy that differs).
expect_exit 1 "one rank reads other data" "${mpi[@]}" -np 1 "$bin" score "${args[@]}" --out "$work/bad.hdf5" \
  : -np 1 "$bin" score --source "$work/src_other.hdf5" --target "$work/tar.hdf5" --chunk 500 --quiet --next-obs stored --out "$work/bad.hdf5"
check_err "... found before any chunk, naming the rank" "rank 1 of 2 was given other source and target data"
expect_exit 2 "unknown flag under mpirun" "${mpi[@]}" -np 2 "$bin" score "${args[@]}" --out "$work/bad.hdf5" --bogus
check "no partial output file" test ! -e "$work/bad.hdf5"
check "no temp files left" bash -c "! ls -a '$work' | grep -q tmp"
exit $fail
