#include "kestrel/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstring>
#include <ctime>
#include <fstream>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

namespace kestrel::io {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kTemporaryTag = ".kestrel-tmp.";
constexpr std::size_t kRandomLength = 6;
constexpr std::size_t kMaxTargetNameInTemporary = 180;  // keeps the name under NAME_MAX (255)
constexpr int kMaxLinks = 40;                           // as the kernel's ELOOP limit

// Temporary files older than this were not written by this process.
const std::time_t process_start = std::time(nullptr);

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
  std::string message = path.string();
  message.append(": ").append(what).append(" (").append(std::strerror(errno)).append(")");
  throw std::runtime_error(message);
}

[[noreturn]] void refuse(const fs::path& path, const std::string& what) {
  throw std::runtime_error(path.string() + ": " + what);
}

// --- Temporary files that a signal must not leave behind --------------------------------------
// A fixed registry, so that the handler needs neither locks nor the heap: each slot is free (0),
// being filled (1) or holds the absolute path of a live temporary file (2).
constexpr int kSlots = 64;
struct Slot {
  std::atomic<int> state{0};
  char path[PATH_MAX];
};
std::array<Slot, kSlots> registry;
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler reads the registry");

constexpr std::array<int, 3> kCleanedSignals = {SIGINT, SIGTERM, SIGHUP};

extern "C" void remove_temporaries_and_die(int signal_number) {
  for (Slot& slot : registry)
    if (slot.state.load() == 2) ::unlink(slot.path);
  // SA_RESETHAND restored the default action; the signal is blocked until the handler returns,
  // and then kills the process as it would have without the handler.
  ::raise(signal_number);
}

// Installed once, and only where the action is the default: a program's own handlers, and
// signals ignored by nohup or a shell, are left alone.
void install_signal_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int signal_number : kCleanedSignals) {
      struct sigaction current {};
      if (::sigaction(signal_number, nullptr, &current) != 0) continue;
      if ((current.sa_flags & SA_SIGINFO) != 0 || current.sa_handler != SIG_DFL) continue;
      struct sigaction action {};
      action.sa_handler = remove_temporaries_and_die;
      sigemptyset(&action.sa_mask);
      for (int other : kCleanedSignals) sigaddset(&action.sa_mask, other);
      action.sa_flags = SA_RESETHAND;
      ::sigaction(signal_number, &action, nullptr);
    }
  });
}

// The slot holding `path`, or -1 when the registry is full (the next run removes the file).
int register_temporary(const std::string& path) {
  if (path.size() >= PATH_MAX) return -1;
  install_signal_handlers();
  for (int k = 0; k < kSlots; ++k) {
    int expected = 0;
    if (registry[k].state.compare_exchange_strong(expected, 1)) {
      std::memcpy(registry[k].path, path.c_str(), path.size() + 1);
      registry[k].state.store(2);
      return k;
    }
  }
  return -1;
}

void unregister_temporary(int slot) {
  if (slot >= 0) registry[slot].state.store(0);
}

// --- Naming and stale files --------------------------------------------------------------------

std::string random_suffix() {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
  thread_local std::mt19937_64 engine{std::random_device{}()};
  std::uniform_int_distribution<std::size_t> pick(0, sizeof kAlphabet - 2);
  std::string out(kRandomLength, 'x');
  for (char& c : out) c = kAlphabet[pick(engine)];
  return out;
}

// ".<name>.kestrel-tmp.<pid>.<random>"; built piecewise (g++ 12 warns falsely, -Wrestrict,
// GCC bug 105329, on "." + string).
std::string temporary_name(const fs::path& target) {
  std::string name(1, '.');
  name.append(target.filename().string().substr(0, kMaxTargetNameInTemporary));
  name.append(kTemporaryTag).append(std::to_string(::getpid())).append(1, '.');
  name.append(random_suffix());
  return name;
}

// The writer's pid of a temporary file name, or -1 when the name is not Kestrel's.
long temporary_writer(std::string_view name) {
  if (name.empty() || name.front() != '.') return -1;
  const std::size_t tag = name.rfind(kTemporaryTag);
  if (tag == std::string_view::npos || tag == 0) return -1;
  const std::string_view rest = name.substr(tag + kTemporaryTag.size());
  const std::size_t dot = rest.find('.');
  if (dot == 0 || dot == std::string_view::npos || dot > 10) return -1;
  if (rest.size() - dot - 1 != kRandomLength) return -1;
  long pid = 0;
  for (char c : rest.substr(0, dot)) {
    if (c < '0' || c > '9') return -1;
    pid = pid * 10 + (c - '0');
  }
  for (char c : rest.substr(dot + 1))
    if (!std::isalnum(static_cast<unsigned char>(c))) return -1;
  return pid > 0 ? pid : -1;
}

bool process_exists(long pid) { return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH; }

// Once per directory and process: a directory written many times is scanned once.
void remove_stale_temporaries_once(const fs::path& directory) {
  static std::mutex mutex;
  static std::set<std::string> scanned;
  std::error_code ec;
  const std::string key = fs::absolute(directory, ec).lexically_normal().string();
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (!scanned.insert(key).second) return;
  }
  remove_stale_temporaries(directory);
}

// --- Writing -----------------------------------------------------------------------------------

void write_all(int fd, std::string_view contents, const fs::path& path) {
  std::size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(path, "write failed");
    }
    written += static_cast<std::size_t>(n);
  }
}

// A character device or FIFO (or a /proc link): opened as it is, never created or replaced.
void write_in_place(const fs::path& path, std::string_view contents, bool truncate) {
  int fd = -1;
  do {
    fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY | (truncate ? O_TRUNC : 0));
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) fail(path, "cannot open for writing");
  try {
    write_all(fd, contents, path);
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) fail(path, "write failed");
}

// Where a chain of symbolic links ends (the path itself when it is not a link); `through_proc`
// tells whether a link lives under /proc, whose targets ("pipe:[7]", a deleted file) are no
// paths to rename onto.
fs::path follow_links(fs::path path, bool& through_proc) {
  through_proc = false;
  for (int k = 0; k <= kMaxLinks; ++k) {
    struct stat st {};
    if (::lstat(path.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return path;
    // The directory resolved: /dev/fd is itself a link into /proc.
    std::error_code ec;
    fs::path absolute = fs::weakly_canonical(fs::absolute(path).parent_path(), ec);
    absolute = ec ? fs::absolute(path).lexically_normal() : absolute / path.filename();
    if (absolute.string().rfind("/proc/", 0) == 0) {
      through_proc = true;
      return path;
    }
    const fs::path target = fs::read_symlink(path, ec);
    if (ec) {
      errno = ec.value();
      fail(path, "cannot read the symbolic link");
    }
    path = target.is_absolute() ? target : absolute.parent_path() / target;
  }
  errno = ELOOP;
  fail(path, "cannot follow the symbolic links");
}

void replace_regular_file(const fs::path& path, std::string_view contents,
                          const struct stat* existing) {
  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  remove_stale_temporaries_once(directory);
  std::string temporary;
  int fd = -1, slot = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    temporary = (directory / temporary_name(path)).string();
    // Registered before it exists: a signal can never find it unlisted.
    std::error_code ec;
    slot = register_temporary(fs::absolute(temporary, ec).string());
    // 0666 less the umask, as any program creating a file.
    fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
      const int saved = errno;
      unregister_temporary(slot);
      errno = saved;
      if (errno != EEXIST && errno != EINTR) break;
    }
  }
  if (fd < 0) fail(path, "cannot create a temporary file beside it");
  auto discard = [&] {
    ::unlink(temporary.c_str());
    unregister_temporary(slot);
  };
  try {
    write_all(fd, contents, path);
  } catch (...) {
    ::close(fd);
    discard();
    throw;
  }
  if (existing != nullptr) {
    // Keep the replaced file's owner (where allowed: root, or a group of ours) and mode; the
    // owner first, as chown clears set-id bits.
    if ((existing->st_uid != ::geteuid() || existing->st_gid != ::getegid()) &&
        ::fchown(fd, existing->st_uid, existing->st_gid) != 0) {
      // Not ours to give away: the new file stays ours, with the old mode.
    }
    if (::fchmod(fd, existing->st_mode & 07777) != 0) {
      const int saved = errno;
      ::close(fd);
      discard();
      errno = saved;
      fail(path, "cannot give the new file the mode of the old one");
    }
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int saved = errno;
    discard();
    errno = saved;
    fail(path, "cannot flush the temporary file");
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const int saved = errno;
    discard();
    errno = saved;
    fail(path, "cannot rename the temporary file into place");
  }
  unregister_temporary(slot);
}

}  // namespace

bool is_kestrel_temporary_name(std::string_view name) { return temporary_writer(name) > 0; }

int remove_stale_temporaries(const fs::path& directory) {
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(directory.empty() ? fs::path(".") : directory, ec), end;
       !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const long pid = temporary_writer(name);
    if (pid <= 0 || pid == ::getpid() || process_exists(pid)) continue;
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    if (st.st_mtime >= process_start) continue;
    if (::unlink(it->path().c_str()) == 0) ++removed;
  }
  return removed;
}

void write_file_atomically(const fs::path& path, std::string_view contents) {
  bool through_proc = false;
  const fs::path target = follow_links(path, through_proc);
  struct stat st {};
  // stat, not lstat: a /proc link is judged by what it opens.
  if (::stat(target.c_str(), &st) != 0) {
    if (errno != ENOENT) fail(path, "cannot inspect the target");
    if (through_proc) fail(path, "cannot open for writing");
    replace_regular_file(target, contents, nullptr);
    return;
  }
  if (S_ISREG(st.st_mode)) {
    if (through_proc)
      write_in_place(path, contents, true);  // the descriptor's file, e.g. stdout redirected
    else
      replace_regular_file(target, contents, &st);
  } else if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
    write_in_place(through_proc ? path : target, contents, false);
  } else if (S_ISDIR(st.st_mode)) {
    refuse(path, "is a directory, expected a file");
  } else if (S_ISBLK(st.st_mode)) {
    refuse(path, "is a block device; Kestrel writes files, character devices and FIFOs only");
  } else {
    refuse(path,
           "is a socket or other special file; Kestrel writes files, character devices "
           "and FIFOs only");
  }
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open for reading");
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) fail(path, "read failed");
  return os.str();
}

}  // namespace kestrel::io
