#pragma once
// Shared by the translation units of the Python module otdf._core (module.cpp binds them):
// numpy <-> Eigen conversions and the error translation.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <limits>
#include <string>

#include "otdf/core/eigen.hpp"

namespace otdf::py {

namespace pyb = pybind11;

// A C-contiguous float64 (or float32) array: numpy passes such an array through unchanged
// (no copy); any other dtype or layout is converted once, on the way in.
using DoubleArray = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>;
using FloatArray = pyb::array_t<float, pyb::array::c_style | pyb::array::forcecast>;

// A 2-D array as a read-only row-major view of numpy's memory.
inline ConstMatrixMap<double> matrix_view(const DoubleArray& a, const std::string& name) {
  if (a.ndim() != 2) throw pyb::value_error(name + " must be a 2-D array, got " + std::to_string(a.ndim()) + " dimensions");
  return {a.data(), static_cast<Index>(a.shape(0)), static_cast<Index>(a.shape(1))};
}

// An integer argument as T. pybind11's own conversion answers an out-of-range value with a
// TypeError that lists the whole signature; this one names the parameter (ValueError).
template <class T>
T integer_arg(const pyb::handle& v, const std::string& name) {
  const auto index = pyb::reinterpret_steal<pyb::object>(PyNumber_Index(v.ptr()));  // int, numpy integers
  if (!index) {
    PyErr_Clear();
    throw pyb::type_error(name + " must be an integer, got " + std::string(Py_TYPE(v.ptr())->tp_name));
  }
  const pyb::int_ lo(std::numeric_limits<T>::min()), hi(std::numeric_limits<T>::max());
  if (index < lo || index > hi)
    throw pyb::value_error(name + " must be in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                           std::to_string(std::numeric_limits<T>::max()) + "], got " +
                           pyb::repr(index).cast<std::string>());
  return index.cast<T>();
}

// Ctrl-C while the GIL is released: Python only notes the signal, so long native loops call
// this between units of work; it raises KeyboardInterrupt (pybind11::error_already_set).
inline void check_signals() {
  const pyb::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() != 0) throw pyb::error_already_set();
}

// Copies of library results as new numpy arrays.
template <class Derived>
pyb::array_t<typename Derived::Scalar> to_numpy_matrix(const Eigen::MatrixBase<Derived>& m) {
  using S = typename Derived::Scalar;
  pyb::array_t<S> out({static_cast<pyb::ssize_t>(m.rows()), static_cast<pyb::ssize_t>(m.cols())});
  Eigen::Map<RowMatrix<S>>(out.mutable_data(), m.rows(), m.cols()) = m;
  return out;
}
template <class Derived>
pyb::array_t<typename Derived::Scalar> to_numpy_vector(const Eigen::MatrixBase<Derived>& v) {
  using S = typename Derived::Scalar;
  pyb::array_t<S> out(static_cast<pyb::ssize_t>(v.size()));
  Eigen::Map<Vector<S>>(out.mutable_data(), v.size()) = v;
  return out;
}

// Library messages name command-line flags where the CLI layer checks them ("--tau-a must be
// ..."); in Python they name the keyword argument ("tau_a must be ...").
std::string keyword_names(const std::string& message);

void bind_ot(pyb::module_& m);     // score, sinkhorn, emd (py_ot.cpp)
void bind_data(pyb::module_& m);   // load_d4rl, save_d4rl (py_ot.cpp)
void bind_env(pyb::module_& m);    // environments, evaluate (py_env.cpp)
void bind_train(pyb::module_& m);  // train, load_policy (py_train.cpp)

}  // namespace otdf::py

namespace otdf::py {

// A batch policy implemented in C++ (otdf.load_policy's actor): otdf.evaluate calls it without
// taking the GIL. obs: (batch, obs_dim) -> (batch, act_dim) deterministic actions.
class NativePolicy {
 public:
  virtual ~NativePolicy() = default;
  virtual RowMatrix<double> act(const RowMatrix<double>& obs) = 0;
};

}  // namespace otdf::py
