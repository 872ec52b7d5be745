#!/usr/bin/env bash
# Runs the FFTW peer of `cargo bench -p fluid-proc --bench transform_bench` in the same
# session: installs FFTW (Debian's libfftw3-dev; only this script installs it), builds the
# C peer and times the same pressure Poisson solve on 1 and 2 threads.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if ! [ -e /usr/include/fftw3.h ]; then
  apt-get update -qq && apt-get install -y -qq libfftw3-dev >/dev/null
fi
out="$(mktemp -d)"
cc -O3 -march=native -o "$out/fftw_poisson" "$here/fftw_poisson.c" -lfftw3_threads -lfftw3 -lm -lpthread
"$out/fftw_poisson" 1
"$out/fftw_poisson" 2
