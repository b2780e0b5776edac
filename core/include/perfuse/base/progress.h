// perfuse/base/progress.h — a progress bar on stderr for long work.
//
// Shown only when enabled, when stderr is a terminal, and once the work has run for more than a second
// (short work prints nothing). Thread-safe: workers call advance() from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace perfuse {

class Progress {
 public:
  // `total` units of work, described by `label` ("inverting photo.tif").
  Progress(std::string label, std::int64_t total, bool enabled = true);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(std::int64_t units = 1);
  // Sets the units done so far (never moves backwards).
  void set_done(std::int64_t units);
  // A stage of the work, [begin, end) of the total, whose own progress runs 0..1 (for library callbacks
  // such as OpenImageIO's).
  void set_stage_fraction(std::int64_t begin, std::int64_t end, double fraction);
  // Draws the final state (when the bar was shown) and ends the line.
  void finish();

  // Global switch set by the CLI's --quiet.
  static void set_quiet(bool quiet);
  static bool quiet();

 private:
  void draw(std::int64_t done, bool final_draw);

  std::string label_;
  std::int64_t total_;
  bool enabled_;
  std::atomic<std::int64_t> done_{0};
  std::atomic<bool> shown_{false};
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::atomic<std::int64_t> last_draw_ms_{0};
  std::mutex draw_mutex_;
};

}  // namespace perfuse
