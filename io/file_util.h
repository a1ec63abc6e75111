// Whole-file reads and crash-safe writes. Every file Parsimony writes (SVG,
// PNG, JSON reports, checkpoints) goes through WriteFileAtomically so that a
// reader, or a rerun after a crash, sees either the old file or the complete
// new one, never a half-written one.
#ifndef PARSIMONY_IO_FILE_UTIL_H_
#define PARSIMONY_IO_FILE_UTIL_H_

#include <string>

#include "engine/status.h"

namespace parsimony::io {

// Writes `contents` to `path`, replacing any existing file atomically.
//
// The bytes go to a temporary file in the same directory (`path` +
// ".tmp.<pid>.<n>", n a per-process counter so that threads writing the same
// path do not share a temporary), which is flushed, fsync'ed and renamed over
// `path`; the directory is then fsync'ed (best effort) so the rename survives a
// power loss. On failure the temporary is removed, `path` is untouched and the
// Status names the file and the OS reason:
//   kNotFound            the directory does not exist;
//   kResourceExhausted   the disk or quota is full;
//   kFailedPrecondition  anything else (permissions, `path` is a directory...).
// The new file gets mode 0666 & ~umask. Thread-safe; concurrent writers of the
// same path each succeed and the last rename wins.
Status WriteFileAtomically(const std::string& path,
                           const std::string& contents);

// Reads the whole file at `path`.
// Errors: kNotFound (no such file), kInvalidArgument (a directory or another
// non-regular file), kFailedPrecondition (cannot be opened, e.g. permissions),
// kDataLoss (a read error). Thread-safe.
StatusOr<std::string> ReadFile(const std::string& path);

namespace internal {

// `path` in double quotes with control characters (newlines included) and
// quotes escaped, so that a message that names it stays on one line.
std::string QuotePath(const std::string& path);

// strerror(errnum) without the thread-safety problems of strerror.
std::string ErrnoMessage(int errnum);

}  // namespace internal
}  // namespace parsimony::io

#endif  // PARSIMONY_IO_FILE_UTIL_H_
