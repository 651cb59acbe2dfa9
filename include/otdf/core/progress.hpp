#pragma once
// Progress reporting on stderr: a redrawn bar with rate and ETA on a terminal, plain
// periodic lines otherwise (logs, CI). Reporting never affects results.
#include <chrono>
#include <cstdio>
#include <string>
#include <unistd.h>

namespace otdf {

class Progress {
 public:
  Progress(std::string label, long long total, bool enabled = true, double min_interval_s = -1.0)
      : label_(std::move(label)), total_(total), enabled_(enabled),
        tty_(::isatty(STDERR_FILENO) != 0), start_(Clock::now()), last_(start_) {
    interval_ = min_interval_s >= 0 ? min_interval_s : (tty_ ? 0.2 : 10.0);
  }

  void update(long long done, const std::string& extra = {}) {
    if (!enabled_) return;
    const auto now = Clock::now();
    if (done < total_ && seconds(last_, now) < interval_) return;
    if (!tty_ && done >= total_ && last_printed_ >= total_) return;  // one line for "done", not one per call
    last_ = now;
    print(done, extra, now);
  }

  void finish(const std::string& extra = {}) {
    if (!enabled_) return;
    if (tty_ || last_printed_ < total_) print(total_, extra, Clock::now());
    if (tty_) std::fputc('\n', stderr);
  }

  [[nodiscard]] double elapsed_seconds() const { return seconds(start_, Clock::now()); }

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  }

  void print(long long done, const std::string& extra, Clock::time_point now) {
    last_printed_ = done;
    const double el = seconds(start_, now);
    const double rate = el > 0 ? static_cast<double>(done) / el : 0.0;
    const double eta = rate > 0 ? static_cast<double>(total_ - done) / rate : 0.0;
    const double frac = total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
    if (tty_) {
      constexpr int width = 28;
      const int filled = static_cast<int>(frac * width);
      std::string bar(static_cast<std::size_t>(filled), '#');
      bar.resize(width, '.');
      std::fprintf(stderr, "\r%s [%s] %lld/%lld %.1f/s ETA %.0fs %s\033[K", label_.c_str(), bar.c_str(), done,
                   total_, rate, eta, extra.c_str());
    } else {
      std::fprintf(stderr, "%s: %lld/%lld (%.0f%%) %.1f/s ETA %.0fs %s\n", label_.c_str(), done, total_,
                   100.0 * frac, rate, eta, extra.c_str());
    }
    std::fflush(stderr);
  }

  std::string label_;
  long long total_;
  bool enabled_;
  bool tty_;
  double interval_;
  long long last_printed_ = -1;
  Clock::time_point start_, last_;
};

}  // namespace otdf
