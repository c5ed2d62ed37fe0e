// The campaign runner on one process (the MPI path is exercised through the CLI tests): rows in
// index order whatever the thread count, a throwing run becomes its error row, the journal
// holds every finished row, and a resumed campaign runs only what is missing.
#include "kestrel/campaign/campaign.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>
#include <thread>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::campaign {
namespace {

namespace fs = std::filesystem;

// Run i: "i:<i^2 mod 97>" after a wait that grows with i mod 3 (runs of different lengths).
Task squares(std::int64_t runs, std::atomic<int>* calls = nullptr) {
  Task task;
  task.runs = runs;
  task.header = "squares mod 97, runs " + std::to_string(runs);
  task.run = [calls](std::int64_t i) {
    if (calls) ++*calls;
    std::this_thread::sleep_for(std::chrono::microseconds(200 * (i % 3)));
    if (i == 5) throw std::runtime_error("five is unlucky");
    return std::to_string(i) + ":" + std::to_string(i * i % 97);
  };
  task.error_row = [](std::int64_t i, const std::string& error) {
    return std::to_string(i) + ":error:" + error;
  };
  return task;
}

class Campaign : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("kestrel_campaign_" + std::string(test->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunnerOptions options(int threads) const {
    RunnerOptions o;
    o.threads = threads;
    o.journal = dir_ / "runs.journal";
    o.label = "test";
    return o;
  }

  fs::path dir_;
};

TEST_F(Campaign, RowsComeBackInIndexOrderWhateverTheThreadCount) {
  Session session;
  ASSERT_FALSE(session.mpi());  // gtest is not started by mpirun
  std::vector<std::vector<std::string>> results;
  for (int threads : {1, 2, 5}) {
    const Outcome outcome = run_campaign(session, squares(23), options(threads));
    EXPECT_TRUE(outcome.root);
    EXPECT_TRUE(outcome.complete);
    EXPECT_EQ(outcome.threads, threads);
    EXPECT_EQ(outcome.computed, 23);
    EXPECT_EQ(outcome.resumed, 0);
    results.push_back(outcome.rows);
  }
  EXPECT_EQ(results[0], results[1]);
  EXPECT_EQ(results[0], results[2]);
  ASSERT_EQ(results[0].size(), 23u);
  EXPECT_EQ(results[0][0], "0:0");
  EXPECT_EQ(results[0][12], "12:47");  // 144 mod 97
  EXPECT_EQ(results[0][22], "22:96");  // 484 mod 97
  EXPECT_EQ(results[0][5], "5:error:five is unlucky");
}

TEST_F(Campaign, TheJournalHoldsEveryRowAndAResumeRunsOnlyTheMissingOnes) {
  Session session;
  RunnerOptions first = options(2);
  first.stop_after = 7;
  std::atomic<int> calls{0};
  const Outcome stopped = run_campaign(session, squares(20, &calls), first);
  EXPECT_FALSE(stopped.complete);
  EXPECT_EQ(stopped.computed, 7);
  EXPECT_EQ(calls, 7);
  // Header plus the 7 rows, one "<index>\t<row>" line each; a torn last line (a kill during the
  // write) is dropped by read_journal and run again.
  std::ofstream(first.journal, std::ios::app) << "19\t19:22";
  const std::vector<std::string> journal = read_journal(first.journal, squares(20));
  int present = 0;
  for (std::size_t i = 0; i < journal.size(); ++i)
    if (!journal[i].empty()) {
      ++present;
      EXPECT_EQ(journal[i].substr(0, journal[i].find(':')), std::to_string(i));
    }
  EXPECT_EQ(present, 7);
  EXPECT_TRUE(journal[19].empty());

  RunnerOptions second = options(3);
  second.resume = true;
  calls = 0;
  const Outcome resumed = run_campaign(session, squares(20, &calls), second);
  EXPECT_TRUE(resumed.complete);
  EXPECT_EQ(resumed.resumed, 7);
  EXPECT_EQ(resumed.computed, 13);
  EXPECT_EQ(calls, 13);
  const Outcome whole = run_campaign(session, squares(20), options(1));
  EXPECT_EQ(resumed.rows, whole.rows);
}

TEST_F(Campaign, ProgressLinesCountRunsAndEndWithTheTotal) {
  Session session;
  RunnerOptions o = options(2);
  std::ostringstream progress;
  o.progress = &progress;
  o.progress_interval_s = 0.0;  // a line per run
  run_campaign(session, squares(6), o);
  const std::string text = progress.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 6) << text;
  EXPECT_NE(text.find("test: 1/6 runs, "), std::string::npos) << text;
  EXPECT_NE(text.find(" left\n"), std::string::npos) << text;
  EXPECT_NE(text.find("test: 6/6 runs, "), std::string::npos) << text;
  EXPECT_NE(text.find(" elapsed\n"), std::string::npos) << text;
}

TEST_F(Campaign, AJournalOfAnotherCampaignOrWithABadLineIsRefused) {
  Session session;
  RunnerOptions o = options(1);
  o.stop_after = 2;
  run_campaign(session, squares(10), o);
  o.resume = true;
  o.stop_after = 0;
  try {
    run_campaign(session, squares(11), o);  // another header
    ADD_FAILURE() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("runs.journal: written by another campaign"),
              std::string::npos)
        << e.what();
  }
  std::ofstream(o.journal, std::ios::app) << "12\tout of range\n";
  try {
    read_journal(o.journal, squares(10));
    ADD_FAILURE() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("line 4: expected '<run index below 10><TAB><row>'"),
              std::string::npos)
        << e.what();
  }
}

TEST(CampaignOptions, BadIndicesAndOptionsNameTheirField) {
  EXPECT_EQ(parse_indices("7,13", "--fail-runs", 20), (std::vector<std::int64_t>{7, 13}));
  EXPECT_TRUE(parse_indices("", "--fail-runs", 20).empty());
  for (const char* bad : {"20", "-1", "3,,4", "x", "1 "}) {
    try {
      parse_indices(bad, "--fail-runs", 20);
      ADD_FAILURE() << bad;
    } catch (const InvalidInput& e) {
      EXPECT_EQ(
          std::string(e.what()),
          std::string("--fail-runs: expected comma-separated run indices in [0, 20), got \"") +
              bad + "\"");
    }
  }
  Session session;
  RunnerOptions o;
  o.journal = fs::temp_directory_path() / "kestrel_campaign_never" / "runs.journal";
  o.threads = -1;
  try {
    run_campaign(session, squares(3), o);
    ADD_FAILURE();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()), "--threads: expected >= 0 (0 = all cores), got -1");
  }
  EXPECT_FALSE(fs::exists(o.journal.parent_path()));
}

}  // namespace
}  // namespace kestrel::campaign
