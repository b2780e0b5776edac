#include "perfuse/base/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace perfuse {

namespace {
std::atomic<bool> g_quiet{false};
constexpr std::int64_t kShowAfterMs = 1000;  // short work prints nothing
constexpr std::int64_t kRedrawEveryMs = 100;
constexpr int kBarWidth = 30;
}  // namespace

void Progress::set_quiet(bool quiet) {
  g_quiet = quiet;
}
bool Progress::quiet() {
  return g_quiet;
}

Progress::Progress(std::string label, std::int64_t total, bool enabled)
    : label_(std::move(label)),
      total_(std::max<std::int64_t>(total, 1)),
      enabled_(enabled && !g_quiet && ::isatty(STDERR_FILENO)),
      start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() {
  finish();
}

void Progress::set_done(std::int64_t units) {
  std::int64_t done = done_.load();
  while (units > done && !done_.compare_exchange_weak(done, units)) {
  }
  advance(0);
}

void Progress::set_stage_fraction(std::int64_t begin, std::int64_t end, double fraction) {
  set_done(begin + static_cast<std::int64_t>(std::clamp(fraction, 0.0, 1.0) * double(end - begin)));
}

void Progress::advance(std::int64_t units) {
  const std::int64_t done = done_.fetch_add(units) + units;
  if (!enabled_ || done >= total_) return;  // the final state is drawn by finish()
  const auto elapsed_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start_)
          .count();
  if (elapsed_ms < kShowAfterMs) return;
  std::int64_t last = last_draw_ms_.load();
  if (elapsed_ms - last < kRedrawEveryMs) return;
  if (!last_draw_ms_.compare_exchange_strong(last, elapsed_ms)) return;  // another thread draws
  draw(done, false);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (enabled_ && shown_) draw(done_.load(), true);
}

void Progress::draw(std::int64_t done, bool final_draw) {
  std::lock_guard<std::mutex> lock(draw_mutex_);
  const double fraction = std::clamp(double(done) / double(total_), 0.0, 1.0);
  const int filled = static_cast<int>(fraction * kBarWidth + 0.5);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string bar(filled, '#');
  bar.resize(kBarWidth, '.');
  std::fprintf(stderr, "\r%s [%s] %3d%% %.1fs%s", label_.c_str(), bar.c_str(), int(fraction * 100 + 0.5),
               seconds, final_draw ? "\n" : "");
  std::fflush(stderr);
  shown_ = true;
}

}  // namespace perfuse
