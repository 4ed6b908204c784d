#!/usr/bin/env bash
# Configures and builds vslcuts in ./build (Release). Used by both README commands.
set -euo pipefail
cd "$(dirname "$0")/.."
# VSLCUTS_MPI=1: also the MPI build (Open MPI), for mpirun/srun runs and the MPI tests.
# (Without it an earlier MPI configuration of ./build is kept: it runs alone just the same.)
mpi=()
if [ "${VSLCUTS_MPI:-0}" = 1 ]; then
  scripts/deps.sh libopenmpi-dev openmpi-bin
  mpi=(-DVSLCUTS_MPI=ON)
else
  scripts/deps.sh
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "${mpi[@]}" >/dev/null
cmake --build build -j"$(nproc)"
