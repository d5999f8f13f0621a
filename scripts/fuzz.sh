#!/usr/bin/env bash
# Fuzzing and the sanitized unit suite: one Clang build with ASan and UBSan in build-fuzz/ holds
# the libFuzzer targets of tests/fuzz and the unit tests.
#
#   bash scripts/fuzz.sh [SECONDS] [TARGET ...]      run each target for SECONDS (default 30) from
#                                                    its seed corpus (tests/fuzz/corpus/<target>;
#                                                    what a run finds new is kept in
#                                                    build-fuzz/corpus/<target>, never in the source
#                                                    tree); targets: urdf bvh json csv geometry
#                                                    pcd png lua
#   bash scripts/fuzz.sh --smoke                     the test job's check: a fixed number of
#                                                    executions per target from seed 1 (nearly the
#                                                    same inputs on every run), about 20 s each
#   bash scripts/fuzz.sh --suite [ctest args]        the unit suite (ctest) in that build: every
#                                                    test under ASan and UBSan
#
# Prints per target the executions, the corpus size and whether it crashed; a crashing input
# is saved in build-fuzz/crashes/<target>/ (add it to tests/fuzz/corpus/<target> once fixed,
# as a regression input). Exit 1 when any target crashed or a test failed. Needs clang and
# libclang-rt-14-dev.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
mode=run
case "${1:-}" in
  --smoke) mode=smoke; shift ;;
  --suite) mode=suite; shift ;;
esac
dir=${FUZZ_BUILD_DIR:-build-fuzz}
jobs=${JOBS:-$(nproc)}

command -v clang++ > /dev/null || { echo "fuzz: clang++ is missing (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }
if [ ! -f "$dir/CMakeCache.txt" ]; then
  cmake -S . -B "$dir" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTWINGUARD_FUZZ=ON \
        -DTWINGUARD_TESTS=ON -DTWINGUARD_BENCHMARKS=OFF > "$dir.configure.log" 2>&1 || { cat "$dir.configure.log" >&2; exit 2; }
fi
build() {
  cmake --build "$dir" -j "$jobs" "$@" > "$dir.build.log" 2>&1 || {
    grep -E "error" "$dir.build.log" | head -n 40 >&2
    echo "fuzz: build failed (full log: $dir.build.log)" >&2
    exit 2
  }
}

if [ $mode = suite ]; then
  # Everything (twinguard, the tests, the targets), then ctest; each test's own environment
  # (leak checks off where Mesa's driver renders) comes from tests/CMakeLists.txt.
  cmake "$dir" -DTWINGUARD_TESTS=ON > /dev/null
  build
  echo "fuzz: the unit suite under ASan and UBSan (Clang, $dir)"
  cd "$dir" && exec ctest --output-on-failure -j "$jobs" "$@"
fi

secs=${1:-30}
[ $# -gt 0 ] && shift
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(urdf bvh json csv geometry pcd png lua)
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
build --target "${build_targets[@]}"

failed=0
for t in "${targets[@]}"; do
  mkdir -p "$dir/corpus/$t" "$dir/crashes/$t"
  log="$dir/fuzz_$t.log"
  if [ $mode = smoke ]; then
    # Executions per target for about 20 s on a 2-core machine; seed 1 and a corpus of the seeds
    # only, so runs explore nearly the same inputs (libFuzzer's choices also follow what a run
    # finds first).
    case $t in
      urdf) n=80000 ;; bvh | json) n=300000 ;; csv) n=150000 ;; geometry) n=6000 ;;
      pcd | png) n=60000 ;; lua) n=2500 ;; *) n=10000 ;;
    esac
    rm -rf "$dir/corpus/$t"
    mkdir -p "$dir/corpus/$t"
    budget=(-runs="$n" -seed=1)
    what="$n runs from seed 1"
  else
    budget=(-max_total_time="$secs")
    what="$secs s"
  fi
  # The Lua target renders through Mesa's llvmpipe, whose JIT allocations LeakSanitizer would
  # report: leak checks are off for it (the unit suite checks the bindings' own leaks).
  leaks=1
  [ "$t" = lua ] && leaks=0
  set +e
  ASAN_OPTIONS="detect_leaks=$leaks${ASAN_OPTIONS:+:$ASAN_OPTIONS}" "$dir/tests/fuzz/fuzz_$t" "$dir/corpus/$t" "tests/fuzz/corpus/$t" "${budget[@]}" -timeout=10 \
    -rss_limit_mb=2048 -max_len=65536 -artifact_prefix="$dir/crashes/$t/" -print_final_stats=1 > "$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  corpus=$(ls "$dir/corpus/$t" | wc -l)
  if [ $rc -eq 0 ]; then
    echo "fuzz $t: $execs executions ($what), corpus $corpus new inputs, no crash"
  else
    failed=1
    echo "fuzz $t: CRASH after $execs executions (input in $dir/crashes/$t/; log $log):"
    grep -E "ERROR|SUMMARY|FINDING|runtime error|deadly signal" "$log" | head -n 5
  fi
done
exit $failed
