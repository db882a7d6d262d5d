// The `noctua` command line: process recordings, benchmark and evaluate the stages.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <iostream>

#include "core/check.hpp"
#include "tools/noctua/commands.hpp"

namespace noctua::cli {

namespace {
/// Writes text to a temporary file beside path; returns the temporary's name.
std::filesystem::path WriteTemporary(const std::filesystem::path& path, std::string_view text) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  std::filesystem::path tmp = path;
  tmp += ".partial-" + std::to_string(::getpid());
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.flush();
  if (!out) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw Error(path.string() + ": cannot write: " + std::strerror(errno));
  }
  return tmp;
}
}  // namespace

void WriteFileAtomic(const std::filesystem::path& path, std::string_view text) {
  std::filesystem::rename(WriteTemporary(path, text), path);
}

void WriteFilesAtomic(const std::vector<std::pair<std::filesystem::path, std::string>>& files) {
  std::vector<std::filesystem::path> temporaries;
  try {
    for (const auto& [path, text] : files) temporaries.push_back(WriteTemporary(path, text));
  } catch (...) {
    std::error_code ec;
    for (const auto& tmp : temporaries) std::filesystem::remove(tmp, ec);
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::filesystem::rename(temporaries[i], files[i].first);
  }
}

StagedOutputs::StagedOutputs(std::filesystem::path out) : out_(std::move(out)) {
  std::error_code ec;
  // The folders this run creates, out and any missing parents, deepest first.
  for (std::filesystem::path p = out_; !p.empty() && !std::filesystem::exists(p, ec);
       p = p.parent_path()) {
    created_.push_back(p);
    if (p == p.parent_path()) break;
  }
  std::filesystem::create_directories(out_, ec);
  NOCTUA_THROW_UNLESS(!ec, out_.string() << ": cannot create the output folder: " << ec.message());
  dir_ = out_ / (".partial-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir_, ec);
  std::filesystem::create_directory(dir_, ec);
  NOCTUA_THROW_UNLESS(!ec, dir_.string() << ": cannot create: " << ec.message());
}

StagedOutputs::~StagedOutputs() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
  // remove() takes a folder only when it is empty: nothing else written there is lost.
  if (!committed_) {
    for (const auto& folder : created_) {
      if (!std::filesystem::remove(folder, ec)) break;
    }
  }
}

void StagedOutputs::Commit(const std::vector<std::string>& optional, const std::string& last) {
  NOCTUA_THROW_UNLESS(!committed_, out_.string() << ": outputs committed twice");
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir_)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end(), [&](const std::string& a, const std::string& b) {
    return (a == last) != (b == last) ? b == last : a < b;
  });
  std::error_code ec;
  for (const std::string& name : optional) {
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      std::filesystem::remove(out_ / name, ec);
    }
  }
  for (const std::string& name : names) {
    std::filesystem::rename(dir_ / name, out_ / name, ec);
    NOCTUA_THROW_UNLESS(!ec, (out_ / name).string() << ": cannot move the finished file into "
                                                       "place: "
                                                    << ec.message());
  }
  committed_ = true;
}

namespace {
int exit_code = 0;
volatile std::sig_atomic_t interrupt_signal = 0;
extern "C" void NoteInterrupt(int signal) { interrupt_signal = signal; }
}  // namespace

void SetExitCode(int code) { exit_code = code; }
int ExitCode() { return exit_code; }

namespace {
using SignalHandler = void (*)(int);
/// Installs NoteInterrupt for sig unless sig was ignored; returns the previous handler.
SignalHandler Catch(int sig) {
  const SignalHandler previous = std::signal(sig, NoteInterrupt);
  if (previous == SIG_IGN) std::signal(sig, SIG_IGN);
  return previous;
}
}  // namespace

InterruptScope::InterruptScope() : previous_int_(Catch(SIGINT)), previous_term_(Catch(SIGTERM)) {}

InterruptScope::~InterruptScope() {
  std::signal(SIGINT, previous_int_ == SIG_ERR ? SIG_DFL : previous_int_);
  std::signal(SIGTERM, previous_term_ == SIG_ERR ? SIG_DFL : previous_term_);
  const int pending = static_cast<int>(interrupt_signal);
  if (pending != 0 && std::uncaught_exceptions() == 0) {
    interrupt_signal = 0;
    std::raise(pending);
  }
}

void ThrowIfInterrupted() {
  if (interrupt_signal != 0) throw Interrupted{static_cast<int>(interrupt_signal)};
}

std::filesystem::path DefaultDataDir() {
  if (const char* env = std::getenv("NOCTUA_REAL_DATA_DIR")) return env;
  return "../shared/data/real";
}

}  // namespace noctua::cli

int main(int argc, char** argv) {
  CLI::App app{"noctua: night-time obstacle detection and avoidance with event cameras"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "noctua 0.1.0");
  noctua::cli::AddProcessCommand(app);
  noctua::cli::AddBenchCommand(app);
  noctua::cli::AddEvalCommand(app);
  noctua::cli::AddRunCommands(app);
  noctua::cli::AddRenderCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const noctua::cli::Interrupted& e) {
    std::cerr << "noctua: interrupted (signal " << e.signal << "); no output was written\n";
    return 128 + e.signal;
  } catch (const CLI::ParseError& e) {
    // --help and --version print and exit 0; a bad flag or argument is one line, exit 2.
    if (e.get_exit_code() == 0) return app.exit(e);
    // CLI11 checks required arguments before unknown ones, so a mistyped flag in place of a
    // required argument (`noctua process --bogus`) would be reported as the missing argument;
    // the unknown argument is named instead, as it is when nothing is missing.
    const std::vector<std::string> unknown = app.remaining(true);
    if (dynamic_cast<const CLI::RequiredError*>(&e) != nullptr && !unknown.empty()) {
      std::cerr << "noctua: error: " << CLI::ExtrasError(unknown).what() << " (see --help)\n";
      return 2;
    }
    std::cerr << "noctua: error: " << e.what() << " (see --help)\n";
    return 2;
  } catch (const noctua::Error& e) {
    std::cerr << "noctua: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "noctua: error: " << e.what() << "\n";
    return 2;
  }
  return noctua::cli::ExitCode();
}
