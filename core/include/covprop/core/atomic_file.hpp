#pragma once
/// \file
/// Whole-or-nothing file output: the one writer behind every file covprop and its tool write
/// (Matrix Market results, CSV tables, plots, state lists).
///
/// The content goes to a new hidden temporary file beside the target (`.NAME.tmp-...`, same
/// directory, so the final rename never crosses a file system), which is flushed to disk
/// (fsync) and then renamed over the target. Readers see the old file or the complete new one,
/// never a partial file, and a failure (or an exception thrown while the content is produced)
/// removes the temporary file. A target that exists and is neither a regular file nor a
/// directory (a device or a pipe such as /dev/stdout, which rename cannot replace) is written
/// in place instead.

#include <functional>
#include <string>
#include <string_view>

namespace covprop {

/// Appends one chunk of the content being written.
using FileChunkWriter = std::function<void(std::string_view chunk)>;

/// Writes `content` to `path` atomically (see the file comment). Throws covprop::InputError
/// naming the file, `PATH: cannot write: <reason>` (InputError::file() is `path`), when it
/// cannot be written: an empty name, a missing directory, a directory in the way, no
/// permission, a full disk.
void WriteFileAtomically(const std::string& path, std::string_view content);

/// The streaming form, for content too large to hold twice in memory: `produce` is called once
/// and hands the content to its argument in chunks of any size. Exceptions from `produce`
/// propagate after the temporary file was removed (the target is untouched).
void WriteFileAtomically(const std::string& path,
                         const std::function<void(const FileChunkWriter& write)>& produce);

}  // namespace covprop
