// Fuzz harness: the checkpoint reader (nn::Checkpoint::load). Each input is loaded twice:
// as it is, and with its header repaired (magic, version, body length and CRC-32 recomputed
// over the mutated body), so mutations reach the tensor-record parser behind the checksum.
// A checkpoint that loads is read back through every getter with its own dtype and shape.
#include <cstring>
#include <vector>

#include "fuzz_util.hpp"
#include "otdf/core/hash.hpp"
#include "otdf/nn/checkpoint.hpp"

namespace {

constexpr std::size_t header_bytes = 8 + 4 + 4 + 8 + 8 + 4;

void read_back(const otdf::nn::Checkpoint& c) {
  using otdf::nn::DType;
  for (const auto& name : c.names()) {
    const auto& t = c.tensor(name);
    std::size_t n = 1;
    bool wraps = false;
    bool zero = false;
    for (auto d : t.shape) {
      zero |= d == 0;
      wraps |= __builtin_mul_overflow(n, static_cast<std::size_t>(d), &n);
    }
    wraps |= __builtin_mul_overflow(n, otdf::nn::dtype_size(t.dtype), &n);
    if (zero) wraps = false, n = 0;  // a zero dimension: no element, whatever the others are
    if (wraps || n != t.bytes.size())
      otdf::fuzz::fail("checkpoint", "tensor '" + name + "' loaded with a shape that does not match its bytes");
    // Loaded sizes are bounded by the file, so this allocation is too.
    std::vector<unsigned char> out(t.bytes.size() + 8);
    switch (t.dtype) {
      case DType::F32: c.get(name, reinterpret_cast<float*>(out.data()), t.shape); break;
      case DType::F64: c.get(name, reinterpret_cast<double*>(out.data()), t.shape); break;
      case DType::I64: c.get(name, reinterpret_cast<std::int64_t*>(out.data()), t.shape); break;
      case DType::U64: c.get(name, reinterpret_cast<std::uint64_t*>(out.data()), t.shape); break;
    }
    if (t.dtype == DType::U64 && t.shape == otdf::nn::Shape{6}) {
      otdf::Rng rng(1);
      c.get_rng(name, rng);
    }
  }
  // Getters with a wrong expectation are errors, never a read.
  otdf::fuzz::loads_or_refuses("checkpoint get", [&] { (void)c.get_scalar<double>("step"); });
}

}  // namespace

OTDF_FUZZ_HARNESS(checkpoint) {
  const auto& s = otdf::fuzz::scratch();
  const auto path = s.file("input.ckpt");
  otdf::fuzz::write_bytes(path, data, size);
  bool loaded = otdf::fuzz::loads_or_refuses("checkpoint", [&] { read_back(otdf::nn::Checkpoint::load(path)); });

  std::vector<std::uint8_t> fixed(data, data + size);
  if (fixed.size() < header_bytes) fixed.resize(header_bytes, 0);
  const char magic[8] = {'O', 'T', 'D', 'F', 'C', 'K', 'P', 'T'};
  std::memcpy(fixed.data(), magic, 8);
  const std::uint32_t version = 1;
  std::memcpy(fixed.data() + 8, &version, 4);
  const std::uint64_t body = fixed.size() - header_bytes;
  std::memcpy(fixed.data() + 24, &body, 8);
  const std::uint32_t crc = otdf::crc32(fixed.data() + header_bytes, body);
  std::memcpy(fixed.data() + 32, &crc, 4);
  otdf::fuzz::write_bytes(path, fixed.data(), fixed.size());
  loaded |= otdf::fuzz::loads_or_refuses("checkpoint (repaired header)",
                                         [&] { read_back(otdf::nn::Checkpoint::load(path)); });
  return loaded;
}
