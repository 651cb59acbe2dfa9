#pragma once
// `otdf help [COMMAND]` and mistyped commands: before CLI11 parses, the first argument is
// checked against the subcommand names. `otdf help` prints the overview, `otdf help score`
// the command's help (exit 0); `otdf scroe` names the nearest command (exit 2), where CLI11
// alone would only say the argument was not expected.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace otdf::cli {

// Levenshtein distance (insertions, deletions, substitutions).
inline std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// The subcommand called `name`, or nullptr (CLI11 2.1's get_subcommand throws instead).
inline const CLI::App* find_command(const CLI::App& app, const std::string& name) {
  const auto found = app.get_subcommands([&](const CLI::App* sub) { return sub->get_name() == name; });
  return found.empty() ? nullptr : found.front();
}

// The subcommand closest to `word` (a prefix of it, or within a third of its length in edits).
inline std::optional<std::string> nearest_command(const CLI::App& app, const std::string& word) {
  std::optional<std::string> best;
  std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    const std::string& name = sub->get_name();
    const std::size_t d = name.rfind(word, 0) == 0 ? 0 : edit_distance(word, name);
    if (d < best_d) best_d = d, best = name;
  }
  return best;
}

// Handles `otdf help [COMMAND]` and an unknown first word; returns the exit code then, else
// nothing (CLI11 parses as usual).
inline std::optional<int> help_or_suggest(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return std::nullopt;
  const std::string word = argv[1];
  if (word == "help") {
    const CLI::App* sub = argc > 2 ? find_command(app, argv[2]) : nullptr;
    if (argc > 2 && sub == nullptr) {
      const auto near = nearest_command(app, argv[2]);
      std::fprintf(stderr, "otdf help: unknown command '%s'%s\n", argv[2],
                   near ? (std::string("; did you mean '") + *near + "'?").c_str() : "");
      return 2;
    }
    std::printf("%s", (sub ? sub->help("otdf") : app.help()).c_str());
    return 0;
  }
  if (find_command(app, word) != nullptr) return std::nullopt;
  const auto near = nearest_command(app, word);
  std::string msg = "otdf: unknown command '" + word + "'";
  if (near) msg.append("; did you mean '").append(*near).append("'?");
  std::fprintf(stderr, "%s\nRun 'otdf --help' (or 'otdf help COMMAND') for the commands and their flags.\n", msg.c_str());
  return 2;
}

}  // namespace otdf::cli
