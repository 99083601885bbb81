#!/usr/bin/env bash
# Build KF-GINS (i2Nav-WHU, GPL-3.0) as an external tool, out of tree, into a
# git-ignored folder of this clone. Nothing of KF-GINS is copied into the
# repository or linked into ins_gps_sim: the bench runs the binary as a
# separate process on text files.
#
#   benches/peer/build_kfgins.sh            -> prints the path of the binary
#
# KF_GINS_SRC   KF-GINS source tree (default: ../shared/third_party/KF-GINS
#               beside the clone); it is only read (it may be read-only).
# PEER_DIR      work folder (default: .peer in the clone; git-ignored).
# Needs cmake and a C++14 compiler (Debian: apt-get install cmake g++ make;
# installed here when missing and running as root). The bundled ThirdParty
# libraries (Eigen 3.3.9, yaml-cpp 0.7.0, abseil 20220623.1) build offline;
# their tests are switched off.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
src=${KF_GINS_SRC:-$repo/../shared/third_party/KF-GINS}
peer=${PEER_DIR:-$repo/.peer}
build="$peer/kf-gins/build"
bin="$peer/kf-gins/bin/KF-GINS"
log="$peer/kf-gins/build.log"

if [[ ! -f "$src/CMakeLists.txt" || ! -f "$src/src/kf_gins.cpp" ]]; then
    echo "build_kfgins: KF-GINS source not found at $src (set KF_GINS_SRC)" >&2
    exit 2
fi
src=$(cd "$src" && pwd)
need=()
command -v cmake >/dev/null || need+=(cmake)
command -v c++ >/dev/null || need+=(g++)
command -v make >/dev/null || need+=(make)
if [[ ${#need[@]} -gt 0 ]]; then
    if [[ $(id -u) -ne 0 ]]; then
        echo "build_kfgins: missing ${need[*]} (apt-get install ${need[*]})" >&2
        exit 2
    fi
    echo "build_kfgins: installing ${need[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >&2
    apt-get install -y -qq --no-install-recommends "${need[@]}" >&2
fi

# Rebuild when the source's COMMIT (or the binary) changes; else reuse.
stamp="$peer/kf-gins/source.stamp"
want="$src $(cat "$src/COMMIT" 2>/dev/null || echo unknown)"
if [[ -x "$bin" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
    echo "$bin"
    exit 0
fi
mkdir -p "$build" "$(dirname "$bin")"
echo "build_kfgins: building KF-GINS from $src (log: $log)" >&2
# KF-GINS's CMakeLists writes bin/ and lib/ into its source tree through the
# old EXECUTABLE_OUTPUT_PATH/LIBRARY_OUTPUT_PATH variables; the target
# properties initialised from CMAKE_*_OUTPUT_DIRECTORY take precedence, so
# everything lands under $peer instead.
{
    cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_RUNTIME_OUTPUT_DIRECTORY="$(dirname "$bin")" \
        -DCMAKE_ARCHIVE_OUTPUT_DIRECTORY="$peer/kf-gins/lib" \
        -DCMAKE_LIBRARY_OUTPUT_DIRECTORY="$peer/kf-gins/lib" \
        -DBUILD_TESTING=OFF -DYAML_CPP_BUILD_TESTS=OFF -DYAML_CPP_BUILD_TOOLS=OFF \
        -DYAML_CPP_BUILD_CONTRIB=OFF -DABSL_PROPAGATE_CXX_STD=ON
    nice cmake --build "$build" --target KF-GINS -j "${KF_GINS_JOBS:-2}"
} >"$log" 2>&1 || { tail -30 "$log" >&2; echo "build_kfgins: build failed (log: $log)" >&2; exit 1; }
if [[ ! -x "$bin" ]]; then
    echo "build_kfgins: build finished but $bin is missing (log: $log)" >&2
    exit 1
fi
echo "$want" >"$stamp"
echo "$bin"
