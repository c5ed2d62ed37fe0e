#include "kestrel/io/staged_directory.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <stdexcept>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel::io {
namespace {

namespace fs = std::filesystem;

class StagedDirectoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("kestrel_staged_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  static void put(const fs::path& file, const std::string& text) {
    fs::create_directories(file.parent_path());
    std::ofstream(file) << text;
  }
  fs::path root_;
};

TEST_F(StagedDirectoryTest, TheRunAppearsOnlyOnCommitAndReplacesThePreviousOneWhole) {
  const fs::path out = root_ / "out";
  {
    StagedDirectory run(out);
    put(run.path() / "a" / "old.txt", "first");
    EXPECT_FALSE(fs::exists(out));
    run.commit();
  }
  EXPECT_EQ(read_file(out / "a" / "old.txt"), "first");
  EXPECT_EQ(read_file(out / StagedDirectory::kManifestName),
            "# Written by Kestrel: every path of this directory. A later run replaces the "
            "directory\n# only while it holds nothing else.\na/\na/old.txt\n");
  {
    StagedDirectory run(out);
    put(run.path() / "b.txt", "second");
    EXPECT_EQ(read_file(out / "a" / "old.txt"), "first");  // untouched until the commit
    run.commit();
  }
  EXPECT_FALSE(fs::exists(out / "a"));
  EXPECT_EQ(read_file(out / "b.txt"), "second");
  {
    StagedDirectory run(out);  // not committed: as if a stage had thrown
    put(run.path() / "c.txt", "third");
  }
  EXPECT_EQ(read_file(out / "b.txt"), "second");
  EXPECT_FALSE(fs::exists(out / "c.txt"));
  std::vector<std::string> beside;
  for (const auto& entry : fs::directory_iterator(root_))
    beside.push_back(entry.path().filename().string());
  std::sort(beside.begin(), beside.end());
  EXPECT_EQ(beside, (std::vector<std::string>{".out.kestrel-lock", "out"}));
}

TEST_F(StagedDirectoryTest, AFileAddedDuringTheRunStopsTheCommit) {
  const fs::path out = root_ / "out";
  {
    StagedDirectory run(out);
    put(run.path() / "result.txt", "first");
    run.commit();
  }
  {
    StagedDirectory run(out);
    put(run.path() / "result.txt", "second");
    put(out / "notes.txt", "written by hand while the run went on");
    try {
      run.commit();
      FAIL() << "replaced a directory holding a file Kestrel did not write";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("holds notes.txt, which Kestrel did not write"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(read_file(out / "result.txt"), "first");
  EXPECT_EQ(read_file(out / "notes.txt"), "written by hand while the run went on");
}

TEST_F(StagedDirectoryTest, EmptyAndOwnEarlierDirectoriesMayBeReplaced) {
  fs::create_directories(root_ / "empty");
  {
    StagedDirectory run(root_ / "empty");
    run.commit();
  }
  put(root_ / "earlier" / "summary.json", "{}");
  EXPECT_THROW(StagedDirectory(root_ / "earlier"), std::runtime_error);
  {
    StagedDirectory run(root_ / "earlier",
                        [](const fs::path& dir) { return fs::exists(dir / "summary.json"); });
    run.commit();
  }
  EXPECT_FALSE(fs::exists(root_ / "earlier" / "summary.json"));
  // Through a link to a directory: the directory is replaced, the link stays.
  fs::create_directories(root_ / "real");
  fs::create_directory_symlink("real", root_ / "link");
  {
    StagedDirectory run(root_ / "link");
    put(run.path() / "x.txt", "x");
    run.commit();
  }
  EXPECT_TRUE(fs::is_symlink(root_ / "link"));
  EXPECT_EQ(read_file(root_ / "real" / "x.txt"), "x");
}

}  // namespace
}  // namespace kestrel::io
