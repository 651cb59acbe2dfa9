#pragma once
// Umbrella header of the neural-network layer.
#include "otdf/nn/activations.hpp"
#include "otdf/nn/checkpoint.hpp"
#include "otdf/nn/linear.hpp"
#include "otdf/nn/mlp.hpp"
#include "otdf/nn/optim.hpp"
#include "otdf/nn/parameter.hpp"
#include "otdf/nn/policies.hpp"
#include "otdf/core/eigen.hpp"
