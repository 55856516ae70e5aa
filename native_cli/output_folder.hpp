// Writing results without losing anything of the user's: a folder (the kit, heat maps) is claimed
// before any work — refused when it holds files icomp did not write, locked against a second
// build, cleared of what a killed build left — and then swapped into place in one step, so an
// interrupted run leaves the previous folder or the new one, never neither; a single file
// (assemble's chimera) is written beside its target and renamed over it.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/file_set.hpp"
#include "icomp/io/safe_file_name.hpp"

namespace icomp_cli {

// Every folder the CLI writes holds this file: how a folder icomp may replace (one it wrote) is
// told from a folder of the user's that merely holds a file named kit.json.
inline constexpr const char* kMarkerFile = ".icomp-kit";
inline constexpr const char* kMarkerText =
    "This folder was written by icomp; the next icomp run writing to it replaces it whole.\n";

namespace output_detail {

namespace fs = std::filesystem;

inline icomp::Error io_error(const std::string& message) { return icomp::make_error(icomp::ErrorCode::Io, message); }

// "kit/", "kit/.", "./kit" all name the folder kit; "" when the path names no folder one can replace.
inline fs::path normalized_target(const std::string& dir) {
  std::error_code ec;
  fs::path p = fs::absolute(fs::path(dir), ec).lexically_normal();
  if (ec) return {};
  while (!p.empty() && p.filename().empty() && p != p.root_path()) p = p.parent_path();
  if (p == p.root_path() || p.filename() == "." || p.filename() == "..") return {};
  if (fs::is_symlink(p, ec)) {  // replace what the link points to, and keep the user's link
    const fs::path resolved = fs::weakly_canonical(p, ec);
    if (!ec) p = resolved;
  }
  return p;
}

inline bool holds_marker(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / kMarkerFile, ec);
}

// `name.tmp-123` or `name.old-123`: a sibling a build of `name` (this version or an earlier one) made.
inline bool is_build_sibling(const std::string& entry, const std::string& name, const char* kind) {
  const std::string prefix = name + "." + kind + "-";
  if (entry.size() <= prefix.size() || entry.compare(0, prefix.size(), prefix) != 0) return false;
  for (size_t i = prefix.size(); i < entry.size(); ++i)
    if (entry[i] < '0' || entry[i] > '9') return false;
  return true;
}

// Swaps two paths in one step (Linux renameat2); false when the file system cannot.
inline bool exchange_paths(const fs::path& a, const fs::path& b) {
#if defined(__linux__) && defined(RENAME_EXCHANGE)
  return ::renameat2(AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), RENAME_EXCHANGE) == 0;
#else
  (void)a;
  (void)b;
  return false;
#endif
}

}  // namespace output_detail

// A folder claimed for writing. `claim` checks it before any work; `write` puts the files there.
class OutputFolder {
 public:
  // `inputs`: paths the run reads (a collection, a kit); a target holding one of them is refused
  // even with `force`, since replacing it would delete the input.
  static icomp::Expected<OutputFolder> claim(const std::string& dir, bool force, const std::vector<std::string>& inputs = {}) {
    using namespace output_detail;
    std::error_code ec;
    OutputFolder out;
    out.shown_ = dir;
    out.target_ = normalized_target(dir);
    if (out.target_.empty()) return io_error(dir + ": not a folder icomp can write a result to (give a folder name)");
    for (const std::string& input : inputs) {
      const fs::path in = fs::weakly_canonical(fs::absolute(input, ec), ec);
      const fs::path rel = in.lexically_relative(out.target_);
      if (!ec && !rel.empty() && *rel.begin() != "..")
        return io_error(dir + ": holds " + input + ", which this run reads; write the result somewhere else");
    }
    if (fs::exists(out.target_, ec) && !fs::is_directory(out.target_, ec))
      return io_error(dir + ": exists and is not a folder");
    const fs::path parent = out.target_.parent_path();
    fs::create_directories(parent, ec);
    if (ec) return io_error(parent.string() + ": cannot create the folder: " + ec.message());
    ICOMP_TRY(out.lock());
    ICOMP_TRY(out.recover_interrupted());
    if (fs::exists(out.target_, ec) && !fs::is_empty(out.target_, ec) && !holds_marker(out.target_) && !force)
      return io_error(dir + ": the folder is not empty and was not written by icomp (it has no " + std::string(kMarkerFile) +
                      "); nothing was changed. Give an empty or new folder, or --force to replace it");
    return out;
  }

  OutputFolder() = default;
  OutputFolder(OutputFolder&& o) noexcept { *this = std::move(o); }
  OutputFolder& operator=(OutputFolder&& o) noexcept {
    std::swap(target_, o.target_);
    std::swap(shown_, o.shown_);
    std::swap(lock_path_, o.lock_path_);
    std::swap(lock_fd_, o.lock_fd_);
    std::swap(notes_, o.notes_);
    return *this;
  }
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  ~OutputFolder() {
    if (lock_fd_ < 0) return;
    ::unlink(lock_path_.c_str());  // while still holding it: a waiting build then locks a new file
    ::close(lock_fd_);
  }

  // Writes `files` (relative '/'-separated paths, each checked to stay inside) plus the marker into
  // a sibling temporary folder, then swaps it with the target; the previous folder is removed last.
  icomp::Status write(const icomp::FileSet& files) const {
    using namespace output_detail;
    std::error_code ec;
    for (const icomp::FileEntry& f : files)
      if (!icomp::is_contained_relative_path(f.path) || f.path == kMarkerFile)
        return io_error(shown_ + ": refusing to write \"" + f.path.substr(0, 80) + "\": not a plain path inside the folder");
    const fs::path temporary = sibling("tmp");
    fs::remove_all(temporary, ec);
    fs::create_directories(temporary, ec);
    if (ec) return io_error(temporary.string() + ": cannot create the folder: " + ec.message());
    icomp::Status s = icomp::write_file((temporary / kMarkerFile).string(), kMarkerText);
    for (size_t i = 0; s && i < files.size(); ++i) {
      const fs::path path = temporary / files[i].path;
      fs::create_directories(path.parent_path(), ec);
      s = ec ? icomp::Status(io_error(path.parent_path().string() + ": cannot create the folder: " + ec.message()))
             : icomp::write_file(path.string(), files[i].bytes);
    }
    if (!s) {
      fs::remove_all(temporary, ec);
      return s;
    }
    if (fs::exists(target_, ec)) {
      if (exchange_paths(temporary, target_)) {  // temporary now holds the previous folder
        fs::remove_all(temporary, ec);
        return {};
      }
      // No atomic exchange here: two renames; a kill between them leaves the previous folder as
      // `.old-PID`, which the next claim of this target puts back.
      const fs::path old = sibling("old");
      fs::rename(target_, old, ec);
      if (ec) {
        fs::remove_all(temporary, ec);
        return io_error(shown_ + ": cannot move the previous folder aside: " + ec.message());
      }
      fs::rename(temporary, target_, ec);
      if (ec) {
        std::error_code back;
        fs::rename(old, target_, back);
        return io_error(shown_ + ": cannot rename the new folder into place: " + ec.message());
      }
      fs::remove_all(old, ec);
      return {};
    }
    fs::rename(temporary, target_, ec);
    if (ec) {
      std::error_code gone;
      fs::remove_all(temporary, gone);
      return io_error(shown_ + ": cannot rename the new folder into place: " + ec.message());
    }
    return {};
  }

  // What recover_interrupted did, for the command to print.
  const std::vector<std::string>& notes() const { return notes_; }

 private:
  std::filesystem::path sibling(const char* kind) const {
    return target_.parent_path() / (target_.filename().string() + "." + kind + "-" + std::to_string(::getpid()));
  }

  // One build per target at a time: an advisory lock on a hidden file beside it, which the kernel
  // drops when the process dies however it dies.
  icomp::Status lock() {
    using namespace output_detail;
    lock_path_ = (target_.parent_path() / ("." + target_.filename().string() + ".icomp-lock")).string();
    for (int attempt = 0; attempt < 8; ++attempt) {
      const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd < 0) return io_error(lock_path_ + ": cannot create the lock file: " + std::strerror(errno));
      if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        ::close(fd);
        return io_error(shown_ + ": another icomp run is writing this folder (it holds " + lock_path_ + "); try again when it ends");
      }
      // The holder before us may have unlinked the file between our open and our lock.
      struct stat held, named;
      if (::fstat(fd, &held) == 0 && ::stat(lock_path_.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
          held.st_dev == named.st_dev) {
        lock_fd_ = fd;
        return {};
      }
      ::close(fd);
    }
    return io_error(lock_path_ + ": cannot take the lock");
  }

  // With the lock held, every `.tmp-PID`/`.old-PID` sibling is a dead build's: a previous folder
  // left aside between two renames is put back when the target is gone; the rest is removed when
  // it is icomp's (holds the marker or a kit.json, or nothing).
  icomp::Status recover_interrupted() {
    using namespace output_detail;
    std::error_code ec;
    const std::string name = target_.filename().string();
    std::vector<fs::path> tmp, old;
    for (fs::directory_iterator it(target_.parent_path(), ec), end; !ec && it != end; it.increment(ec)) {
      const std::string entry = it->path().filename().string();
      if (is_build_sibling(entry, name, "tmp")) tmp.push_back(it->path());
      if (is_build_sibling(entry, name, "old")) old.push_back(it->path());
    }
    auto icomps = [](const fs::path& p) {
      std::error_code e;
      return fs::is_directory(p, e) && (holds_marker(p) || fs::exists(p / "kit.json", e) || fs::is_empty(p, e));
    };
    for (const fs::path& p : old)
      if (!fs::exists(target_, ec) && icomps(p)) {
        fs::rename(p, target_, ec);
        if (ec) return io_error(p.string() + ": cannot put the previous folder back: " + ec.message());
        notes_.push_back("put back " + p.filename().string() + ", the previous " + name + " an interrupted run had moved aside");
      }
    for (const std::vector<fs::path>* list : {&tmp, &old})
      for (const fs::path& p : *list)
        if (fs::exists(p, ec) && icomps(p)) {
          fs::remove_all(p, ec);
          notes_.push_back("removed " + p.filename().string() + ", left by an interrupted run");
        }
    return {};
  }

  std::filesystem::path target_;
  std::string shown_;
  std::string lock_path_;
  int lock_fd_ = -1;
  std::vector<std::string> notes_;
};

// Why one output file cannot go to `path` ("is a folder; …", "exists; …" without `force`), or "":
// the commands ask before any work, write_file_atomically again when it writes.
inline std::string output_file_problem(const std::string& path, bool force) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return "is a folder; give a file name";
  if (!force && std::filesystem::exists(path, ec)) return "exists; use --force to overwrite";
  return "";
}

// Writes one file through a temporary sibling renamed over it, so `path` is either the old file or
// the complete new one. Refuses a folder, and an existing file unless `force`.
inline icomp::Status write_file_atomically(const std::string& path, const std::string& bytes, bool force) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (const std::string problem = output_file_problem(path, force); !problem.empty()) return output_detail::io_error(path + ": " + problem);
  const fs::path target(path);
  if (!target.parent_path().empty()) fs::create_directories(target.parent_path(), ec);
  const std::string temporary = (target.parent_path() / ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()))).string();
  if (icomp::Status s = icomp::write_file(temporary, bytes); !s) {
    fs::remove(temporary, ec);
    return s;
  }
  fs::rename(temporary, target, ec);
  if (ec) {
    std::error_code gone;
    fs::remove(temporary, gone);
    return output_detail::io_error(path + ": cannot rename the new file into place: " + ec.message());
  }
  return {};
}

}  // namespace icomp_cli
