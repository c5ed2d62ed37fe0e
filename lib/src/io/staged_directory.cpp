#include "kestrel/io/staged_directory.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>  // renameat2 (glibc >= 2.28)
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <set>
#include <stdexcept>
#include <string>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel::io {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kStagingTag = ".kestrel-new-";

std::string errno_text() { return std::strerror(errno); }

[[noreturn]] void refuse(const fs::path& shown, const std::string& what) {
  throw std::runtime_error(shown.string() + ": " + what);
}

// Every path under `dir` relative to it, directories with a trailing '/', the manifest left out.
std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> out;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
       ++it) {
    std::string relative = it->path().lexically_relative(dir).generic_string();
    if (relative == StagedDirectory::kManifestName) continue;
    if (it->is_directory() && !it->is_symlink()) relative += '/';
    out.insert(relative);
  }
  return out;
}

std::set<std::string> read_manifest(const fs::path& file) {
  std::set<std::string> out;
  const std::string text = read_file(file);
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    const std::string line = text.substr(start, end - start);
    if (!line.empty() && line.front() != '#') out.insert(line);
    start = end + 1;
  }
  return out;
}

bool process_exists(long pid) { return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH; }

// Staging directories of `name` in `parent` whose writer died; only their own naming pattern.
void remove_dead_runs(const fs::path& parent, const std::string& name) {
  const std::string prefix = "." + name + std::string(kStagingTag);
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string entry = it->path().filename().string();
    if (entry.rfind(prefix, 0) != 0) continue;
    const std::string digits = entry.substr(prefix.size());
    if (digits.empty() || digits.size() > 10 ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    const long pid = std::stol(digits);
    if (pid == ::getpid() || !process_exists(pid)) {
      std::error_code ignored;
      fs::remove_all(it->path(), ignored);
    }
  }
}

}  // namespace

StagedDirectory::StagedDirectory(const fs::path& target, OwnOutput own_output)
    : shown_(target), own_output_(std::move(own_output)) {
  fs::path absolute = fs::absolute(target).lexically_normal();
  if (!absolute.has_filename()) absolute = absolute.parent_path();  // "out/design/"
  // A link to a directory: the directory it names is replaced, the link stays.
  std::error_code ec;
  if (fs::is_symlink(absolute, ec)) absolute = fs::canonical(absolute);
  if (absolute == absolute.root_path()) refuse(shown_, "cannot replace the root directory");
  const fs::path cwd = fs::current_path();
  const auto [mismatch, rest] =
      std::mismatch(absolute.begin(), absolute.end(), cwd.begin(), cwd.end());
  if (mismatch == absolute.end())
    refuse(shown_, "is the current directory or holds it; run from elsewhere");
  target_ = absolute;
  const fs::path parent = target_.parent_path();
  const std::string name = target_.filename().string();
  fs::create_directories(parent);

  const fs::path lock = parent / ("." + name + ".kestrel-lock");
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (lock_fd_ < 0)
    refuse(shown_, "cannot open the lock file " + lock.string() + " (" + errno_text() + ")");
  try {
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
      if (errno != EWOULDBLOCK)
        refuse(shown_, "cannot lock " + lock.string() + " (" + errno_text() + ")");
      char holder[32] = {};
      const ssize_t n = ::pread(lock_fd_, holder, sizeof holder - 1, 0);
      std::string pid = n > 0 ? std::string(holder, static_cast<std::size_t>(n)) : "";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      refuse(shown_, "another Kestrel run" + (pid.empty() ? "" : " (pid " + pid + ")") +
                         " is writing it (lock " + lock.string() +
                         "); wait for it to finish or choose another output directory");
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, pid.data(), pid.size(), 0) < 0) {
      // The pid only improves the second run's message.
    }
    check_replaceable();
    remove_dead_runs(parent, name);
    staging_ = parent / ("." + name + std::string(kStagingTag) + std::to_string(::getpid()));
    if (::mkdir(staging_.c_str(), 0777) != 0) {  // 0777 less the umask
      const std::string reason = errno_text();
      staging_.clear();
      refuse(shown_, "cannot create the staging directory beside it (" + reason + ")");
    }
  } catch (...) {
    ::close(lock_fd_);
    throw;
  }
}

StagedDirectory::~StagedDirectory() {
  if (!committed_ && !staging_.empty()) {
    std::error_code ignored;
    fs::remove_all(staging_, ignored);
  }
  ::close(lock_fd_);  // releases the lock
}

void StagedDirectory::check_replaceable() const {
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(target_, ec);
  if (!fs::exists(status)) return;
  if (!fs::is_directory(status)) refuse(shown_, "exists and is not a directory");
  if (fs::is_empty(target_)) return;
  const fs::path manifest = target_ / kManifestName;
  if (fs::is_regular_file(manifest)) {
    const std::set<std::string> written = read_manifest(manifest);
    for (const std::string& entry : listing(target_))
      if (written.count(entry) == 0)
        refuse(shown_, "holds " + entry + ", which Kestrel did not write (it is not in " +
                           kManifestName + "); move it away or choose another output directory");
    return;
  }
  if (own_output_ && own_output_(target_)) return;
  refuse(shown_, std::string("exists and is not a Kestrel output directory (no ") + kManifestName +
                     "); Kestrel replaces only directories it wrote: move it away or choose "
                     "another output directory");
}

void StagedDirectory::commit() {
  std::string manifest =
      "# Written by Kestrel: every path of this directory. A later run replaces the directory\n"
      "# only while it holds nothing else.\n";
  for (const std::string& entry : listing(staging_)) manifest.append(entry).append(1, '\n');
  write_file_atomically(staging_ / kManifestName, manifest);

  struct stat old {};
  if (::lstat(target_.c_str(), &old) != 0) {
    if (errno != ENOENT) refuse(shown_, "cannot inspect it (" + errno_text() + ")");
    if (::rename(staging_.c_str(), target_.c_str()) != 0)
      refuse(shown_, "cannot move the new run into place (" + errno_text() + ")");
    committed_ = true;
    return;
  }
  check_replaceable();  // again: files may have been added while the run wrote
  ::chmod(staging_.c_str(), old.st_mode & 07777);
  if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS)
      refuse(shown_, "cannot swap the new run into place (" + errno_text() + ")");
    // No atomic exchange on this file system: two renames, the old one restored on failure.
    const fs::path previous = staging_.string() + ".previous";
    if (::rename(target_.c_str(), previous.c_str()) != 0)
      refuse(shown_, "cannot move the previous run aside (" + errno_text() + ")");
    if (::rename(staging_.c_str(), target_.c_str()) != 0) {
      const std::string reason = errno_text();
      ::rename(previous.c_str(), target_.c_str());
      refuse(shown_, "cannot move the new run into place (" + reason + ")");
    }
    ::rename(previous.c_str(), staging_.c_str());
  }
  committed_ = true;
  // The previous run, now at the staging path, was checked to hold only Kestrel's files.
  std::error_code ignored;
  fs::remove_all(staging_, ignored);
}

}  // namespace kestrel::io
