#!/usr/bin/env bash
# Installs the Debian 12 packages otdf builds, tests and benchmarks with (run as root).
set -euo pipefail
# (sudo resets the environment: DEBIAN_FRONTEND is passed through env)
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo env DEBIAN_FRONTEND=noninteractive"; else SUDO=; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential cmake pkg-config \
  libeigen3-dev xtensor-dev libxtensor-dev xtl-dev doctest-dev libcli11-dev libyaml-cpp-dev nlohmann-json3-dev \
  libhdf5-dev hdf5-tools libmujoco-dev libbenchmark-dev liblemon-dev \
  zlib1g-dev libopenmpi-dev openmpi-bin slurm-wlm munge librsvg2-bin fonts-dejavu-core \
  pybind11-dev python3-pybind11 python3-dev python3-pytest procps \
  python3 python3-numpy python3-h5py python3-pot python3-yaml python3-torch > /dev/null
