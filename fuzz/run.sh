#!/usr/bin/env bash
# Fuzzes every target of fuzz/ for a bounded time (FUZZ_SECONDS each, 20 by default) on a seed
# corpus written for the run into a temporary folder (`examples/seeds.rs`, from the real files
# of SLAM_DATA_DIR, ../shared/data beside the repository by default: that data is not the
# project's to commit; without it the targets start from an empty corpus), and fails when any target crashes, leaks,
# runs out of memory or takes more than 10 s on one input. A crash's input is kept in
# fuzz/artifacts/TARGET/ (git-ignored); `cargo +nightly fuzz run TARGET FILE` replays it.
# Installs cargo-fuzz and the nightly toolchain when they are missing.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${FUZZ_SECONDS:-20}"

cargo fmt --check --manifest-path Cargo.toml
if ! cargo fuzz --version >/dev/null 2>&1; then
  cargo install cargo-fuzz --locked
fi
if ! rustup toolchain list | grep -q '^nightly'; then
  rustup toolchain install nightly --profile minimal
fi

# Release with debug assertions and AddressSanitizer (cargo-fuzz's defaults), all targets once.
cargo +nightly fuzz build

# libFuzzer counts one malloc above its memory limit (2 GiB) as a crash. The mcap crate reserves
# a string's declared length (a u32, up to 4 GiB) before reading it, so a 42-byte recording
# reserves gigabytes it never touches and then errors (a fuzz finding of imu_mcap, in the mcap
# crate, bounded by 4 GiB): for that target only, one allocation may reach 4 GiB; the 2 GiB
# limit on the resident memory stays.
declare -A flags=([imu_mcap]="-malloc_limit_mb=4352")

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
data="${SLAM_DATA_DIR:-../../shared/data}"
mkdir -p "$work/corpus"
if [ -d "$data" ]; then
  cargo run --release --example seeds -- "$data" "$work/corpus"
else
  echo "fuzz: no data at $data: empty seed corpora"
fi
# The targets' scratch folders (their parsers' input files) go there too.
export TMPDIR="$work"
failed=()
for target in $(cargo +nightly fuzz list); do
  mkdir -p "$work/corpus/$target"
  cp -r "$work/corpus/$target" "$work/$target"
  log="$work/$target.log"
  if cargo +nightly fuzz run "$target" "$work/$target" -- \
    -max_total_time="$seconds" -timeout=10 -print_final_stats=1 ${flags[$target]:-} >"$log" 2>&1; then
    status=ok
  else
    status=CRASH
    failed+=("$target")
    tail -n 60 "$log"
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  printf '%-18s %-5s %10s runs %8s exec/s\n' "$target" "$status" "${runs:-?}" "${rate:-?}"
done

if [ "${#failed[@]}" -gt 0 ]; then
  echo "fuzz: crashes in ${failed[*]} (inputs in fuzz/artifacts/)"
  exit 1
fi
echo "fuzz: every target ran ${seconds} s without a crash"
