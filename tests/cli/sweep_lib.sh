# Shared by tests/cli/test_sweep*.sh (sourced after lib.sh): tiny halfcheetah data and the
# tiny train config in $work, one grid task on them, and the comparison of two runs.
tiny="$src_dir/tests/cli/tiny_runs.py"
$py "$tiny" dataset "$work/src.hdf5" halfcheetah 600 1
$py "$tiny" dataset "$work/tar.hdf5" halfcheetah 300 2
$py "$tiny" config "$work/tiny.yaml"
task='  - {robot: halfcheetah, shift: kinematic, source: src.hdf5, target: tar.hdf5}'
strip() { cut -d, -f1-17 "$1"; }  # progress.csv without the timing columns
same_run() {  # same_run DIR_A DIR_B: identical last checkpoint and progress.csv (timings aside)
  local a=$1 b=$2 ck
  ck=$(cd "$a/checkpoints" && ls | tail -n 1)
  [ -n "$ck" ] && cmp -s "$a/checkpoints/$ck" "$b/checkpoints/$ck" && cmp -s <(strip "$a/progress.csv") <(strip "$b/progress.csv")
}
