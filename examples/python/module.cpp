// otdf._core: the compiled part of the Python module `otdf` (the package's __init__.py adds
// the POT- and Gymnasium-shaped wrappers). Library errors become Python exceptions:
// InvalidArgument and DataError -> ValueError, IoError -> OSError, any other otdf::Error ->
// RuntimeError, each with the library's message.
#include <regex>

#include "otdf/core/error.hpp"
#include "otdf/env/mujoco_messages.hpp"
#include "otdf/version.hpp"
#include "py_common.hpp"

namespace otdf::py {

std::string keyword_names(const std::string& message) {
  static const std::regex flag("--([a-z][a-z0-9]*(-[a-z0-9]+)*)");
  std::string out;
  auto last = message.cbegin();
  for (std::sregex_iterator it(message.begin(), message.end(), flag), end; it != end; ++it) {
    out.append(last, (*it)[0].first);
    std::string name = (*it)[1].str();
    for (char& ch : name)
      if (ch == '-') ch = '_';
    out += name;
    last = (*it)[0].second;
  }
  out.append(last, message.cend());
  return out;
}

}  // namespace otdf::py

PYBIND11_MODULE(_core, m) {
  namespace py = otdf::py;
  m.doc() = "otdf: optimal-transport data filtering for cross-domain offline RL (compiled core)";
  m.attr("__version__") = std::string(otdf::version_string);
  // As in the otdf program: MuJoCo warnings to stderr (not stdout and MUJOCO_LOG.TXT), errors exit.
  otdf::env::route_mujoco_messages_to_stderr();
  pybind11::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const otdf::InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, py::keyword_names(e.what()).c_str());
    } catch (const otdf::DataError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const otdf::IoError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const otdf::Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
  py::bind_ot(m);
  py::bind_data(m);
  py::bind_env(m);
  py::bind_train(m);
}
