// The Aravis backend of CameraSource: GenICam features through ArvCamera, frames through an ArvStream
// with a pool of stream buffers that are copied out to the recorder's ring buffer and pushed back at once.
#include "perfuse/capture/aravis_camera.h"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {

namespace {

constexpr const char* kFakePrefix = "fake:";

// Aravis' global device list is not thread-safe: every use goes through this lock.
std::mutex& aravis_system_mutex() {
  static std::mutex mutex;
  return mutex;
}

struct GErrorHolder {
  GError* error = nullptr;
  ~GErrorHolder() {
    if (error) g_error_free(error);
  }
  GError** out() {
    if (error) {
      g_error_free(error);
      error = nullptr;
    }
    return &error;
  }
  std::string message() const { return error ? error->message : ""; }
  explicit operator bool() const { return error != nullptr; }
};

// A string array from arv_camera_dup_* (the array is g_free'd, the strings belong to Aravis).
std::vector<std::string> take_strings(const char** values, guint count) {
  std::vector<std::string> out;
  for (guint i = 0; values && i < count; ++i)
    out.emplace_back(values[i]);
  g_free(values);
  return out;
}

std::string or_empty(const char* text) {
  return text ? text : "";
}

std::vector<CameraInfo> list_locked(const AravisOptions& options) {
  if (options.enable_fake_interface) arv_enable_interface("Fake");
  arv_update_device_list();
  std::vector<CameraInfo> cameras;
  const unsigned count = arv_get_n_devices();
  for (unsigned i = 0; i < count; ++i) {
    CameraInfo info;
    info.id = or_empty(arv_get_device_id(i));
    info.vendor = or_empty(arv_get_device_vendor(i));
    info.model = or_empty(arv_get_device_model(i));
    info.serial = or_empty(arv_get_device_serial_nbr(i));
    info.address = or_empty(arv_get_device_address(i));
    if (info.address.empty()) info.address = or_empty(arv_get_device_physical_id(i));
    info.protocol = or_empty(arv_get_device_protocol(i));
    cameras.push_back(info);
  }
  return cameras;
}

std::string describe(const std::vector<CameraInfo>& cameras) {
  if (cameras.empty()) return "no camera was found";
  std::vector<std::string> names;
  for (const CameraInfo& c : cameras) {
    names.push_back(fmt::format("{} ({} {}, serial {}, {})", c.id, c.vendor, c.model, c.serial, c.address));
  }
  return fmt::format("cameras found: {}", fmt::join(names, "; "));
}

struct PixelFormatInfo {
  const char* name;
  int bits_per_pixel, significant_bits;
};
const std::vector<PixelFormatInfo>& pixel_format_table() {
  static const std::vector<PixelFormatInfo> table = {
      {"Mono8", 8, 8},       {"Mono10", 16, 10},    {"Mono12", 16, 12},    {"Mono14", 16, 14},
      {"Mono16", 16, 16},    {"BayerRG8", 8, 8},    {"BayerGR8", 8, 8},    {"BayerGB8", 8, 8},
      {"BayerBG8", 8, 8},    {"BayerRG10", 16, 10}, {"BayerGR10", 16, 10}, {"BayerGB10", 16, 10},
      {"BayerBG10", 16, 10}, {"BayerRG12", 16, 12}, {"BayerGR12", 16, 12}, {"BayerGB12", 16, 12},
      {"BayerBG12", 16, 12}, {"BayerRG16", 16, 16}, {"BayerGR16", 16, 16}, {"BayerGB16", 16, 16},
      {"BayerBG16", 16, 16},
  };
  return table;
}
const PixelFormatInfo* find_pixel_format(const std::string& name) {
  for (const PixelFormatInfo& info : pixel_format_table()) {
    if (name == info.name) return &info;
  }
  return nullptr;
}

const char* buffer_status_name(ArvBufferStatus status) {
  switch (status) {
    case ARV_BUFFER_STATUS_SUCCESS:
      return "success";
    case ARV_BUFFER_STATUS_CLEARED:
      return "cleared";
    case ARV_BUFFER_STATUS_TIMEOUT:
      return "timeout";
    case ARV_BUFFER_STATUS_MISSING_PACKETS:
      return "missing packets";
    case ARV_BUFFER_STATUS_WRONG_PACKET_ID:
      return "wrong packet id";
    case ARV_BUFFER_STATUS_SIZE_MISMATCH:
      return "size mismatch";
    case ARV_BUFFER_STATUS_FILLING:
      return "filling";
    case ARV_BUFFER_STATUS_ABORTED:
      return "aborted";
    default:
      return "unknown status";
  }
}

class AravisCamera final : public CameraSource {
 public:
  AravisCamera(ArvCamera* camera, ArvDevice* owned_device, CameraInfo info, const AravisOptions& options)
      : camera_(camera), owned_device_(owned_device), info_(std::move(info)), options_(options) {
    ArvDevice* device = arv_camera_get_device(camera_);
    control_lost_handler_ = g_signal_connect(device, "control-lost", G_CALLBACK(on_control_lost), this);
    GErrorHolder error;
    has_temperature_ = arv_camera_is_feature_available(camera_, "DeviceTemperature", error.out());
    if (options_.disable_packet_socket && ARV_IS_GV_DEVICE(device)) {
      arv_gv_device_set_stream_options(ARV_GV_DEVICE(device), ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
    }
  }

  ~AravisCamera() override {
    stop();
    if (stream_) g_object_unref(stream_);
    g_signal_handler_disconnect(arv_camera_get_device(camera_), control_lost_handler_);
    g_object_unref(camera_);
    if (owned_device_) g_object_unref(owned_device_);
  }

  CameraInfo info() const override { return info_; }

  CameraState configure(const CameraSettings& settings) override {
    GErrorHolder error;
    if (!settings.pixel_format.empty()) set_pixel_format(settings.pixel_format);
    if (settings.region) set_region(*settings.region);
    if (settings.exposure_us) {
      if (arv_camera_is_exposure_auto_available(camera_, error.out())) {
        arv_camera_set_exposure_time_auto(camera_, ARV_AUTO_OFF, error.out());
      }
      double low = 0, high = 0;
      arv_camera_get_exposure_time_bounds(camera_, &low, &high, error.out());
      require_in(*settings.exposure_us, low, high, "--exposure", "µs");
      arv_camera_set_exposure_time(camera_, *settings.exposure_us, error.out());
      check(error, "exposure time");
    }
    if (settings.gain) {
      if (arv_camera_is_gain_auto_available(camera_, error.out())) {
        arv_camera_set_gain_auto(camera_, ARV_AUTO_OFF, error.out());
      }
      double low = 0, high = 0;
      arv_camera_get_gain_bounds(camera_, &low, &high, error.out());
      require_in(*settings.gain, low, high, "--gain", "");
      arv_camera_set_gain(camera_, *settings.gain, error.out());
      check(error, "gain");
    }
    // The frame rate before the trigger: Aravis' set_frame_rate turns triggers off on some cameras.
    if (settings.frame_rate_hz && arv_camera_is_frame_rate_available(camera_, error.out())) {
      double low = 0, high = 0;
      arv_camera_get_frame_rate_bounds(camera_, &low, &high, error.out());
      require_in(*settings.frame_rate_hz, low, high, "--fps", "Hz");
      arv_camera_set_frame_rate(camera_, *settings.frame_rate_hz, error.out());
      check(error, "frame rate");
    }
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, error.out());
    check(error, "acquisition mode");
    set_trigger(settings);
    // Aravis' simulated camera ignores software triggers and simulates them at its trigger frequency
    // (25 Hz unless told): make that the requested rate.
    if (owned_device_ && settings.trigger != TriggerMode::kFreeRun && settings.frame_rate_hz) {
      arv_fake_camera_set_trigger_frequency(arv_fake_device_get_fake_camera(ARV_FAKE_DEVICE(owned_device_)),
                                            *settings.frame_rate_hz);
    }
    return read_state(settings.trigger);
  }

  void start() override {
    GErrorHolder error;
    if (!stream_) {
      stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, error.out());
      if (!stream_) fail("cannot open its stream: " + error.message());
    }
    const std::size_t payload = arv_camera_get_payload(camera_, error.out());
    check(error, "payload size");
    for (int i = 0; i < std::max(2, options_.stream_buffers); ++i) {
      arv_stream_push_buffer(stream_, arv_buffer_new_allocate(payload));
    }
    arv_stream_get_statistics(stream_, &base_completed_, &base_failed_, &base_underruns_);
    arv_camera_start_acquisition(camera_, error.out());
    check(error, "start of acquisition");
    acquiring_ = true;
  }

  void stop() override {
    if (!acquiring_) return;
    acquiring_ = false;
    GErrorHolder error;
    if (!control_lost_) arv_camera_stop_acquisition(camera_, error.out());
    if (stream_) arv_stream_set_emit_signals(stream_, FALSE);
  }

  bool software_trigger() override {
    if (control_lost_) return false;
    GErrorHolder error;
    arv_camera_software_trigger(camera_, error.out());
    return !error;
  }

  ReceivedFrame receive(std::chrono::milliseconds timeout, const FrameDestination& destination) override {
    ReceivedFrame frame;
    if (control_lost_) {
      frame.kind = ReceivedFrame::Kind::kDisconnected;
      frame.detail = "control of the camera was lost (disconnected or powered off)";
      return frame;
    }
    if (!stream_) return frame;
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream_, guint64(timeout.count()) * 1000);
    if (!buffer) return frame;
    frame.frame_id = arv_buffer_get_frame_id(buffer);
    frame.frame_id_known = true;
    frame.device_timestamp_ns = arv_buffer_get_timestamp(buffer);
    frame.system_timestamp_ns = arv_buffer_get_system_timestamp(buffer);
    const ArvBufferStatus status = arv_buffer_get_status(buffer);
    if (status != ARV_BUFFER_STATUS_SUCCESS) {
      frame.kind = ReceivedFrame::Kind::kDropped;
      frame.loss = LossReason::kNetwork;
      frame.detail = std::string("stream buffer status: ") + buffer_status_name(status);
      // GigE Vision block ids are never 0: a 0 means the frame's leader packet was lost with its id.
      if (frame.frame_id == 0) frame.frame_id_known = false;
    } else {
      std::size_t size = 0;
      const void* data = arv_buffer_get_image_data(buffer, &size);
      if (!data || size < state_.format.frame_bytes) {
        frame.kind = ReceivedFrame::Kind::kDropped;
        frame.loss = LossReason::kNetwork;
        frame.detail = fmt::format("image of {} bytes, expected {}", size, state_.format.frame_bytes);
      } else if (std::uint8_t* target = destination(state_.format.frame_bytes)) {
        std::memcpy(target, data, state_.format.frame_bytes);
        frame.kind = ReceivedFrame::Kind::kFrame;
      } else {
        frame.kind = ReceivedFrame::Kind::kDropped;
        frame.loss = LossReason::kBufferFull;
        frame.detail = "the RAM ring buffer was full";
      }
    }
    arv_stream_push_buffer(stream_, buffer);
    return frame;
  }

  std::optional<double> temperature_c() override {
    if (!has_temperature_ || control_lost_) return std::nullopt;
    GErrorHolder error;
    const double value = arv_camera_get_float(camera_, "DeviceTemperature", error.out());
    if (error) return std::nullopt;
    return value;
  }

  SourceCounters counters() const override {
    SourceCounters counters;
    if (!stream_) return counters;
    guint64 completed = 0, failed = 0, underruns = 0;
    arv_stream_get_statistics(stream_, &completed, &failed, &underruns);
    counters.completed = completed - base_completed_;
    counters.failed = failed - base_failed_;
    counters.underruns = underruns - base_underruns_;
    return counters;
  }

 private:
  static void on_control_lost(ArvDevice*, gpointer self) {
    static_cast<AravisCamera*>(self)->control_lost_ = true;
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(ErrorCode::kInvalidArgument, "camera " + info_.id + ": " + what);
  }
  void check(const GErrorHolder& error, const std::string& what) const {
    if (error) fail("cannot set " + what + ": " + error.message());
  }
  void require_in(double value, double low, double high, const char* parameter, const char* unit) const {
    if (!(value >= low && value <= high)) {
      fail(fmt::format("{} {} is outside what it supports: {} to {} {}", parameter, value, low, high, unit));
    }
  }

  void set_pixel_format(const std::string& name) {
    GErrorHolder error;
    guint count = 0;
    const char** formats = arv_camera_dup_available_pixel_formats_as_strings(camera_, &count, error.out());
    const std::vector<std::string> available = take_strings(formats, count);
    std::vector<std::string> usable;
    for (const std::string& format : available) {
      if (find_pixel_format(format)) usable.push_back(format);
    }
    if (!find_pixel_format(name) || std::find(available.begin(), available.end(), name) == available.end()) {
      fail(
          fmt::format("--pixel-format {} is not supported; the camera offers {}, of which the recorder "
                      "stores {}",
                      name, fmt::join(available, ", "),
                      usable.empty() ? "none" : fmt::to_string(fmt::join(usable, ", "))));
    }
    arv_camera_set_pixel_format_from_string(camera_, name.c_str(), error.out());
    check(error, "pixel format " + name);
  }

  void set_region(const Region& region) {
    GErrorHolder error;
    gint sensor_width = 0, sensor_height = 0, wmin = 0, wmax = 0, hmin = 0, hmax = 0;
    arv_camera_get_sensor_size(camera_, &sensor_width, &sensor_height, error.out());
    // Offsets first to zero so that the full width and height bounds are offered.
    arv_camera_set_region(camera_, 0, 0, region.width, region.height, error.out());
    arv_camera_get_width_bounds(camera_, &wmin, &wmax, error.out());
    arv_camera_get_height_bounds(camera_, &hmin, &hmax, error.out());
    const gint wstep = std::max(1, arv_camera_get_width_increment(camera_, error.out()));
    const gint hstep = std::max(1, arv_camera_get_height_increment(camera_, error.out()));
    const bool fits = region.x >= 0 && region.y >= 0 && region.width >= wmin && region.height >= hmin &&
                      region.x + region.width <= sensor_width && region.y + region.height <= sensor_height &&
                      region.width % wstep == 0 && region.height % hstep == 0;
    if (!fits) {
      fail(
          fmt::format("--region {},{},{},{} is not supported: the sensor is {} x {}, width {} to {} in steps "
                      "of {}, height {} to {} in steps of {}",
                      region.x, region.y, region.width, region.height, sensor_width, sensor_height, wmin,
                      wmax, wstep, hmin, hmax, hstep));
    }
    arv_camera_set_region(camera_, region.x, region.y, region.width, region.height, error.out());
    check(error, fmt::format("region {},{},{},{}", region.x, region.y, region.width, region.height));
  }

  void set_trigger(const CameraSettings& settings) {
    GErrorHolder error;
    if (settings.trigger == TriggerMode::kFreeRun) {
      arv_camera_clear_triggers(camera_, error.out());
      return;
    }
    const std::string source =
        settings.trigger == TriggerMode::kSoftware ? "Software" : settings.trigger_line;
    guint count = 0;
    const char** names = arv_camera_dup_available_trigger_sources(camera_, &count, error.out());
    const std::vector<std::string> sources = take_strings(names, count);
    if (std::find(sources.begin(), sources.end(), source) == sources.end()) {
      fail(fmt::format("--trigger {}: trigger source {} is not available; it offers {}",
                       trigger_mode_name(settings.trigger), source,
                       sources.empty() ? "none" : fmt::to_string(fmt::join(sources, ", "))));
    }
    arv_camera_set_trigger(camera_, source.c_str(), error.out());
    check(error, "trigger source " + source);
    trigger_source_ = source;
  }

  CameraState read_state(TriggerMode trigger) {
    GErrorHolder error;
    CameraState state;
    gint x = 0, y = 0, width = 0, height = 0;
    arv_camera_get_region(camera_, &x, &y, &width, &height, error.out());
    check(error, "region (reading it back)");
    state.format.region = {x, y, width, height};
    state.format.pixel_format = or_empty(arv_camera_get_pixel_format_as_string(camera_, error.out()));
    const PixelFormatInfo* format = find_pixel_format(state.format.pixel_format);
    if (!format) {
      fail(
          fmt::format("its pixel format {} is not one the recorder stores ({}); choose one with "
                      "--pixel-format",
                      state.format.pixel_format, fmt::join(recordable_pixel_formats(), ", ")));
    }
    state.format.bits_per_pixel = format->bits_per_pixel;
    state.format.significant_bits = format->significant_bits;
    state.format.frame_bytes = std::size_t(width) * height * format->bits_per_pixel / 8;
    if (arv_camera_is_exposure_time_available(camera_, error.out())) {
      state.exposure_us = arv_camera_get_exposure_time(camera_, error.out());
    }
    if (arv_camera_is_gain_available(camera_, error.out()))
      state.gain = arv_camera_get_gain(camera_, error.out());
    if (arv_camera_is_frame_rate_available(camera_, error.out())) {
      state.frame_rate_hz = arv_camera_get_frame_rate(camera_, error.out());
    }
    state.trigger = trigger;
    state.trigger_source = trigger == TriggerMode::kFreeRun ? "" : trigger_source_;
    state_ = state;
    return state;
  }

  ArvCamera* camera_;
  ArvDevice* owned_device_;
  CameraInfo info_;
  AravisOptions options_;
  ArvStream* stream_ = nullptr;
  gulong control_lost_handler_ = 0;
  std::atomic<bool> control_lost_{false};
  bool acquiring_ = false;
  bool has_temperature_ = false;
  std::string trigger_source_;
  CameraState state_;
  guint64 base_completed_ = 0, base_failed_ = 0, base_underruns_ = 0;
};

}  // namespace

const std::vector<std::string>& recordable_pixel_formats() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const PixelFormatInfo& info : pixel_format_table())
      out.emplace_back(info.name);
    return out;
  }();
  return names;
}

std::vector<CameraInfo> list_cameras(const AravisOptions& options) {
  std::lock_guard<std::mutex> lock(aravis_system_mutex());
  return list_locked(options);
}

std::unique_ptr<CameraSource> open_aravis_camera(const std::string& id, const AravisOptions& options) {
  std::lock_guard<std::mutex> lock(aravis_system_mutex());
  GErrorHolder error;
  if (id.rfind(kFakePrefix, 0) == 0) {
    // An in-process simulated camera with its own serial number.
    const std::string serial = id.substr(std::string(kFakePrefix).size());
    if (serial.empty()) throw Error(ErrorCode::kInvalidArgument, "camera " + id + ": expected fake:SERIAL");
    ArvDevice* device = arv_fake_device_new(serial.c_str(), error.out());
    if (!device) throw Error(ErrorCode::kInvalidArgument, "camera " + id + ": " + error.message());
    ArvCamera* camera = arv_camera_new_with_device(device, error.out());
    if (!camera) {
      g_object_unref(device);
      throw Error(ErrorCode::kInvalidArgument, "camera " + id + ": " + error.message());
    }
    CameraInfo info{id, "Aravis", "Fake", serial, "in-process", "Fake"};
    return std::make_unique<AravisCamera>(camera, device, info, options);
  }

  const std::vector<CameraInfo> cameras = list_locked(options);
  const CameraInfo* match = nullptr;
  for (const CameraInfo& camera : cameras) {
    if (camera.id == id || camera.serial == id || camera.address == id) {
      if (match) {
        throw Error(ErrorCode::kInvalidArgument,
                    "camera " + id + " is ambiguous: it names both " + match->id + " and " + camera.id);
      }
      match = &camera;
    }
  }
  CameraInfo info;
  std::string open_name = id;
  if (match) {
    info = *match;
    open_name = match->id;
  } else {
    // Not discovered: Aravis still connects to a GigE Vision camera by its IP address.
    GInetAddress* address = g_inet_address_new_from_string(id.c_str());
    const bool is_address = address != nullptr;
    if (address) g_object_unref(address);
    if (!is_address) {
      throw Error(ErrorCode::kInvalidArgument, "unknown camera " + id +
                                                   " (expected an id, serial number or "
                                                   "address); " +
                                                   describe(cameras));
    }
    info.id = id;
    info.address = id;
    info.protocol = "GigEVision";
  }
  ArvCamera* camera = arv_camera_new(open_name.c_str(), error.out());
  if (!camera) {
    throw Error(ErrorCode::kInvalidArgument,
                "cannot open camera " + id + ": " + error.message() + "; " + describe(cameras));
  }
  if (!match) {
    info.vendor = or_empty(arv_camera_get_vendor_name(camera, error.out()));
    info.model = or_empty(arv_camera_get_model_name(camera, error.out()));
    info.serial = or_empty(arv_camera_get_device_serial_number(camera, error.out()));
  }
  return std::make_unique<AravisCamera>(camera, nullptr, info, options);
}

}  // namespace perfuse::capture
