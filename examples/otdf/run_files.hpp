#pragma once
// The file names of a run directory (the layout is described in training.hpp); in a header of
// its own so `otdf sweep` can read run directories without the agent types.
namespace otdf::cli::run_files {
inline const char* config = "config.yaml";
inline const char* progress = "progress.csv";
inline const char* summary = "summary.json";
inline const char* scores = "scores.hdf5";
inline const char* checkpoints = "checkpoints";
inline const char* lock = ".lock";
}  // namespace otdf::cli::run_files
