// A child process with its stdout on a pipe: the services a team runner
// starts, and the multi-process tests.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace cobsp {

class ChildProcess {
 public:
  // argv[0] is the program path; stdout is captured, stderr inherited or,
  // with merge_stderr, captured with it.
  explicit ChildProcess(const std::vector<std::string>& argv, bool merge_stderr = false);
  ~ChildProcess();  // SIGTERM, then SIGKILL after 5 s
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  bool started() const { return pid_ > 0; }
  // Reads stdout until a line equal to `line` appears; false on timeout/EOF.
  bool wait_for_line(const std::string& line, std::chrono::milliseconds timeout);
  // Exit code, or nullopt on timeout (the child keeps running).
  std::optional<int> wait_exit(std::chrono::milliseconds timeout);
  void terminate();
  // SIGKILL (a crash), and its exit collected.
  void kill_now();
  // CPU time it has used (user + system, s, from /proc); nullopt once it
  // has exited or when unreadable.
  std::optional<double> cpu_seconds() const;
  // Everything read from stdout so far.
  const std::string& output() const { return output_; }

 private:
  bool read_some(std::chrono::milliseconds timeout);
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string output_;
  std::size_t scanned_ = 0;
  std::optional<int> exit_code_;
};

}  // namespace cobsp
