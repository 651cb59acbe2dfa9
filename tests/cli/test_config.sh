#!/usr/bin/env bash
# `otdf train --config`: every config error (unknown key, bad value, wrong type, missing
# file) exits non-zero naming the key and leaves no run directory behind; official OTDF
# config files load with warnings; flags override the file; the shipped configs load.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
skip_without_command train
tiny="$src_dir/tests/cli/tiny_runs.py"
$py "$tiny" dataset "$work/src.hdf5" halfcheetah 400 1
$py "$tiny" dataset "$work/tar.hdf5" halfcheetah 200 2
$py "$tiny" config "$work/tiny.yaml"
data=(--source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --threads 1 --quiet)

bad_config() {  # bad_config NAME KEY YAML-LINE
  local name=$1 key=$2
  { cat "$work/tiny.yaml"; printf '%s\n' "$3"; } > "$work/bad.yaml"
  expect_exit 2 "$name" "$bin" train "${data[@]}" --config "$work/bad.yaml" --out "$work/run"
  check "... names '$key'" grep -q "'$key'" "$work/err.txt"
  check "... leaves no run directory" bash -c "! ls -d '$work'/run* > /dev/null 2>&1"
}
bad_config "unknown key" "learning_rate" "learning_rate: 0.1"
bad_config "out-of-range proportion" "proportion" "proportion: 1.5"
bad_config "negative reg_weight" "reg_weight" "reg_weight: -0.1"
bad_config "gamma of 1" "gamma" "gamma: 1.0"
bad_config "non-integer batch_size" "batch_size" "batch_size: 12.5"
bad_config "a list where a number belongs" "hidden_sizes" "hidden_sizes: [256, 256]"
bad_config "a word where a number belongs" "tau" "tau: fast"
bad_config "unknown algo" "algo" "algo: cql-star"
bad_config "bad boolean" "weight" "weight: sometimes"

expect_exit 2 "out-of-range flag" "$bin" train "${data[@]}" --config "$work/tiny.yaml" --proportion 0 --out "$work/run"
check "... names the key" grep -q "'proportion'" "$work/err.txt"
expect_exit 2 "missing config file" "$bin" train "${data[@]}" --config "$work/nope.yaml" --out "$work/run"
check "... names the file" grep -q "nope.yaml" "$work/err.txt"
expect_exit 2 "missing source file" "$bin" train --source "$work/nope.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --out "$work/run"
check "... names 'source'" grep -q "'source'" "$work/err.txt"
expect_exit 2 "missing target" "$bin" train --source "$work/src.hdf5" --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --out "$work/run"
check "... names 'target'" grep -q "'target'" "$work/err.txt"
expect_exit 2 "missing --env" "$bin" train --source "$work/src.hdf5" --target "$work/tar.hdf5" --shift kinematic --config "$work/tiny.yaml" --out "$work/run"
check "... names 'robot'" grep -q "'robot'" "$work/err.txt"
printf 'a: [1, 2\n' > "$work/broken.yaml"
expect_exit 2 "not YAML" "$bin" train "${data[@]}" --config "$work/broken.yaml" --out "$work/run"
check "no run directory after any error" bash -c "! ls -d '$work'/run* > /dev/null 2>&1"

# the official files' unused keys only warn; flags override the file
{ cat "$work/tiny.yaml"; printf 'alpha: 0.2\nupdate_interval: 2\nstart_steps: 5000\ndevice: cuda\nproportion: 0.25\n'; } > "$work/official.yaml"
expect_exit 0 "official unused keys are accepted" "$bin" train "${data[@]}" --config "$work/official.yaml" --proportion 0.5 --steps 20 --out "$work/ok"
check "... with a warning naming them" bash -c "grep -q \"'alpha'\" '$work/err.txt' && grep -q \"'start_steps'\" '$work/err.txt'"
check "flags override the file (proportion 0.5, steps 20; the LR horizon max_step stays 1e6)" bash -c "grep -q '^proportion: 0.5$' '$work/ok/config.yaml' && grep -q '^steps: 20$' '$work/ok/config.yaml' && grep -q '^max_step: 1000000$' '$work/ok/config.yaml'"
check "the resolved config loads back as a config" bash -c "\"$bin\" train --config \"$work/ok/config.yaml\" --out \"$work/ok2\" --quiet > /dev/null"
for f in "$src_dir"/examples/configs/*.yaml; do
  name=$(basename "$f" .yaml); robot=${name%%_*}
  $py "$tiny" dataset "$work/$robot.hdf5" "$robot" 50 1 2> /dev/null
  # a missing --target is refused after the config is read and validated, so this checks the
  # file without training
  "$bin" train --config "$f" --source "$work/$robot.hdf5" --target "$work/missing.hdf5" --out "$work/c-$name" > /dev/null 2> "$work/err.txt"
  check "shipped $name.yaml loads (only the missing target refused)" bash -c "grep -q \"config key 'target'\" '$work/err.txt' && ! grep -qi warning '$work/err.txt'"
done
exit $fail
