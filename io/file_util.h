// Whole-file reads and crash-safe writes. Every file Parsimony writes (SVG,
// PNG, JSON reports, checkpoints) goes through WriteFileAtomically so that a
// reader, or a rerun after a crash, sees either the old file or the complete
// new one, never a half-written one.
#ifndef PARSIMONY_IO_FILE_UTIL_H_
#define PARSIMONY_IO_FILE_UTIL_H_

#include <string>

#include "engine/status.h"

namespace parsimony::io {

// What an output path names, once symbolic links are followed; see
// CheckOutputPath.
struct OutputTarget {
  enum class Kind {
    // A regular file, or none yet: replaced atomically (temporary + rename).
    kFile,
    // One of the process's own descriptors ("-" and /dev/stdout: standard
    // output; /dev/stderr, /dev/fd/N, /proc/self/fd/N), written through the
    // descriptor at its offset; or a FIFO or a character device (/dev/null,
    // a terminal), opened and written in place. Never replaced.
    kStream,
  };
  Kind kind = Kind::kFile;
  // The path as given.
  std::string path;
  // For kFile: the file that gets replaced, which for a symbolic link is its
  // (existing) target, so the link stays a link; `path` otherwise.
  std::string file;
  // Whether something exists at `path` now.
  bool exists = false;
};

// Checks, before any work, that `path` can be written as WriteFileAtomically
// would: OK for "-" (standard output), a FIFO or a character device that may
// be written, an existing writable regular file (or a symbolic link to one)
// in a writable directory, or a new file in an existing writable directory.
// Refused, with a message naming the path and what to do: an empty path
// (kInvalidArgument); a missing directory (kNotFound); a directory, a block
// device, a socket, a dangling symbolic link, a read-only file or directory
// (kFailedPrecondition).
StatusOr<OutputTarget> CheckOutputPath(const std::string& path);

// Writes `contents` to `path`, as CheckOutputPath classifies it.
//
// A regular file (or a new one) is replaced atomically: the bytes go to a
// temporary file in the same directory (the file + ".tmp.<pid>.<n>", n a
// per-process counter so that threads writing the same path do not share a
// temporary), which is flushed, fsync'ed and renamed over the file; the
// directory is then fsync'ed (best effort) so the rename survives a power
// loss. A symbolic link to a regular file has its target replaced and stays
// a link. "-" (standard output), a FIFO or a character device is written in
// place and never replaced by a regular file (`-o /dev/null` discards the
// output, `-o /dev/full` fails with "No space left on device").
// On failure the temporary is removed, the file is untouched and the Status
// names the path and the OS reason:
//   kInvalidArgument     an empty path;
//   kNotFound            the directory does not exist;
//   kResourceExhausted   the disk or quota is full;
//   kFailedPrecondition  anything else (permissions, `path` is a directory,
//                        a block device, a dangling link...).
// A new file gets mode 0666 & ~umask; a replaced one keeps its mode (and,
// for root, its owner). Thread-safe; concurrent writers of the
// same path each succeed and the last rename wins.
Status WriteFileAtomically(const std::string& path,
                           const std::string& contents);

// Whether `name` (a file name, no directory) is a temporary that
// WriteFileAtomically makes for the file named `base`: base.tmp.PID.N. What
// a killed writer leaves; a resumed batch removes its own.
bool IsTemporaryOf(const std::string& name, const std::string& base);

// Whether `a` and `b` name the same file: the same device and inode when
// both exist (hard links, symbolic links, "./x" and "x" included), else the
// same absolute path with "." and ".." resolved. "-" and /dev/stdout are
// standard output, compared by what it is open on.
bool SameFile(const std::string& a, const std::string& b);

// Reads the whole file at `path`.
// Errors: kNotFound (no such file), kInvalidArgument (a directory or another
// non-regular file), kFailedPrecondition (cannot be opened, e.g. permissions),
// kDataLoss (a read error). Thread-safe.
StatusOr<std::string> ReadFile(const std::string& path);

namespace internal {

// `path` as a user typed it, so that a message names it in the user's words;
// in single quotes, shell style, when it holds blanks, quotes or other
// characters a shell would split on, with control characters (newlines
// included) written as \xNN so that the message stays on one line.
std::string QuotePath(const std::string& path);

// strerror(errnum) without the thread-safety problems of strerror.
std::string ErrnoMessage(int errnum);

}  // namespace internal
}  // namespace parsimony::io

#endif  // PARSIMONY_IO_FILE_UTIL_H_
