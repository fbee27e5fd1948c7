#!/usr/bin/env bash
# Builds every libFuzzer target (tests_native/fuzz/fuzz_<x>.cpp) with clang,
# AddressSanitizer (LeakSanitizer included) and UBSan into build/fuzz/, then
# runs each for SECONDS (default 5) from its seed corpus, its saved
# regressions and the inputs earlier runs found. Prints per target the
# executions and crashes, then a table; exits non-zero on any crash.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]      e.g. scripts/fuzz.sh 60 traj link_hub
#
# A crashing input is kept in build/fuzz/artifacts/<target>/; copy it to
# tests_native/fuzz/regressions/<target>/ so ctest replays it (test_corpus).
# Reproduce one input: build/fuzz/fuzz_<target> FILE
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-5}
shift || true
out=${FUZZ_BUILD:-$top/build/fuzz}
CXX=${FUZZ_CXX:-clang++}
fuzzdir=$top/tests_native/fuzz

if ! [[ $seconds =~ ^[0-9]+$ ]] || (( seconds < 1 )); then
  # 0 is libFuzzer's "no time limit": the run would never end
  echo "fuzz.sh: SECONDS must be a whole number of 1 or more, got '$seconds'" >&2
  exit 2
fi
if ! command -v "$CXX" >/dev/null; then
  echo "fuzz.sh: $CXX not found (Debian: apt-get install clang)" >&2
  exit 2
fi

targets=()
if (( $# > 0 )); then
  for t in "$@"; do
    [[ -f $fuzzdir/fuzz_$t.cpp ]] || { echo "fuzz.sh: no target '$t' (tests_native/fuzz/fuzz_$t.cpp)" >&2; exit 2; }
    targets+=("$t")
  done
else
  for f in "$fuzzdir"/fuzz_*.cpp; do
    t=$(basename "$f" .cpp)
    targets+=("${t#fuzz_}")
  done
fi

# The firmware libraries each target links (a broken file in another
# library, half-written by someone, then does not stop the fuzzing).
# (common holds the text builder and the version, which every library uses)
declare -A needs=([dxl_status]="dxl common" [dxl_master]="dxl common" [link_command]="link crypto common"
                  [link_hub]="link crypto common" [traj]="traj crypto common" [settings]="settings store traj crypto common")

# --- build: a generated ninja file, so only what changed is compiled again
mkdir -p "$out"
SAN=(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
CFLAGS=(-std=gnu++11 -O1 -g -fno-exceptions -fno-rtti -Wall -Wextra "${SAN[@]}")
includes=()
for d in "$top"/firmware/lib/*/; do includes+=(-I "${d%/}"); done
includes+=(-I "$fuzzdir")
{
  echo "cxx = $CXX"
  echo "cflags = ${CFLAGS[*]} ${includes[*]}"
  echo "rule cc"
  echo "  command = \$cxx \$cflags \$extra -MD -MF \$out.d -c \$in -o \$out"
  echo "  depfile = \$out.d"
  echo "  deps = gcc"
  echo "  description = CC \$in"
  echo "rule ar"
  echo "  command = rm -f \$out && ar crs \$out \$in"
  echo "  description = AR \$out"
  echo "rule link"
  echo "  command = \$cxx ${SAN[*]} -fsanitize=fuzzer \$in -o \$out -lm -Wl,--trace > \$out.trace"
  echo "  description = LINK \$out"
  # one archive per firmware library, so a target links only what it uses
  for d in "$top"/firmware/lib/*/; do
    lib=$(basename "$d")
    objs=()
    for src in "$d"*.cpp; do
      [[ -f $src ]] || continue
      rel=${src#"$top"/}
      obj="obj/${rel//\//_}.o"
      objs+=("$obj")
      echo "build $obj: cc $src"
      echo "  extra = -fsanitize=fuzzer-no-link"
    done
    (( ${#objs[@]} )) && echo "build lib$lib.a: ar ${objs[*]}"
  done
  for t in "${targets[@]}"; do
    libs=()
    for l in ${needs[$t]:-dxl link crypto traj settings store}; do libs+=("lib$l.a"); done
    echo "build obj/fuzz_$t.o: cc $fuzzdir/fuzz_$t.cpp"
    echo "  extra = -fsanitize=fuzzer-no-link"
    echo "build fuzz_$t: link obj/fuzz_$t.o ${libs[*]}"
  done
} > "$out/build.ninja.new"
mv "$out/build.ninja.new" "$out/build.ninja"
set +e
ninja -C "$out" -k 0 "${targets[@]/#/fuzz_}" >"$out/build.log" 2>&1
rc=$?
set -e
grep -E 'error|warning:' "$out/build.log" | head -20 >&2 || true
if (( rc != 0 )); then
  echo "fuzz.sh: build failed (see $out/build.log)" >&2
  exit 2
fi

# --- run
declare -A max_len=([dxl_status]=1024 [dxl_master]=2048 [link_command]=512 [link_hub]=8192 [traj]=16384 [settings]=2048)
rows=()
crashed=0
total_execs=0
for t in "${targets[@]}"; do
  corpus=$out/corpus/$t
  artifacts=$out/artifacts/$t
  mkdir -p "$corpus" "$artifacts"
  inputs=("$corpus")
  extra=()
  [[ $t == traj ]] && extra=("$top/tests_native/corpus/traj")   # the bad-input corpus seeds it too
  for d in "$fuzzdir/seeds/$t" "$fuzzdir/regressions/$t" "${extra[@]}"; do
    [[ -d $d ]] && inputs+=("$d")
  done
  args=(-max_total_time="$seconds" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048
        -max_len="${max_len[$t]:-4096}" -artifact_prefix="$artifacts/")
  [[ -f $fuzzdir/dict/$t.dict ]] && args+=(-dict="$fuzzdir/dict/$t.dict")
  log=$out/$t.log
  before=$(find "$artifacts" -type f | wc -l)
  set +e
  "$out/fuzz_$t" "${args[@]}" "${inputs[@]}" >"$log" 2>&1
  rc=$?
  set -e
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1 || true)
  execs=${execs:-0}
  cov=$( (grep -o 'cov: [0-9]*' "$log" || true) | tail -1 | cut -d' ' -f2)
  units=$(find "$corpus" -type f | wc -l)
  # a crash on an input read at start-up leaves no stats: count the inputs it got through
  if [[ $execs == 0 ]]; then execs=$( (grep -o '^#[0-9]*' "$log" || true) | tail -1 | tr -d '#'); execs=${execs:-0}; fi
  after=$(find "$artifacts" -type f | wc -l)
  crashes=$(( after - before ))
  if (( rc != 0 && crashes == 0 )); then crashes=1; fi
  total_execs=$(( total_execs + execs ))
  status=ok
  if (( crashes > 0 )); then
    status=CRASH
    crashed=1
    echo "fuzz_$t: CRASH (exit $rc), see $log; input in $artifacts/" >&2
    grep -m3 -E 'ERROR: |fuzz property broken|runtime error' "$log" >&2 || true
  fi
  echo "fuzz_$t: $execs executions, $crashes crashes, ${seconds} s, coverage ${cov:-?} edges, corpus $units"
  rows+=("$(printf '%-14s %12s %8s %6s %8s %8s  %s' "$t" "$execs" "$crashes" "$seconds" "${cov:-?}" "$units" "$status")")
done

echo
printf '%-14s %12s %8s %6s %8s %8s  %s\n' target executions crashes secs edges corpus result
for r in "${rows[@]}"; do echo "$r"; done
printf '%-14s %12s\n' total "$total_execs"
exit $crashed
