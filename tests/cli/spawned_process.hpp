// A kestrel process started without a shell, so that a test can signal it by pid and wait
// for it: the CLI tests of interrupted writes and of concurrent runs.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

namespace kestrel {

struct SpawnedProcess {
  pid_t pid = -1;

  // Runs KESTREL_CLI_PATH with `arguments`, stdout and stderr to `log`. SIGINT and SIGTERM get
  // their default action in the child whatever the test runner's (an ignored signal stays
  // ignored across exec).
  SpawnedProcess(const std::vector<std::string>& arguments, const std::filesystem::path& log) {
    std::vector<std::string> words = {KESTREL_CLI_PATH};
    words.insert(words.end(), arguments.begin(), arguments.end());
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    pid = ::fork();
    if (pid == 0) {
      ::signal(SIGINT, SIG_DFL);
      ::signal(SIGTERM, SIG_DFL);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }
  ~SpawnedProcess() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      wait();
    }
  }
  SpawnedProcess(const SpawnedProcess&) = delete;
  SpawnedProcess& operator=(const SpawnedProcess&) = delete;

  // The wait status (WIFEXITED, WTERMSIG, ...); the process is then reaped.
  int wait() {
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    pid = -1;
    return status;
  }
};

// A pid that no process has: a child that has exited and been reaped.
inline pid_t dead_pid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

}  // namespace kestrel
