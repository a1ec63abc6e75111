#include "io/file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace parsimony::io {
namespace internal {

std::string QuotePath(const std::string& path) {
  std::string out = "\"";
  for (const char c : path) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  out += '"';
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

Status WriteFileAtomically(const std::string& path,
                           const std::string& contents) {
  if (path.empty())
    return InvalidArgument("cannot write a file with an empty path");
  // Renaming a file over a directory fails late and confusingly (EISDIR from
  // rename after all bytes are written); say so up front.
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    return FailedPrecondition("cannot write " + QuotePath(path) +
                              ": it is a directory; choose a file name");
  }

  static std::atomic<unsigned long> counter{0};
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." +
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

  const char* data = contents.data();
  size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(errno, "write to " + QuotePath(tmp) + " failed");
    }
    data += n;
    left -= static_cast<size_t>(n);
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
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int errnum = errno;
    ::unlink(tmp.c_str());
    return WriteError(errnum, path,
                      "rename from " + QuotePath(tmp) + " failed");
  }
  SyncDirectoryBestEffort(path);
  return Status::Ok();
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
