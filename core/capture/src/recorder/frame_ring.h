// The recorder's RAM ring buffer: a fixed number of frame-sized slots in one allocation. Receive threads
// take a free slot per frame, writer threads give it back once the frame is on disk; slots are handed out
// and returned in any order (several writers finish out of order), hence a free list rather than a
// head and tail. The memory is not touched up front: the kernel maps pages as frames first fill them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace perfuse::capture {

class FrameRing {
 public:
  FrameRing(std::size_t slot_bytes, std::size_t slots)
      : slot_bytes_(slot_bytes), slots_(slots), storage_(new std::uint8_t[slot_bytes * slots]) {
    free_.reserve(slots);
    for (std::size_t i = slots; i-- > 0;)
      free_.push_back(int(i));
  }

  // A free slot, or -1 when every slot holds a frame not yet written.
  int acquire() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return -1;
    const int slot = free_.back();
    free_.pop_back();
    max_used_ = std::max(max_used_, slots_ - free_.size());
    return slot;
  }
  void release(int slot) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(slot);
  }
  std::uint8_t* data(int slot) { return storage_.get() + std::size_t(slot) * slot_bytes_; }

  std::size_t slot_bytes() const { return slot_bytes_; }
  std::size_t slots() const { return slots_; }
  std::size_t used() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return slots_ - free_.size();
  }
  std::size_t max_used() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return max_used_;
  }

 private:
  std::size_t slot_bytes_, slots_;
  std::unique_ptr<std::uint8_t[]> storage_;
  mutable std::mutex mutex_;
  std::vector<int> free_;
  std::size_t max_used_ = 0;
};

}  // namespace perfuse::capture
