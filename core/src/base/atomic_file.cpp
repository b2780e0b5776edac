#include "perfuse/base/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "perfuse/base/error.h"

namespace fs = std::filesystem;

namespace perfuse {

namespace {

fs::path parent_or_current(const fs::path& target) {
  fs::path parent = target.parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

// The temporaries in flight, for remove_pending_temporaries: fixed slots a signal handler can read.
// state: 0 free, 1 being filled or emptied, 2 holds a path.
struct PendingSlot {
  std::atomic<int> state{0};
  char path[4096];
};
PendingSlot g_pending[64];

// Tracks `temporary`; returns its slot, or -1 when every slot is taken or the path is too long (the write
// still happens, only an interrupt would leave that one temporary behind).
int track_pending(const fs::path& temporary) {
  const std::string& text = temporary.native();
  if (text.size() >= sizeof(PendingSlot::path)) return -1;
  for (int i = 0; i < 64; ++i) {
    int expected = 0;
    if (!g_pending[i].state.compare_exchange_strong(expected, 1)) continue;
    std::memcpy(g_pending[i].path, text.c_str(), text.size() + 1);
    g_pending[i].state.store(2);
    return i;
  }
  return -1;
}

void untrack_pending(int slot) {
  if (slot >= 0) g_pending[slot].state.store(0);
}

}  // namespace

void check_writable_target(const fs::path& target) {
  if (target.empty()) throw Error(ErrorCode::kFileWrite, "output path is empty");
  std::error_code ec;
  if (fs::is_directory(target, ec)) {
    throw Error(ErrorCode::kFileWrite,
                "cannot write " + target.string() + ": it is a directory, expected a file");
  }
  const fs::path folder = parent_or_current(target);
  if (!fs::exists(folder, ec)) {
    throw Error(ErrorCode::kFileWrite,
                "cannot write " + target.string() + ": folder " + folder.string() + " does not exist");
  }
  if (!fs::is_directory(folder, ec)) {
    throw Error(ErrorCode::kFileWrite,
                "cannot write " + target.string() + ": " + folder.string() + " is not a folder");
  }
  if (::access(folder.c_str(), W_OK | X_OK) != 0) {
    throw Error(ErrorCode::kFileWrite,
                "cannot write " + target.string() + ": folder " + folder.string() + " is not writable");
  }
}

fs::path temporary_path_beside(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  const std::string name = "." + target.stem().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter.fetch_add(1)) + target.extension().string();
  return parent_or_current(target) / name;
}

void write_atomically(const fs::path& target, const std::function<void(const fs::path& temporary)>& write) {
  check_writable_target(target);
  const fs::path temporary = temporary_path_beside(target);
  const int slot = track_pending(temporary);
  try {
    write(temporary);
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    untrack_pending(slot);
    throw;
  }
  std::error_code ec;
  fs::rename(temporary, target, ec);
  untrack_pending(slot);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw Error(ErrorCode::kFileWrite,
                "cannot write " + target.string() + ": rename failed: " + ec.message());
  }
}

void write_text_atomically(const fs::path& target, std::string_view text) {
  write_atomically(target, [&](const fs::path& temporary) {
    std::ofstream out(temporary, std::ios::binary);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) throw Error(ErrorCode::kFileWrite, target.string() + ": cannot write (write failed)");
  });
}

void remove_pending_temporaries() noexcept {
  for (PendingSlot& slot : g_pending) {
    if (slot.state.load() == 2) ::unlink(slot.path);
  }
}

}  // namespace perfuse
