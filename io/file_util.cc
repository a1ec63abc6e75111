#include "io/file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <climits>
#include <cstdlib>
#include <filesystem>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace parsimony::io {
namespace internal {

std::string QuotePath(const std::string& path) {
  auto plain = [](unsigned char c) {
    return std::isalnum(c) || std::strchr("/._-+:,@%=~", c) != nullptr || c >= 0x80;
  };
  // U+0080-U+009F (C1 controls, 0xC2 0x80-0x9F in UTF-8) act on a terminal
  // like ASCII control characters.
  auto c1 = [&](size_t i) {
    return static_cast<unsigned char>(path[i]) == 0xC2 && i + 1 < path.size() &&
           static_cast<unsigned char>(path[i + 1]) >= 0x80 &&
           static_cast<unsigned char>(path[i + 1]) <= 0x9F;
  };
  bool needs_quotes = path.empty();
  for (size_t i = 0; i < path.size(); ++i) {
    needs_quotes = needs_quotes || !plain(static_cast<unsigned char>(path[i])) || c1(i);
  }
  if (!needs_quotes) return path;
  std::string out = "'";
  for (size_t i = 0; i < path.size(); ++i) {
    const char c = path[i];
    const auto u = static_cast<unsigned char>(c);
    if (c1(i)) {
      char buf[16];
      std::snprintf(buf, sizeof(buf), "\\xc2\\x%02x", static_cast<unsigned char>(path[i + 1]));
      out += buf;
      ++i;
    } else if (c == '\'') {
      out += "'\\''";
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  out += "'";
  return out;
}

std::string ErrnoMessage(int errnum) {
  char buf[256];
  // glibc's strerror_r is the GNU variant (returns the message, which may or
  // may not be `buf`); the overloads below accept either variant.
  struct Pick {
    static const char* Result(const char* r, const char*) { return r; }
    static const char* Result(int r, const char* b) {
      return r == 0 ? b : "unknown error";
    }
  };
  return Pick::Result(strerror_r(errnum, buf, sizeof(buf)), buf);
}

}  // namespace internal

namespace {

using internal::ErrnoMessage;
using internal::QuotePath;

// Maps the errno of a failed write-side call to the code that tells a caller
// what kind of problem it is (see the header).
Status WriteError(int errnum, const std::string& path,
                  const std::string& what) {
  std::string message = "cannot write " + QuotePath(path) + ": " + what + ": " +
                        ErrnoMessage(errnum);
  switch (errnum) {
    case ENOENT:
      return NotFound(message + " (does the directory exist?)");
    case ENOSPC:
    case EDQUOT:
      return ResourceExhausted(message + " (free some disk space)");
    default:
      return FailedPrecondition(message);
  }
}

std::string DirectoryOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// A failed fsync of the directory only weakens durability after a power
// loss, not the atomicity a reader sees, so it is not reported.
void SyncDirectoryBestEffort(const std::string& path) {
  const int fd =
      ::open(DirectoryOf(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

namespace {

// The descriptor a path names that is one of this process's own: "-",
// /dev/stdout, /dev/stderr, /dev/fd/N, /proc/self/fd/N; -1 otherwise.
// Such a path is written through the descriptor, at its offset: following
// the link to a regular file and replacing it would destroy what the shell
// redirected there (`-o /dev/stdout >> log`).
int InheritedFd(const std::string& path) {
  if (path == "-" || path == "/dev/stdout") return STDOUT_FILENO;
  if (path == "/dev/stderr") return STDERR_FILENO;
  for (const char* prefix : {"/dev/fd/", "/proc/self/fd/"}) {
    const std::string p = prefix;
    if (path.compare(0, p.size(), p) != 0 || path.size() == p.size()) continue;
    int fd = 0;
    for (size_t i = p.size(); i < path.size(); ++i) {
      if (path[i] < '0' || path[i] > '9' || fd > 100000) return -1;
      fd = fd * 10 + (path[i] - '0');
    }
    return ::fcntl(fd, F_GETFD) == -1 ? -1 : fd;
  }
  return -1;
}

}  // namespace

StatusOr<OutputTarget> CheckOutputPath(const std::string& path) {
  if (path.empty()) {
    return InvalidArgument("an empty output path; give a file name (or - for standard output)");
  }
  OutputTarget target;
  target.path = path;
  target.file = path;
  if (InheritedFd(path) >= 0) {
    target.kind = OutputTarget::Kind::kStream;
    target.exists = true;
    return target;
  }
  const std::string prefix = "cannot write " + QuotePath(path) + ": ";
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) {
    target.exists = true;
    if (S_ISDIR(st.st_mode)) {
      return FailedPrecondition(prefix + "it is a directory; choose a file name");
    }
    if (S_ISFIFO(st.st_mode) || S_ISCHR(st.st_mode)) {
      target.kind = OutputTarget::Kind::kStream;
      if (::access(path.c_str(), W_OK) != 0) return WriteError(errno, path, "cannot open it");
      return target;
    }
    if (!S_ISREG(st.st_mode)) {
      return FailedPrecondition(prefix + (S_ISBLK(st.st_mode) ? "it is a block device"
                                                              : "it is a socket") +
                                ", not a file; choose a file name");
    }
    struct stat link;
    if (::lstat(path.c_str(), &link) == 0 && S_ISLNK(link.st_mode)) {
      char* resolved = ::realpath(path.c_str(), nullptr);
      if (resolved == nullptr) {
        return WriteError(errno, path, "cannot resolve the symbolic link");
      }
      target.file = resolved;
      std::free(resolved);
    }
    if (::access(target.file.c_str(), W_OK) != 0) {
      return FailedPrecondition(prefix + "the file is read-only (" + ErrnoMessage(errno) +
                                "); make it writable or choose another name");
    }
  } else {
    const int errnum = errno;
    struct stat link;
    if (errnum == ENOENT && ::lstat(path.c_str(), &link) == 0) {
      return FailedPrecondition(prefix +
                                "it is a symbolic link to a missing file; remove the link or "
                                "create its target");
    }
    if (errnum != ENOENT) return WriteError(errnum, path, "cannot inspect the path");
  }
  // Replacing a file atomically creates a temporary beside it.
  const std::string dir = DirectoryOf(target.file);
  if (::stat(dir.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) {
      return NotFound(prefix + "the directory " + QuotePath(dir) +
                      " does not exist; create it first");
    }
    return WriteError(errno, path, "cannot inspect the directory " + QuotePath(dir));
  }
  if (!S_ISDIR(st.st_mode)) {
    return FailedPrecondition(prefix + QuotePath(dir) + " is not a directory");
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    return FailedPrecondition(prefix + "cannot create files in " + QuotePath(dir) + " (" +
                              ErrnoMessage(errno) + "); choose another directory");
  }
  return target;
}

namespace {

// Writes all of `contents` to `fd`; 0, or the errno of the failed write.
int WriteAll(int fd, const std::string& contents) {
  const char* data = contents.data();
  size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  return 0;
}

// A FIFO, a character device or standard output takes the bytes in place:
// renaming a regular file over it would destroy it (as root, /dev/null).
Status WriteInPlace(const OutputTarget& target, const std::string& contents) {
  const int inherited = InheritedFd(target.path);
  const bool is_stdout = inherited >= 0;  // one of ours: written, never closed
  const int fd = is_stdout ? inherited
                           : ::open(target.path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return WriteError(errno, target.path, "cannot open it");
  if (const int errnum = WriteAll(fd, contents); errnum != 0) {
    if (!is_stdout) ::close(fd);
    // Not WriteError: "free some disk space" is no advice for /dev/full.
    const std::string message =
        "cannot write " + QuotePath(target.path) + ": " + ErrnoMessage(errnum);
    return errnum == ENOSPC ? ResourceExhausted(message) : FailedPrecondition(message);
  }
  if (!is_stdout && ::close(fd) != 0) return WriteError(errno, target.path, "close failed");
  return Status::Ok();
}

}  // namespace

Status WriteFileAtomically(const std::string& path,
                           const std::string& contents) {
  StatusOr<OutputTarget> target = CheckOutputPath(path);
  if (!target.ok()) return target.status();
  if (target->kind == OutputTarget::Kind::kStream) return WriteInPlace(*target, contents);
  const std::string& file = target->file;

  static std::atomic<unsigned long> counter{0};
  const std::string tmp = file + ".tmp." + std::to_string(::getpid()) + "." +
                          std::to_string(counter.fetch_add(1));
  const int fd =
      ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) {
    return WriteError(errno, path,
                      "cannot create temporary file " + QuotePath(tmp));
  }
  auto fail = [&](int errnum, const std::string& what) {
    ::close(fd);
    ::unlink(tmp.c_str());
    return WriteError(errnum, path, what);
  };
  // A replaced file keeps its permissions (a private 0600 file must not
  // come back world-readable); best effort for the owner.
  struct stat old;
  if (target->exists && ::stat(file.c_str(), &old) == 0) {
    ::fchmod(fd, old.st_mode & 07777);
    if (::fchown(fd, old.st_uid, old.st_gid) != 0) {
      // Only root may give a file away; the mode above still holds.
    }
  }

  if (const int errnum = WriteAll(fd, contents); errnum != 0) {
    return fail(errnum, "write to " + QuotePath(tmp) + " failed");
  }
  // Without the fsync a crash after the rename can leave an empty file under
  // the final name on ext4/xfs (delayed allocation).
  if (::fsync(fd) != 0)
    return fail(errno, "fsync of " + QuotePath(tmp) + " failed");
  if (::close(fd) != 0) {
    const int errnum = errno;
    ::unlink(tmp.c_str());
    return WriteError(errnum, path, "close of " + QuotePath(tmp) + " failed");
  }
  if (::rename(tmp.c_str(), file.c_str()) != 0) {
    const int errnum = errno;
    ::unlink(tmp.c_str());
    return WriteError(errnum, path,
                      "rename from " + QuotePath(tmp) + " failed");
  }
  SyncDirectoryBestEffort(file);
  return Status::Ok();
}

bool SameFile(const std::string& a, const std::string& b) {
  // An inherited descriptor is compared by what it is open on.
  auto identity = [](const std::string& p, struct stat* st) {
    const int fd = InheritedFd(p);
    return fd >= 0 ? ::fstat(fd, st) == 0 : ::stat(p.c_str(), st) == 0;
  };
  if (a == b) return true;
  struct stat sa, sb;
  if (identity(a, &sa) && identity(b, &sb)) {
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  }
  std::error_code ea, eb;
  const auto ca = std::filesystem::weakly_canonical(std::filesystem::absolute(a, ea), ea);
  const auto cb = std::filesystem::weakly_canonical(std::filesystem::absolute(b, eb), eb);
  if (ea || eb) return a == b;
  return ca == cb;
}

bool IsTemporaryOf(const std::string& name, const std::string& base) {
  const std::string prefix = base + ".tmp.";
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return false;
  const std::string rest = name.substr(prefix.size());
  const size_t dot = rest.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == rest.size()) return false;
  auto digits = [](const std::string& t) {
    return std::all_of(t.begin(), t.end(), [](unsigned char c) { return std::isdigit(c); });
  };
  return digits(rest.substr(0, dot)) && digits(rest.substr(dot + 1));
}

StatusOr<std::string> ReadFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int errnum = errno;
    const std::string message =
        "cannot read " + QuotePath(path) + ": " + ErrnoMessage(errnum);
    if (errnum == ENOENT || errnum == ENOTDIR) {
      return NotFound(message + " (check the path)");
    }
    return FailedPrecondition(message);
  }
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    const int errnum = errno;
    ::close(fd);
    return FailedPrecondition("cannot read " + QuotePath(path) + ": " +
                              ErrnoMessage(errnum));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return InvalidArgument("cannot read " + QuotePath(path) + ": " +
                           (S_ISDIR(st.st_mode) ? "it is a directory"
                                                : "it is not a regular file") +
                           "; pass a file");
  }

  std::string contents;
  contents.reserve(static_cast<size_t>(st.st_size));
  char buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0) {
      if (errno == EINTR) continue;
      const int errnum = errno;
      ::close(fd);
      return DataLoss("cannot read " + QuotePath(path) +
                      ": read failed: " + ErrnoMessage(errnum));
    }
    if (n == 0) break;
    contents.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return contents;
}

}  // namespace parsimony::io
