#pragma once
// Umbrella header for the core library (Eigen + xtensor only). Components that link system
// libraries have their own headers: otdf/data/hdf5.hpp (otdf::hdf5), otdf/env/*.hpp (otdf::mujoco).
#include "otdf/version.hpp"
#include "otdf/core/error.hpp"
#include "otdf/core/random.hpp"
#include "otdf/core/parallel.hpp"
#include "otdf/core/hash.hpp"
