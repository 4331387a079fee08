#include "anatex/io/output_dir.h"

#include <unistd.h>

#include <fstream>
#include <mutex>
#include <set>

#include "anatex/core/error.h"

namespace fs = std::filesystem;

namespace anatex {

namespace {
// The live OutputDirs, for abandonAll(); the mutex also serialises commit() against it.
std::mutex& registryMutex() {
  static std::mutex m;
  return m;
}
std::set<OutputDir*>& registry() {
  static std::set<OutputDir*> r;
  return r;
}
}  // namespace

void OutputDir::abandonAll() noexcept {
  std::lock_guard<std::mutex> lock(registryMutex());
  for (OutputDir* d : registry()) {
    std::error_code ec;
    // twice: a worker thread may still be creating files in the staging folder
    for (int pass = 0; pass < 2; ++pass) fs::remove_all(d->staging_, ec);
    if (!d->committed_ && d->created_ && fs::is_empty(d->dir_, ec)) fs::remove(d->dir_, ec);
  }
}

OutputDir::OutputDir(fs::path dir) : dir_(std::move(dir)) {
  if (dir_.empty()) fail("--out: no output folder given");
  std::error_code ec;
  if (fs::exists(dir_, ec) && !fs::is_directory(dir_, ec))
    fail("--out {}: exists and is not a folder", dir_.string());
  created_ = !fs::exists(dir_, ec);
  fs::create_directories(dir_, ec);
  if (ec) fail("--out {}: cannot create folder ({})", dir_.string(), ec.message());
  staging_ = dir_ / (".anatex-staging-" + std::to_string(::getpid()));
  fs::remove_all(staging_, ec);
  fs::create_directories(staging_, ec);
  if (ec) fail("--out {}: folder is not writable ({})", dir_.string(), ec.message());
  // create_directories can succeed on a read-only mount for root; probe a real write.
  std::ofstream probe(staging_ / ".probe");
  if (!probe) {
    fs::remove_all(staging_, ec);
    if (created_) fs::remove(dir_, ec);
    fail("--out {}: folder is not writable", dir_.string());
  }
  probe.close();
  fs::remove(staging_ / ".probe", ec);
  std::lock_guard<std::mutex> lock(registryMutex());
  registry().insert(this);
}

OutputDir::~OutputDir() {
  std::lock_guard<std::mutex> lock(registryMutex());
  registry().erase(this);
  std::error_code ec;
  fs::remove_all(staging_, ec);
  if (!committed_ && created_ && fs::is_empty(dir_, ec)) fs::remove(dir_, ec);
}

fs::path OutputDir::path(const std::string& name) {
  fs::path p = staging_ / name;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  names_.push_back(name);
  return p;
}

void OutputDir::commit() {
  std::lock_guard<std::mutex> lock(registryMutex());
  std::error_code ec;
  for (const auto& n : names_) {
    fs::path from = staging_ / n;
    if (!fs::exists(from, ec)) continue;  // an optional output that was not produced
    fs::path to = dir_ / n;
    fs::create_directories(to.parent_path(), ec);
    fs::rename(from, to, ec);
    if (ec) fail("--out {}: cannot move {} into place ({})", dir_.string(), n, ec.message());
  }
  committed_ = true;
  fs::remove_all(staging_, ec);
}

}  // namespace anatex
