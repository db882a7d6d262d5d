#pragma once
/// The subcommands of the `noctua` command line; each adds itself to the app.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace noctua::cli {

void AddProcessCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);
void AddEvalCommand(CLI::App& app);
void AddRunCommands(CLI::App& app);
void AddRenderCommand(CLI::App& app);

/// The process's exit code once the subcommand returns: 0 by default; `run` and `suite` set 1
/// when a criterion fails (bad input throws and exits with 2).
void SetExitCode(int code);
int ExitCode();

/// Thrown by ThrowIfInterrupted once SIGINT or SIGTERM has arrived: the command unwinds, its
/// staged outputs are removed (nothing is half-written), and noctua exits with 128 + the signal.
struct Interrupted {
  int signal = 0;
};

/// For the life of a command that writes staged outputs and calls ThrowIfInterrupted in its long
/// loops (construct it before the StagedOutputs): SIGINT and SIGTERM only note the signal, unless
/// they were ignored when it began (nohup), which stays so. On destruction the previous handlers
/// come back, and a signal noted after the last check, once the command has finished normally,
/// is raised again, so that it still ends the process as it would have.
class InterruptScope {
 public:
  InterruptScope();
  ~InterruptScope();
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;

 private:
  using Handler = void (*)(int);
  Handler previous_int_;
  Handler previous_term_;
};

/// Throws Interrupted when a signal has arrived within an InterruptScope; the long loops call it
/// once per chunk or step.
void ThrowIfInterrupted();

/// Writes text to path atomically: a temporary file beside it, then a rename.
void WriteFileAtomic(const std::filesystem::path& path, std::string_view text);

/// Writes several files so that none is replaced unless all could be written: every temporary
/// first, then the renames.
void WriteFilesAtomic(const std::vector<std::pair<std::filesystem::path, std::string>>& files);

/// The outputs of a command that writes several files into one folder, staged so that a run
/// that fails leaves the folder as it was: every file is written into a hidden folder inside it
/// (out/.partial-<pid>), and Commit() moves them all into out once everything is complete.
class StagedOutputs {
 public:
  /// Creates out (if need be) and the staging folder inside it.
  explicit StagedOutputs(std::filesystem::path out);
  /// Without Commit(): removes the staging folder and everything in it; out is as it was (the
  /// folders this run created, out and its missing parents, are removed again).
  ~StagedOutputs();
  StagedOutputs(const StagedOutputs&) = delete;
  StagedOutputs& operator=(const StagedOutputs&) = delete;

  /// Where to write the output called name.
  [[nodiscard]] std::filesystem::path Path(const std::string& name) const { return dir_ / name; }
  /// Moves every staged file into out, the one called `last` (if staged) last, and removes from
  /// out each of `optional` that this run did not stage (an output of an earlier run with other
  /// options, which would no longer match). Throws noctua::Error naming the file on failure.
  void Commit(const std::vector<std::string>& optional, const std::string& last);

 private:
  std::filesystem::path out_;
  std::filesystem::path dir_;
  /// The folders out needed that did not exist, deepest first: a failed run removes them again.
  std::vector<std::filesystem::path> created_;
  bool committed_ = false;
};

/// The default folder of the real recordings: $NOCTUA_REAL_DATA_DIR, else ../shared/data/real.
std::filesystem::path DefaultDataDir();

}  // namespace noctua::cli
