#pragma once
// OutputDir: a command's output folder with all-or-nothing semantics.
//
// Files are written into a hidden staging folder inside the output folder
// (DIR/.anatex-staging-<pid>/). commit() moves every staged file into DIR with
// rename(2), replacing older files of the same name. If commit() is never reached
// (an exception), the destructor removes the staging folder: a failed command leaves
// no new or half-written files, and the files already in DIR are untouched; a DIR that
// the constructor created is removed again.
//
// abandonAll() does the destructor's cleanup for every OutputDir alive in the process at
// once, from another thread: the CLI's signal watchdog (apps/anatex/signals.cpp) calls it
// just before it ends the process, so an interrupted command leaves DIR as it was. A
// commit() under way finishes first (it holds the same lock), so DIR never holds half
// of a commit.
#include <filesystem>
#include <string>
#include <vector>

namespace anatex {

class OutputDir {
 public:
  // Creates DIR when needed and checks it is writable; throws anatex::Error naming it.
  explicit OutputDir(std::filesystem::path dir);
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  // Where to write the output called `name` (a file name, or a relative path).
  std::filesystem::path path(const std::string& name);
  // The final location of `name` after commit().
  std::filesystem::path finalPath(const std::string& name) const { return dir_ / name; }
  const std::filesystem::path& dir() const { return dir_; }
  void commit();
  // Thread-safe; see the header comment.
  static void abandonAll() noexcept;

 private:
  std::filesystem::path dir_, staging_;
  std::vector<std::string> names_;
  bool committed_ = false;
  bool created_ = false;  // DIR did not exist: removed again when nothing is committed
};

}  // namespace anatex
