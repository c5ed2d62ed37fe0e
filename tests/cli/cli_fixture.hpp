// The fixture of the CLI tests: runs the kestrel executable as a user would, in a fresh
// directory per test, and captures the exit status, stdout and stderr.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel {

namespace fs = std::filesystem;

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    // Suite, test and process in the name: parallel ctest runs and copies of the suite in
    // other checkouts never share a directory.
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("kestrel_cli_" + std::string(test->test_suite_name()) +
                                        "_" + test->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult run(const std::string& arguments) {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string command = std::string(KESTREL_CLI_PATH) + " " + arguments + " >" +
                                out.string() + " 2>" + err.string();
    const int status = std::system(command.c_str());
    RunResult result;
    result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    result.out = io::read_file(out);
    result.err = io::read_file(err);
    return result;
  }

  fs::path write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  static std::string model_path(const std::string& name) {
    return (fs::path(KESTREL_SOURCE_DIR) / "data" / "models" / name).string();
  }

  fs::path dir_;
};

// Exactly one line on stderr, containing `fragment`, and exit status `code`.
inline void expect_one_line(const RunResult& r, int code, const std::string& fragment) {
  EXPECT_EQ(r.exit_code, code) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
}

// The same with exit status 1 (invalid input).
inline void expect_one_line_error(const RunResult& r, const std::string& fragment) {
  expect_one_line(r, 1, fragment);
}

}  // namespace kestrel
