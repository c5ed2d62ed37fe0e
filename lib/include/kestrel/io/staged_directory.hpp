// A directory of outputs that appears whole or not at all: a run writes into a fresh hidden
// sibling, and only a complete run takes the directory's place (rename), so that a failed or
// interrupted run leaves the previous directory as it was.
//
// For a target DIR in PARENT:
//   PARENT/.DIR.kestrel-lock        flock()ed while a run writes DIR; a second run refuses.
//                                   Left in place (removing a lock file races with its waiters).
//   PARENT/.DIR.kestrel-new-<pid>   where the run writes; removed when the run fails, and by a
//                                   later run when its writer has died (SIGKILL, power loss).
//   DIR/.kestrel-manifest           every path the run wrote. DIR is replaced only when it is
//                                   absent, empty, holds nothing beyond its manifest, or is
//                                   recognised by the caller as its own older output: Kestrel
//                                   never deletes files it did not write.
#pragma once

#include <filesystem>
#include <functional>

namespace kestrel::io {

class StagedDirectory {
 public:
  // Tells whether an existing directory without a manifest is the caller's own older output
  // (written before manifests existed), which may then be replaced.
  using OwnOutput = std::function<bool(const std::filesystem::path&)>;

  // Takes the lock, checks that `target` may be replaced, removes dead runs' staging
  // directories and creates a fresh one. Throws std::runtime_error naming `target` otherwise.
  explicit StagedDirectory(const std::filesystem::path& target, OwnOutput own_output = {});
  // Not committed: removes the staging directory and leaves the target untouched.
  ~StagedDirectory();
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;

  // Where the run writes its files.
  const std::filesystem::path& path() const { return staging_; }

  // Writes the manifest and puts the staging directory in the target's place (an atomic
  // exchange where the file system supports it), then removes the previous directory.
  void commit();

  static constexpr const char* kManifestName = ".kestrel-manifest";

 private:
  void check_replaceable() const;

  std::filesystem::path shown_;    // the target as the user gave it, for messages
  std::filesystem::path target_;   // absolute, links resolved
  std::filesystem::path staging_;  // empty until created
  OwnOutput own_output_;
  int lock_fd_ = -1;
  bool committed_ = false;
};

}  // namespace kestrel::io
