#pragma once
// Atomic output: write to "<path>.tmp.<pid>" in the same directory, then rename over the
// destination. A failure (or exception) removes the temp file, so no partial output exists.
#include <filesystem>
#include <string>
#include <unistd.h>

#include "otdf/core/error.hpp"

namespace otdf {

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target)
      : target_(std::move(target)),
        temp_(target_.string() + ".tmp." + std::to_string(::getpid())) {
    const auto dir = target_.has_parent_path() ? target_.parent_path() : std::filesystem::path(".");
    if (!std::filesystem::is_directory(dir))
      throw IoError("cannot write '" + target_.string() + "': directory '" + dir.string() +
                    "' does not exist");
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile() {
    if (!committed_) {
      std::error_code ec;
      std::filesystem::remove(temp_, ec);
    }
  }

  // Path to write the content to.
  [[nodiscard]] const std::filesystem::path& temp_path() const { return temp_; }
  [[nodiscard]] const std::filesystem::path& target_path() const { return target_; }

  // Publish the finished temp file under the target name.
  void commit() {
    std::error_code ec;
    std::filesystem::rename(temp_, target_, ec);
    if (ec) throw IoError("cannot rename '" + temp_.string() + "' to '" + target_.string() + "': " + ec.message());
    committed_ = true;
  }

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool committed_ = false;
};

}  // namespace otdf
