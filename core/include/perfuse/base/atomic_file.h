// perfuse/base/atomic_file.h — nothing is ever written half.
//
// Every output of Perfuse is written to a temporary file beside its target (same folder, so the final
// rename stays on one file system and is atomic) and renamed into place only when the writer returned
// without throwing. A failed or interrupted write leaves the target as it was: absent, or its old
// contents.
#pragma once

#include <filesystem>
#include <functional>
#include <string_view>

namespace perfuse {

// Checks that `target` can be written: its folder exists and is a folder, the target is not a folder.
// Throws Error(kFileWrite) naming the path otherwise.
void check_writable_target(const std::filesystem::path& target);

// Returns a fresh temporary path beside `target`: same folder, a hidden name, the same extension (so
// format-by-extension writers still pick the right format).
std::filesystem::path temporary_path_beside(const std::filesystem::path& target);

// Calls `write(temporary)`, then renames the temporary over `target`. If `write` throws, the temporary
// is removed and the exception propagates; `target` is untouched.
void write_atomically(const std::filesystem::path& target,
                      const std::function<void(const std::filesystem::path& temporary)>& write);

// A text file (JSON, CSV, …) written atomically; throws Error(kFileWrite) naming `target` when the bytes
// cannot all be written.
void write_text_atomically(const std::filesystem::path& target, std::string_view text);

// Removes the temporaries of every write_atomically still in progress (up to 64 at once are tracked).
// Async-signal-safe: the CLI's SIGINT / SIGTERM handler calls it before exiting, so an interrupted run
// leaves neither a partial output under its final name nor a temporary beside it. (SIGKILL cannot be
// caught: it leaves the hidden temporary, never a partial target.)
void remove_pending_temporaries() noexcept;

}  // namespace perfuse
