#!/bin/sh
# Installs, with apt-get, the Debian 12 packages cardiosph needs to build and test.
# Does nothing when they are all present. Run as root (or it says what to run).
set -eu

# clang and its OpenMP runtime: `make test` builds the sanitized pass with clang.
# PETSc (with OpenMPI under it): the Newton-Krylov static solver, mech/static_newton.
packages="gcc clang libomp-dev make cmake pkg-config libyaml-dev libhdf5-dev check libsubunit-dev libnifti2-dev zlib1g-dev libnlopt-dev petsc-dev libopenmpi-dev"
# --verify: what the verification study and the Python tests need, the finite-element
# references of tools/fem included (legacy FEniCS, gmsh, meshio).
[ "${1:-}" = "--verify" ] && packages="$packages python3 python3-numpy python3-matplotlib python3-h5py python3-scipy python3-dolfin python3-gmsh python3-meshio"

missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
  echo "cardiosph needs:$missing" >&2
  echo "run: sudo apt-get update && sudo apt-get install -y$missing" >&2
  exit 1
fi
echo "installing:$missing" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
# shellcheck disable=SC2086
apt-get install -y -qq --no-install-recommends $missing
