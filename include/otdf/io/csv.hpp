#pragma once
// progress.csv: one row per evaluation, appended and flushed as training goes, so an
// interrupted run keeps every finished row. A resumed run first truncates the log to the
// rows up to its checkpoint step (a kill -9 can also leave half a line; it is dropped), so the
// log of a resumed run is the log of an uninterrupted one. Numbers are printed in their
// shortest round-trip form, so equal values give equal text.
#include <fcntl.h>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "otdf/core/atomic_file.hpp"
#include "otdf/core/error.hpp"

namespace otdf::io {

inline std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
inline std::string format_number(long long v) { return std::to_string(v); }
// printf's %.<digits>f (reports and tables; nan and inf as printf writes them).
inline std::string format_fixed(double v, int digits) {
  char buf[400];  // %.2f of 1e308 is 312 characters
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  // Index of a column; -1 if absent.
  [[nodiscard]] long column_index(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<long>(i);
    return -1;
  }
  // A numeric column ("nan" and empty cells read as NaN). Each cell must be one number as
  // format_number writes it, whole (no "99.5garbage", no hex): else a DataError naming the
  // column and the data row (1 = the first after the header). Throws DataError when absent.
  [[nodiscard]] std::vector<double> numbers(const std::string& name, const std::string& where = "csv") const {
    const long k = column_index(name);
    if (k < 0) throw DataError(where + ": no column '" + name + "'");
    std::vector<double> out;
    out.reserve(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto& r = rows[i];
      const std::string& cell = static_cast<std::size_t>(k) < r.size() ? r[static_cast<std::size_t>(k)] : std::string();
      double v = std::nan("");
      if (!cell.empty() && cell != "nan") {
        const char* end = cell.data() + cell.size();
        const auto res = std::from_chars(cell.data(), end, v);
        if (res.ec != std::errc{} || res.ptr != end)
          throw DataError(where + ": column '" + name + "', row " + std::to_string(i + 1) + ": '" + cell +
                          "' is not a number");
      }
      out.push_back(v);
    }
    return out;
  }
};

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

inline std::string join_csv_line(const std::vector<std::string>& cells) {
  std::string line;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (cells[i].find_first_of(",\n") != std::string::npos)
      throw InvalidArgument("csv cell '" + cells[i] + "' contains a comma or newline");
    line += (i ? "," : "") + cells[i];
  }
  return line;
}

// Reads a CSV file written by CsvLog. A last line without its newline (an interrupted write)
// is dropped; a complete line with another number of cells than the header is damage, refused
// with a DataError naming the line.
inline CsvTable read_csv(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read '" + path.string() + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  CsvTable t;
  std::size_t pos = 0, line_number = 0;
  bool first = true;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) break;  // incomplete last line
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_number;
    if (first) {
      t.header = split_csv_line(line);
      first = false;
      continue;
    }
    auto cells = split_csv_line(line);
    if (cells.size() != t.header.size())
      throw DataError("'" + path.string() + "' line " + std::to_string(line_number) + " has " +
                      std::to_string(cells.size()) + " cells, the header " + std::to_string(t.header.size()));
    t.rows.push_back(std::move(cells));
  }
  if (first) throw DataError("'" + path.string() + "' has no header line");
  return t;
}

// Append-only CSV log whose first column is the step.
class CsvLog {
 public:
  // Starts a new log, or (keep_through_step >= 0 and the file exists) keeps the rows whose
  // step is <= keep_through_step and continues after them. The header must match.
  CsvLog(std::filesystem::path path, std::vector<std::string> header, long long keep_through_step = -1)
      : path_(std::move(path)), header_(std::move(header)) {
    CsvTable kept;
    kept.header = header_;
    if (keep_through_step >= 0 && std::filesystem::exists(path_)) {
      CsvTable old = read_csv(path_);
      if (old.header != header_)
        throw DataError("'" + path_.string() + "' has columns '" + join_csv_line(old.header) + "', expected '" +
                        join_csv_line(header_) + "'");
      for (std::size_t i = 0; i < old.rows.size(); ++i) {
        auto& r = old.rows[i];
        long long step = 0;
        const std::string& cell = r.at(0);
        const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), step);
        if (ec != std::errc() || end != cell.data() + cell.size())
          throw DataError("'" + path_.string() + "' row " + std::to_string(i + 1) + ": step '" + cell +
                          "' is not an integer");
        if (step <= keep_through_step) kept.rows.push_back(std::move(r));
      }
    }
    rewrite(kept);
    fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
    if (fd_ < 0) throw IoError(system_error_message("append to", path_, errno));
  }
  CsvLog(const CsvLog&) = delete;
  CsvLog& operator=(const CsvLog&) = delete;
  ~CsvLog() {
    if (fd_ >= 0) ::close(fd_);
  }

  void append(const std::vector<std::string>& cells) {
    if (cells.size() != header_.size())
      throw InvalidArgument("csv row has " + std::to_string(cells.size()) + " cells, the header has " +
                            std::to_string(header_.size()));
    // A row is on disk whole or not at all: a failed (e.g. disk-full) write is cut back to
    // the previous end, so the log never holds a partial row.
    const std::string line = join_csv_line(cells) + "\n";
    const off_t end = ::lseek(fd_, 0, SEEK_END);
    int err = end < 0 ? errno : otdf::detail::write_fully(fd_, line.data(), line.size());
    if (err == 0 && ::fsync(fd_) != 0) err = errno;
    if (err != 0) {
      if (end >= 0) (void)::ftruncate(fd_, end);
      throw IoError(system_error_message("append to", path_, err));
    }
  }

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  void rewrite(const CsvTable& t) {
    std::string text = join_csv_line(t.header) + "\n";
    for (const auto& r : t.rows) text += join_csv_line(r) + "\n";
    write_file_atomically(path_, text);
  }

  std::filesystem::path path_;
  std::vector<std::string> header_;
  int fd_ = -1;
};

}  // namespace otdf::io
