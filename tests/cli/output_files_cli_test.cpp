// Output files as a hostile environment sees them: --out onto a FIFO, a character device or a
// symbolic link, over a file with its own mode and owner, under a umask, interrupted by SIGTERM
// or SIGINT mid-write, beside stale temporary files; channel names that CSV must quote; code
// generation names that are C++ keywords or reserved identifiers.
#include <fcntl.h>
#include <poll.h>
#include <sys/inotify.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <utime.h>

#include <chrono>
#include <thread>

#include "cli_fixture.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/model_json.hpp"
#include "spawned_process.hpp"

namespace kestrel {
namespace {

class OutputFiles : public Cli {
 protected:
  std::string info_to(const fs::path& target) {
    return "info --model " + model_path("msl_nominal.json") + " --out " + target.string();
  }
  std::string expected_info() {
    const fs::path reference = dir_ / "reference.json";
    EXPECT_EQ(run(info_to(reference)).exit_code, 0);
    return io::read_file(reference);
  }
  // Names in dir_ starting with '.': Kestrel's temporary files and nothing else would be there.
  std::vector<std::string> hidden_files() const {
    std::vector<std::string> out;
    for (const auto& entry : fs::directory_iterator(dir_))
      if (entry.path().filename().string().front() == '.')
        out.push_back(entry.path().filename().string());
    return out;
  }
};

mode_t mode_of(const fs::path& path) {
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  return st.st_mode;
}

TEST_F(OutputFiles, AFifoIsWrittenInPlace) {
  const std::string expected = expected_info();
  const fs::path fifo = dir_ / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  // Reader first (non-blocking, so that a wrong fix cannot hang the test): kestrel's open for
  // writing then finds it.
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0);
  SpawnedProcess writer({"info", "--model", model_path("msl_nominal.json"), "--out", fifo.string()},
                        dir_ / "writer.log");
  std::string received;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  int status = -1;
  while (std::chrono::steady_clock::now() < deadline) {
    char buffer[4096];
    ssize_t n = ::read(reader, buffer, sizeof buffer);
    if (n > 0) {
      received.append(buffer, static_cast<std::size_t>(n));
      continue;
    }
    int child = 0;
    if (::waitpid(writer.pid, &child, WNOHANG) == writer.pid) {
      writer.pid = -1;
      status = child;
      // Drain what the writer left in the pipe before it exited.
      while ((n = ::read(reader, buffer, sizeof buffer)) > 0)
        received.append(buffer, static_cast<std::size_t>(n));
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::close(reader);
  ASSERT_TRUE(WIFEXITED(status)) << io::read_file(dir_ / "writer.log");
  EXPECT_EQ(WEXITSTATUS(status), 0) << io::read_file(dir_ / "writer.log");
  EXPECT_EQ(received, expected);
  EXPECT_TRUE(S_ISFIFO(mode_of(fifo)));
  EXPECT_TRUE(hidden_files().empty());
}

TEST_F(OutputFiles, ACharacterDeviceIsWrittenInPlace) {
  // A null device of the test's own (mknod needs root or CAP_MKNOD): the machine's /dev/null is
  // only looked at, so that a wrong fix cannot replace it.
  // (Something else on the machine may have broken /dev/null already, e.g. an older kestrel
  // run as root with --out /dev/null: then only this test's own device is checked.)
  const bool machine_null_was_a_device = S_ISCHR(mode_of("/dev/null"));
  const fs::path device = dir_ / "null";
  if (::mknod(device.c_str(), S_IFCHR | 0666, ::makedev(1, 3)) != 0)
    GTEST_SKIP() << "mknod: " << std::strerror(errno);
  const RunResult r = run(info_to(device));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(S_ISCHR(mode_of(device)));
  EXPECT_EQ(io::read_file(device), "");  // still the null device
  EXPECT_TRUE(hidden_files().empty());
  if (machine_null_was_a_device) {
    EXPECT_TRUE(S_ISCHR(mode_of("/dev/null")));
  }
}

TEST_F(OutputFiles, ASymbolicLinkKeepsPointingAtTheNewFile) {
  const std::string expected = expected_info();
  fs::create_directories(dir_ / "real");
  const fs::path file = dir_ / "real" / "info.json";
  write("real/info.json", "old\n");
  ::chmod(file.c_str(), 0640);
  fs::create_symlink("real/info.json", dir_ / "link.json");
  fs::create_symlink("link.json", dir_ / "chain.json");  // a link to a link
  ASSERT_EQ(run(info_to(dir_ / "chain.json")).exit_code, 0);
  EXPECT_TRUE(fs::is_symlink(dir_ / "link.json"));
  EXPECT_TRUE(fs::is_symlink(dir_ / "chain.json"));
  EXPECT_EQ(fs::read_symlink(dir_ / "link.json"), "real/info.json");
  EXPECT_EQ(io::read_file(file), expected);
  EXPECT_EQ(mode_of(file) & 07777, 0640u);
  // A dangling link: the file it names is created; the link stays.
  fs::create_symlink("real/new.json", dir_ / "dangling.json");
  ASSERT_EQ(run(info_to(dir_ / "dangling.json")).exit_code, 0);
  EXPECT_TRUE(fs::is_symlink(dir_ / "dangling.json"));
  EXPECT_EQ(io::read_file(dir_ / "real" / "new.json"), expected);
  EXPECT_TRUE(hidden_files().empty());
  for (const auto& entry : fs::directory_iterator(dir_ / "real"))
    EXPECT_NE(entry.path().filename().string().front(), '.') << entry.path();
}

TEST_F(OutputFiles, DirectoriesAreRefusedInOneLine) {
  fs::create_directories(dir_ / "target");
  expect_one_line_error(run(info_to(dir_ / "target")), "is a directory, expected a file");
  EXPECT_TRUE(fs::is_empty(dir_ / "target"));
}

TEST_F(OutputFiles, OverwritingKeepsTheModeAndNewFilesHonourTheUmask) {
  const std::string expected = expected_info();
  const fs::path secret = write("secret.json", "old\n");
  ASSERT_EQ(::chmod(secret.c_str(), 0600), 0);
  ASSERT_EQ(run(info_to(secret)).exit_code, 0);
  EXPECT_EQ(io::read_file(secret), expected);
  EXPECT_EQ(mode_of(secret) & 07777, 0600u);

  const mode_t previous = ::umask(027);
  const RunResult r = run(info_to(dir_ / "new.json"));
  ::umask(077);
  const RunResult strict = run(info_to(dir_ / "private.json"));
  ::umask(previous);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(strict.exit_code, 0) << strict.err;
  EXPECT_EQ(mode_of(dir_ / "new.json") & 07777, 0640u);
  EXPECT_EQ(mode_of(dir_ / "private.json") & 07777, 0600u);

  // As root, a colleague's file stays theirs.
  if (::geteuid() == 0) {
    const fs::path theirs = write("theirs.json", "old\n");
    ASSERT_EQ(::chown(theirs.c_str(), 65534, 65534), 0);
    ASSERT_EQ(run(info_to(theirs)).exit_code, 0);
    struct stat st {};
    ASSERT_EQ(::stat(theirs.c_str(), &st), 0);
    EXPECT_EQ(st.st_uid, 65534u);
    EXPECT_EQ(st.st_gid, 65534u);
  }
}

// SIGTERM or SIGINT while the temporary file exists: the process dies by the signal (as it
// would without Kestrel's handler) and leaves no temporary file. inotify reports the temporary
// file's creation, so the signal lands while it is being written (a 10 MB step response).
void expect_no_leftover_after(int signal_number, const fs::path& dir) {
  const std::string model = R"({"A": [[-1]], "B": [[1]], "C": [[1]], "D": [[0]]})";
  std::ofstream(dir / "first_order.json") << model;
  int landed = 0;
  for (int trial = 0; trial < 8 && landed == 0; ++trial) {
    const int watch = ::inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
    ASSERT_GE(watch, 0);
    ASSERT_GE(::inotify_add_watch(watch, dir.c_str(), IN_CREATE), 0);
    SpawnedProcess writer({"step", "--model", (dir / "first_order.json").string(), "--points",
                           "400000", "--tfinal", "10", "--out", (dir / "step.csv").string()},
                          dir / "writer.log");
    bool signalled = false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (!signalled && std::chrono::steady_clock::now() < deadline) {
      pollfd ready{watch, POLLIN, 0};
      if (::poll(&ready, 1, 10) <= 0) {
        int status = 0;
        if (::waitpid(writer.pid, &status, WNOHANG) == writer.pid) {
          writer.pid = -1;
          break;
        }
        continue;
      }
      alignas(inotify_event) char buffer[4096];
      const ssize_t n = ::read(watch, buffer, sizeof buffer);
      for (ssize_t at = 0; at < n;) {
        const auto* event = reinterpret_cast<const inotify_event*>(buffer + at);
        if (event->len > 0 && event->name[0] == '.' && !signalled) {
          ::kill(writer.pid, signal_number);
          signalled = true;
        }
        at += static_cast<ssize_t>(sizeof(inotify_event) + event->len);
      }
    }
    ::close(watch);
    if (!signalled) {
      fs::remove(dir / "step.csv");
      continue;  // finished before the temporary file was seen: try again
    }
    const int status = writer.wait();
    // Killed before the rename: the temporary file existed when the signal came.
    if (WIFSIGNALED(status) && WTERMSIG(status) == signal_number && !fs::exists(dir / "step.csv"))
      ++landed;
    for (const auto& entry : fs::directory_iterator(dir))
      EXPECT_NE(entry.path().filename().string().front(), '.')
          << "left behind: " << entry.path() << " (signal " << signal_number << ")";
    fs::remove(dir / "step.csv");
  }
  EXPECT_EQ(landed, 1) << "no trial was signalled while writing";
}

TEST_F(OutputFiles, SigtermMidWriteLeavesNoTemporaryFile) {
  expect_no_leftover_after(SIGTERM, dir_);
}

TEST_F(OutputFiles, SigintMidWriteLeavesNoTemporaryFile) { expect_no_leftover_after(SIGINT, dir_); }

TEST_F(OutputFiles, StaleTemporaryFilesOfDeadWritersAreRemoved) {
  const pid_t gone = dead_pid();
  const std::string mine = std::to_string(::getpid());
  const std::string dead = std::to_string(gone);
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  struct Leftover {
    std::string name;
    std::time_t modified;
    bool removed;
  };
  const std::vector<Leftover> leftovers = {
      {".info.json.kestrel-tmp." + dead + ".aB3xY9", now - 3600, true},   // dead writer, old
      {".other.csv.kestrel-tmp." + dead + ".Zz0aa1", now - 3600, true},   // any target name
      {".info.json.kestrel-tmp." + dead + ".Cd4eF5", now + 3600, false},  // newer than the run
      {".other.csv.kestrel-tmp." + mine + ".Qw12Er", now - 3600, false},  // live writer (us)
      {".info.json.tmp.aB3xY9", now - 3600, false},                       // not Kestrel's pattern
      {"info.json.kestrel-tmp." + dead + ".aB3xY9", now - 3600, false},   // not hidden
      {".notes.kestrel-tmp." + dead + ".abc", now - 3600, false},         // wrong suffix
  };
  for (const Leftover& leftover : leftovers) {
    write(leftover.name, "partial");
    const utimbuf times{leftover.modified, leftover.modified};
    ASSERT_EQ(::utime((dir_ / leftover.name).c_str(), &times), 0);
  }
  ASSERT_EQ(run(info_to(dir_ / "info.json")).exit_code, 0);
  for (const Leftover& leftover : leftovers)
    EXPECT_EQ(fs::exists(dir_ / leftover.name), !leftover.removed) << leftover.name;
}

// Channel names with a separator, a quote, a line break: the CSV header quotes them (RFC 4180)
// and Kestrel's reader reads them back; lsim finds its input column by such a name.
TEST_F(OutputFiles, CsvHeadersQuoteChannelNamesAndReadBack) {
  const std::string names = R"("inputs": ["u"], "outputs": ["y,evil"])";
  write("evil.json", R"({"A": [[-1]], "B": [[1]], "C": [[1]], "D": [[0]], )" + names + "}");
  const RunResult step = run("step --model " + (dir_ / "evil.json").string() +
                             " --tfinal 1 --points 11 --out " + (dir_ / "step.csv").string());
  ASSERT_EQ(step.exit_code, 0) << step.err;
  const std::string text = io::read_file(dir_ / "step.csv");
  const std::string first_line = text.substr(0, text.find('\n'));
  EXPECT_EQ(std::count(first_line.begin(), first_line.end(), '"'), 2) << first_line;
  const io::CsvTable table = io::read_csv_table(dir_ / "step.csv");
  ASSERT_EQ(table.header.size(), 2u);
  EXPECT_EQ(table.header[0], "t");
  EXPECT_EQ(table.values.rows(), 11);

  // A model whose input is that column, with a quote and a line break in its output's name.
  const std::string column = table.header[1];
  nlohmann::json model = {{"A", {{-2.0}}},      {"B", {{1.0}}},
                          {"C", {{1.0}}},       {"D", {{0.0}}},
                          {"inputs", {column}}, {"outputs", {"say \"hi\"\nthere"}}};
  write("reader.json", model.dump());
  const RunResult lsim = run("lsim --model " + (dir_ / "reader.json").string() + " --input " +
                             (dir_ / "step.csv").string() + " --out " + (dir_ / "y.csv").string());
  ASSERT_EQ(lsim.exit_code, 0) << lsim.err;
  const io::CsvTable back = io::read_csv_table(dir_ / "y.csv");
  ASSERT_EQ(back.header.size(), 2u);
  EXPECT_EQ(back.header[1], "say \"hi\"\nthere");
  EXPECT_EQ(back.values.rows(), 11);
}

TEST_F(OutputFiles, CodegenNamesMustBeIdentifiersThatAreNotKeywords) {
  const std::string model = model_path("msl_nominal.json");
  const std::string gen = " --out " + (dir_ / "gen").string();
  auto codegen = [&](const std::string& options) {
    return run("codegen --model " + model + " --ts 1e-4 " + options + gen);
  };
  expect_one_line_error(codegen("--name int"), "name: 'int' is a C++ keyword");
  expect_one_line_error(codegen("--name co_await"), "name: 'co_await' is a C++ keyword");
  expect_one_line_error(codegen("--namespace class"),
                        "namespace: identifiers separated by '::' "
                        "expected in 'class': 'class' is a C++ "
                        "keyword");
  expect_one_line_error(codegen("--namespace lab::and"), "'and' is a C++ keyword");
  expect_one_line_error(codegen("--name a__b"), "contains '__'");
  expect_one_line_error(codegen("--name _Ctl"), "starts with '_' and a capital");
  expect_one_line_error(codegen("--name _ctl --namespace ''"), "reserved in the global namespace");
  expect_one_line_error(codegen("--name ctl_"), "ends with '_'");
  expect_one_line_error(codegen("--namespace std"), "'std' is reserved");
  expect_one_line_error(codegen("--namespace 'a b'"), "expected a C identifier");
  expect_one_line_error(codegen("--name 'x;y'"), "expected a C identifier");
  EXPECT_FALSE(fs::exists(dir_ / "gen"));
  // Names that only look special are fine: '_' first inside a namespace, contextual keywords.
  const RunResult ok = codegen("--name _final --namespace lab::module::final");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "gen" / "_final.hpp"));
}

}  // namespace
}  // namespace kestrel
