// perfuse/capture/camera_source.h — what the recorder needs from a camera.
//
// A CameraSource is one opened camera: it is configured once (region, pixel format, exposure, gain,
// frame rate, trigger), started, then polled by one receive thread with receive(), which copies each
// frame straight into memory the recorder hands it (a slot of the RAM ring buffer) and returns the
// frame's metadata — or says why a frame was lost. The Aravis backend (aravis_camera.h) is the real one;
// tests also drive the recorder with scripted sources.
//
// Errors: configure(), start() and the Aravis open functions throw perfuse::Error naming the camera and
// the parameter, and what the camera supports. receive() never throws for camera trouble: it reports it.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace perfuse::capture {

// What identifies a camera, as listed before opening it.
struct CameraInfo {
  std::string id;  // the id the camera is opened by (Aravis device id, or "fake:SERIAL")
  std::string vendor;
  std::string model;
  std::string serial;
  std::string address;   // physical id: IP address for GigE Vision, USB path for USB3 Vision
  std::string protocol;  // "GigEVision", "USB3Vision", "Fake"
};

enum class TriggerMode {
  kFreeRun,   // the camera runs at its own frame rate
  kSoftware,  // the recorder sends a software trigger to every camera at the frame rate
  kLine,      // a hardware pulse on a camera input line (trigger_line) starts each frame
};
const char* trigger_mode_name(TriggerMode mode);  // "free", "software", "line"

// A pixel rectangle of the sensor.
struct Region {
  int x = 0, y = 0, width = 0, height = 0;
};

// What the recorder asks of a camera. Unset optionals keep the camera's current value.
struct CameraSettings {
  std::optional<Region> region;
  std::string pixel_format;  // GenICam name ("Mono16", "BayerRG12", ...); empty: keep the camera's
  std::optional<double> exposure_us;
  std::optional<double> gain;  // in the camera's gain unit (dB for most GenICam cameras)
  std::optional<double> frame_rate_hz;
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_line = "Line1";  // the TriggerSource for TriggerMode::kLine
};

// The shape of the frames a configured camera delivers.
struct FrameFormat {
  Region region;
  std::string pixel_format;     // GenICam name
  int bits_per_pixel = 0;       // storage bits of one pixel in the payload: 8 or 16
  int significant_bits = 0;     // bits the sensor fills: 8, 10, 12, 14 or 16
  std::size_t frame_bytes = 0;  // width × height × bits_per_pixel / 8
};

// The settings a camera actually runs with (read back after configure()).
struct CameraState {
  FrameFormat format;
  double exposure_us = 0.0;
  double gain = 0.0;
  double frame_rate_hz = 0.0;
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_source;  // "Software", "Line1", ... (empty for free run)
};

// Why a frame the camera produced is not on disk.
enum class LossReason {
  kNetwork,         // the transport lost it (missing packets, timeout, aborted), or its id never arrived
  kStreamUnderrun,  // the stream had no free buffer when the frame came (receive thread too slow)
  kBufferFull,      // the RAM ring buffer was full (the disk fell behind for longer than it absorbs)
  kCameraError,     // the camera stopped delivering (disconnected, failed); the frames it still owed
  kWriteFailed,     // the writer could not store it (disk full, I/O error)
};
const char* loss_reason_name(LossReason reason);  // "network", "stream_underrun", "buffer_full", ...

// The outcome of one receive() call.
struct ReceivedFrame {
  enum class Kind {
    kFrame,         // a complete frame, copied into the destination
    kDropped,       // a frame arrived but could not be kept (see loss); metadata valid where known
    kTimeout,       // nothing within the timeout
    kDisconnected,  // the camera is gone; no more frames will come
  };
  Kind kind = Kind::kTimeout;
  std::uint64_t frame_id = 0;  // the camera's frame (block) id
  bool frame_id_known = false;
  std::uint64_t device_timestamp_ns = 0;  // camera clock
  std::uint64_t system_timestamp_ns = 0;  // host clock (CLOCK_REALTIME) when the frame arrived
  LossReason loss = LossReason::kNetwork;
  std::string detail;  // the transport's words for a drop or a disconnection
};

// Asked for the memory a frame is copied into: `bytes` long. Returns nullptr when there is none (the
// ring buffer is full); the source then drops the frame with LossReason::kBufferFull.
using FrameDestination = std::function<std::uint8_t*(std::size_t bytes)>;

// Counters a source keeps since start() (the transport's own statistics where it has them).
struct SourceCounters {
  std::uint64_t completed = 0;  // frames delivered complete by the transport
  std::uint64_t failed = 0;     // frames delivered incomplete
  std::uint64_t underruns = 0;  // frames the transport dropped for want of a free stream buffer
};

class CameraSource {
 public:
  virtual ~CameraSource() = default;

  virtual CameraInfo info() const = 0;
  // Applies the settings and returns what the camera runs with. Throws Error(kInvalidArgument) naming the
  // camera and the parameter, and what it supports.
  virtual CameraState configure(const CameraSettings& settings) = 0;
  virtual void start() = 0;
  // Idempotent; safe after a disconnection.
  virtual void stop() = 0;
  // One software trigger (TriggerMode::kSoftware). Returns false when the camera did not take it.
  virtual bool software_trigger() = 0;
  // Waits up to `timeout` for the next frame.
  virtual ReceivedFrame receive(std::chrono::milliseconds timeout, const FrameDestination& destination) = 0;
  // Sensor temperature in °C, when the camera has a DeviceTemperature feature.
  virtual std::optional<double> temperature_c() = 0;
  virtual SourceCounters counters() const = 0;
};

}  // namespace perfuse::capture
