// Fuzz harness: the YAML run-config loader (io::parse_config, load_config, load_run_config,
// validate, resolve). Each input is YAML text. Beyond "loads or throws otdf::Error", a config
// that validates must survive its own round trip: parse_config(to_yaml(c)) == c, because a
// resumed run re-reads the config.yaml it wrote and compares it key by key.
#include <string>

#include "fuzz_util.hpp"
#include "otdf/io/config.hpp"

OTDF_FUZZ_HARNESS(config) {
  namespace io = otdf::io;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string warnings;
  const io::WarningSink sink = [&](const std::string& m) { warnings += m + "\n"; };
  bool valid = false;
  io::TrainConfig parsed;
  const bool loaded = otdf::fuzz::loads_or_refuses("parse_config", [&] {
    parsed = io::parse_config(text, "fuzz.yaml", {}, sink);
    io::validate(parsed);
    valid = true;
  });
  if (valid) {
    const io::TrainConfig resolved = io::resolve(parsed);
    const std::string yaml = io::to_yaml(resolved);
    io::TrainConfig back;
    otdf::fuzz::loads_or_refuses("parse_config(to_yaml(c))", [&] { back = io::parse_config(yaml, "round trip", {}, sink); });
    if (!(back == resolved)) {
      const auto keys = io::differing_keys(back, resolved);
      otdf::fuzz::fail("config round trip", "to_yaml / parse_config changes key '" + (keys.empty() ? "?" : keys[0]) +
                                                "':\n" + yaml);
    }
  }
  const auto path = otdf::fuzz::scratch().file("config.yaml");
  otdf::fuzz::write_bytes(path, data, size);
  otdf::fuzz::loads_or_refuses("load_config", [&] { (void)io::load_config(path, {}, sink); });
  otdf::fuzz::loads_or_refuses("load_run_config", [&] { io::validate(io::load_run_config(path, sink)); });
  return loaded;
}
