#include "perfuse/capture/camera_source.h"

namespace perfuse::capture {

const char* trigger_mode_name(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::kFreeRun:
      return "free";
    case TriggerMode::kSoftware:
      return "software";
    case TriggerMode::kLine:
      return "line";
  }
  return "?";
}

const char* loss_reason_name(LossReason reason) {
  switch (reason) {
    case LossReason::kNetwork:
      return "network";
    case LossReason::kStreamUnderrun:
      return "stream_underrun";
    case LossReason::kBufferFull:
      return "buffer_full";
    case LossReason::kCameraError:
      return "camera_error";
    case LossReason::kWriteFailed:
      return "write_failed";
  }
  return "?";
}

}  // namespace perfuse::capture
