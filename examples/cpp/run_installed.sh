#!/usr/bin/env bash
# Builds the C++ examples the way a controller project would: against the INSTALLED pcpg package.
#
#   1. configure, build and install the core (-DPCPG_BUILD_PYTHON=OFF) into a temporary prefix,
#   2. configure examples/cpp as a standalone project with find_package(pcpg CONFIG REQUIRED)
#      and only that prefix on CMAKE_PREFIX_PATH (the source and build trees of pcpg are not seen),
#   3. run the examples (01 with the built-in pattern, with a pattern file written by C++, with the
#      pattern 02 learned, and with one saved by Python when pcpg is importable).
#
# Needs cmake, a C++17 compiler, Eigen 3 and nlohmann_json (Debian: libeigen3-dev,
# nlohmann-json3-dev). Environment: PCPG_JOBS (default 2), PCPG_KEEP=1 keeps the temp dir.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
jobs="${PCPG_JOBS:-2}"
work="$(mktemp -d "${TMPDIR:-/tmp}/pcpg-installed.XXXXXX")"
if [[ "${PCPG_KEEP:-0}" != 1 ]]; then
  trap 'rm -rf "$work"' EXIT
fi
prefix="$work/prefix"

echo "== core: configure, build, install to $prefix"
cmake -S "$root" -B "$work/core" -DCMAKE_BUILD_TYPE=Release -DPCPG_BUILD_PYTHON=OFF \
  -DPCPG_BUILD_TESTS=OFF -DPCPG_BUILD_EXAMPLES=OFF -DPCPG_BUILD_BENCHMARKS=OFF >"$work/core-configure.log" \
  || { cat "$work/core-configure.log"; exit 1; }
cmake --build "$work/core" -j "$jobs" >"$work/core-build.log" || { cat "$work/core-build.log"; exit 1; }
cmake --install "$work/core" --prefix "$prefix" >"$work/core-install.log"
for f in include/pcpg/pcpg.hpp lib/libpcpg.a lib/cmake/pcpg/pcpgConfig.cmake \
         lib/cmake/pcpg/pcpgConfigVersion.cmake lib/cmake/pcpg/pcpgTargets.cmake; do
  if [[ ! -f "$prefix/$f" && ! -f "$prefix/${f/lib\//lib64/}" ]]; then
    echo "install is missing $f" >&2
    exit 1
  fi
done
# The core's build tree must not be what the examples find.
rm -rf "$work/core"

echo "== examples: standalone project against the installed package"
cmake -S "$root/examples/cpp" -B "$work/examples" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON
cmake --build "$work/examples" -j "$jobs"

echo "== run 01_playback (built-in pattern)"
"$work/examples/01_playback" - 3
echo "== run 02_learn_from_signal"
"$work/examples/02_learn_from_signal" "$work/learned.json"
echo "== run 01_playback $work/learned.json (learned by 02)"
"$work/examples/01_playback" "$work/learned.json" 1
echo "== run 03_online_learning"
"$work/examples/03_online_learning"

# A pattern file written by the installed library, played by 01_playback.
cat >"$work/write_pattern.cpp" <<'CPP'
#include <pcpg/pattern_io.hpp>
#include <cstdio>
int main(int argc, char** argv) {
  pcpg::Pattern p(2.0 * 3.141592653589793 * 0.9, {{"LShoulderPitch", 1.1, {{1, 0.4, 0.0}, {2, 0.1, 1.0}}},
                                                  {"RShoulderPitch", 1.1, {{1, 0.4, 3.14159}, {2, 0.1, -2.1}}}});
  std::string message;
  if (pcpg::save_pattern(p, argv[1], &message) != pcpg::Result::Ok) { std::fprintf(stderr, "%s\n", message.c_str()); return 1; }
  return 0;
}
CPP
mkdir -p "$work/writer"
cat >"$work/writer/CMakeLists.txt" <<CMAKE
cmake_minimum_required(VERSION 3.18)
project(write_pattern LANGUAGES CXX)
find_package(pcpg CONFIG REQUIRED)
add_executable(write_pattern "$work/write_pattern.cpp")
target_link_libraries(write_pattern PRIVATE pcpg::pcpg)
CMAKE
cmake -S "$work/writer" -B "$work/writer/build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$work/writer/build" -j "$jobs" >/dev/null
"$work/writer/build/write_pattern" "$work/arms.json"
echo "== run 01_playback $work/arms.json"
"$work/examples/01_playback" "$work/arms.json" 2

# A pattern saved by Python (train in Python, execute in C++), when the pcpg package is importable.
python="${PCPG_PYTHON:-python3}"
ran=5
if "$python" -c "import pcpg" 2>/dev/null; then
  "$python" - "$work/from_python.json" <<'PY'
import math, sys
import pcpg
pcpg.Pattern.from_components(
    2 * math.pi * 1.1,
    {"RShoulderPitch": (0.8, [(1, 0.3, 0.0), (3, 0.05, 0.4)]), "RElbowRoll": (1.0, [(1, 0.2, 1.5)])},
    provenance={"source": "examples/cpp/run_installed.sh"},
).save(sys.argv[1])
PY
  echo "== run 01_playback $work/from_python.json (saved by Python)"
  "$work/examples/01_playback" "$work/from_python.json" 1
  ran=6
else
  echo "(pcpg not importable by $python: the Python-saved pattern is skipped)"
fi

echo "installed-package examples: $ran passed, 0 failed"
