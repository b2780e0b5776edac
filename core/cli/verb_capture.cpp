// perfuse capture list | record | dark — the capture technician's recorder (docs/capture_recorder.md).
//
//   perfuse capture list [--json]
//   perfuse capture record --camera ID [--camera ID ...] (--frames N | --seconds S) --out-dir D
//       [--fps 15] [--trigger software|free|line1] [--region x,y,w,h] [--pixel-format F]
//       [--exposure US] [--gain G] [--buffer 2G] [--writers 2] [--json]
//   perfuse capture dark --camera ID --frames N --out-dir D [--fps 1] [--exposure US] [--gain G]
//
// SIGINT / SIGTERM stop a recording cleanly: what is in RAM is written and the manifest is written.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/version.h"
#include "perfuse/capture/aravis_camera.h"
#include "perfuse/capture/recorder.h"
#include "verbs.h"

namespace perfuse::cli {

namespace {

using namespace perfuse::capture;

std::atomic<bool> stop_signal{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the stop flag is set from a signal handler");

extern "C" void on_stop_signal(int) {
  stop_signal.store(true);
}

// Installs the SIGINT / SIGTERM handlers for the life of a recording.
class StopSignals {
 public:
  StopSignals() {
    stop_signal = false;
    struct sigaction action {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

struct CaptureOptions {
  // shared
  bool json = false;
  bool fake_interface = false;
  bool no_packet_socket = false;
  // record / dark
  std::vector<std::string> cameras;
  double fps = 15.0;
  std::int64_t frames = 0;
  double seconds = 0.0;
  std::string trigger = "software";
  std::string region;
  std::string pixel_format;
  double exposure_us = 0.0;
  double gain = -1e300;
  std::string buffer = "2G";
  int writers = 2;
  double camera_timeout_s = 0.0;
  std::string out_dir;
};

Region parse_region(const std::string& text) {
  Region region;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d,%d,%d,%d%c", &region.x, &region.y, &region.width, &region.height,
                  &tail) != 4 ||
      region.width <= 0 || region.height <= 0 || region.x < 0 || region.y < 0) {
    throw Error(ErrorCode::kInvalidArgument,
                "--region " + text + ": expected x,y,width,height in pixels (for example 0,0,2448,2050)");
  }
  return region;
}

CameraSettings parse_settings(const CaptureOptions& options, bool dark) {
  CameraSettings settings;
  if (!options.region.empty()) settings.region = parse_region(options.region);
  settings.pixel_format = options.pixel_format;
  if (options.exposure_us > 0) settings.exposure_us = options.exposure_us;
  if (options.gain > -1e299) settings.gain = options.gain;
  std::string trigger = options.trigger;
  std::transform(trigger.begin(), trigger.end(), trigger.begin(),
                 [](unsigned char ch) { return std::tolower(ch); });
  if (dark || trigger == "free") {
    settings.trigger = TriggerMode::kFreeRun;
  } else if (trigger == "software") {
    settings.trigger = TriggerMode::kSoftware;
  } else if (trigger.rfind("line", 0) == 0 && trigger.size() > 4 &&
             trigger.find_first_not_of("0123456789", 4) == std::string::npos) {
    settings.trigger = TriggerMode::kLine;
    settings.trigger_line = "Line" + trigger.substr(4);
  } else {
    throw Error(ErrorCode::kInvalidArgument,
                "--trigger " + options.trigger + ": expected software, free or lineN (line0, line1, ...)");
  }
  settings.frame_rate_hz = options.fps;
  return settings;
}

AravisOptions aravis_options(const CaptureOptions& options) {
  AravisOptions aravis;
  aravis.enable_fake_interface = options.fake_interface;
  aravis.disable_packet_socket = options.no_packet_socket;
  return aravis;
}

void run_list(const CaptureOptions& options) {
  const std::vector<CameraInfo> cameras = list_cameras(aravis_options(options));
  if (options.json) {
    nlohmann::json out = nlohmann::json::array();
    for (const CameraInfo& c : cameras) {
      out.push_back({{"id", c.id},
                     {"vendor", c.vendor},
                     {"model", c.model},
                     {"serial", c.serial},
                     {"address", c.address},
                     {"protocol", c.protocol}});
    }
    std::cout << out.dump(2) << "\n";
    return;
  }
  if (cameras.empty()) {
    std::cout
        << "no camera found (GigE Vision cameras must be on a reachable subnet; USB3 Vision cameras need "
           "udev permissions)\n";
    return;
  }
  for (const CameraInfo& c : cameras) {
    std::cout << fmt::format("{}  {} {}  serial {}  {}  {}\n", c.id, c.vendor, c.model, c.serial, c.address,
                             c.protocol);
  }
}

// The live status line: redrawn in place on a terminal, one line every 5 s otherwise.
std::function<void(const RecorderStatus&)> status_printer() {
  if (Progress::quiet()) return {};
  const bool terminal = ::isatty(2);
  auto calls = std::make_shared<int>(0);
  return [terminal, calls](const RecorderStatus& status) {
    const std::string line = format_status_line(status);
    if (terminal) {
      std::fprintf(stderr, "\r%s\x1b[K", line.c_str());
    } else if ((*calls)++ % 10 == 0) {
      std::fprintf(stderr, "%s\n", line.c_str());
    }
    std::fflush(stderr);
  };
}

// A sidecar for `perfuse dark fit`: one line per written frame, image and temperature.
void write_dark_series(const RecordingResult& result, const std::filesystem::path& out_dir) {
  const std::filesystem::path path = out_dir / "dark_series.csv";
  write_atomically(path, [&](const std::filesystem::path& temporary) {
    std::ofstream out(temporary);
    out << "camera,image,temperature_c,exposure_us,gain\n";
    for (const CameraReport& camera : result.cameras) {
      for (const FrameRecord& frame : camera.frames) {
        if (!frame.written) continue;
        out << camera.name << ',' << frame.image << ','
            << (frame.temperature_c ? fmt::format("{}", *frame.temperature_c) : "") << ','
            << fmt::format("{}", frame.exposure_us) << ',' << fmt::format("{}", frame.gain) << '\n';
      }
    }
    out.close();
    if (!out) throw Error(ErrorCode::kFileWrite, "cannot write " + path.string());
  });
}

void report(const RecordingResult& result, const CaptureOptions& options) {
  if (options.json) {
    std::ifstream in(result.manifest);
    const nlohmann::json manifest = nlohmann::json::parse(in);
    nlohmann::json out = {{"manifest", result.manifest.string()}, {"summary", manifest["summary"]}};
    out["cameras"] = nlohmann::json::array();
    for (const auto& camera : manifest["cameras"]) {
      out["cameras"].push_back({{"name", camera["name"]},
                                {"frames_written", camera["frames_written"]},
                                {"frames_lost", camera["frames_lost"]},
                                {"lost_by_reason", camera["lost_by_reason"]},
                                {"error", camera["error"]}});
    }
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << result.summary() << "manifest: " << result.manifest.string() << "\n";
  }
  if (result.complete()) return;
  std::uint64_t lost = 0;
  std::string failures;
  for (const CameraReport& camera : result.cameras) {
    lost += camera.lost;
    if (!camera.error.empty()) failures += fmt::format("; camera {} failed: {}", camera.name, camera.error);
  }
  if (!result.write_error.empty()) failures += "; " + result.write_error;
  throw Error(result.write_error.empty() ? ErrorCode::kFileRead : ErrorCode::kFileWrite,
              fmt::format("recording incomplete: {} frame{} lost{} (every loss is listed in {})", lost,
                          lost == 1 ? "" : "s", failures, result.manifest.string()));
}

void run_record(const CaptureOptions& options, bool dark) {
  const CameraSettings settings = parse_settings(options, dark);
  RecorderOptions recorder;
  recorder.out_dir = options.out_dir;
  recorder.kind = dark ? "dark" : "record";
  recorder.fps = options.fps;
  if (options.frames > 0) recorder.frames = options.frames;
  if (options.seconds > 0) recorder.seconds = options.seconds;
  recorder.buffer_bytes = parse_byte_size(options.buffer, "--buffer");
  recorder.writer_threads = options.writers;
  recorder.camera_timeout = std::chrono::milliseconds(std::int64_t(options.camera_timeout_s * 1000));
  recorder.tool_version = std::string("perfuse ") + version_string();
  recorder.on_status = status_printer();

  std::vector<RecorderCamera> cameras;
  for (std::size_t i = 0; i < options.cameras.size(); ++i) {
    const std::string& id = options.cameras[i];
    if (std::count(options.cameras.begin(), options.cameras.end(), id) > 1) {
      throw Error(ErrorCode::kInvalidArgument,
                  "--camera " + id + " is given twice; expected distinct cameras");
    }
  }
  for (const std::string& id : options.cameras) {
    cameras.push_back({open_aravis_camera(id, aravis_options(options)), settings, ""});
  }

  StopSignals signals;
  recorder.stop_requested = &stop_signal;
  const RecordingResult result = record(std::move(cameras), recorder, [](const std::string& warning) {
    std::fprintf(stderr, "perfuse: warning: %s\n", warning.c_str());
  });
  if (recorder.on_status && ::isatty(2)) std::fprintf(stderr, "\n");
  if (dark) write_dark_series(result, options.out_dir);
  report(result, options);
}

void add_camera_options(CLI::App* verb, CaptureOptions& options) {
  verb->add_flag("--fake-interface", options.fake_interface, "Also find Aravis' simulated camera Fake_1");
  verb->add_flag("--no-packet-socket", options.no_packet_socket,
                 "GigE Vision: receive with plain sockets (needed on loopback)");
}

void add_recording_options(CLI::App* verb, CaptureOptions& options, bool dark) {
  verb->add_option("--camera", options.cameras, "Camera id, serial, address or fake:SERIAL (repeat for more)")
      ->required();
  verb->add_option("--out-dir", options.out_dir, "Session folder (created if missing)")->required();
  verb->add_option("--exposure", options.exposure_us, "Exposure time in µs (default: the camera's)");
  verb->add_option("--gain", options.gain, "Gain in the camera's unit, usually dB (default: the camera's)");
  verb->add_option("--pixel-format", options.pixel_format, "Mono8..Mono16, Bayer{RG,GR,GB,BG}{8,10,12,16}");
  verb->add_option("--region", options.region, "Sensor region x,y,width,height");
  verb->add_option("--buffer", options.buffer, "RAM ring buffer size (8G, 512M, ...)")->capture_default_str();
  verb->add_option("--writers", options.writers, "Writer threads")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  verb->add_option("--camera-timeout", options.camera_timeout_s,
                   "Seconds without a frame before a camera counts as failed (default: max(2 s, 5 frames))");
  verb->add_flag("--json", options.json, "Machine-readable summary");
  add_camera_options(verb, options);
  if (dark) {
    options.fps = 1.0;
    verb->add_option("--fps", options.fps, "Frames per second of the series")->capture_default_str();
    verb->add_option("--frames", options.frames, "Dark frames to take")
        ->required()
        ->check(CLI::PositiveNumber);
  } else {
    verb->add_option("--fps", options.fps, "Frames per second")->capture_default_str();
    auto* frames =
        verb->add_option("--frames", options.frames, "Frames per camera")->check(CLI::PositiveNumber);
    auto* seconds = verb->add_option("--seconds", options.seconds, "Duration")->check(CLI::PositiveNumber);
    frames->excludes(seconds);
    verb->add_option("--trigger", options.trigger, "software, free or lineN (hardware line)")
        ->capture_default_str();
  }
}

Run add_capture(CLI::App& app) {
  auto list_options = std::make_shared<CaptureOptions>();
  auto record_options = std::make_shared<CaptureOptions>();
  auto dark_options = std::make_shared<CaptureOptions>();
  CLI::App* capture = app.add_subcommand("capture", "Record from GigE Vision / USB3 Vision cameras (Aravis)");
  capture->require_subcommand(1);
  CLI::App* list = capture->add_subcommand("list", "The cameras found");
  list->add_flag("--json", list_options->json, "Machine-readable output");
  add_camera_options(list, *list_options);
  CLI::App* record_verb =
      capture->add_subcommand("record", "Record a synchronised take from one or more cameras");
  add_recording_options(record_verb, *record_options, false);
  record_verb->callback([record_verb] {
    if (record_verb->count("--frames") == 0 && record_verb->count("--seconds") == 0) {
      throw CLI::RequiredError("--frames N or --seconds S");
    }
  });
  CLI::App* dark = capture->add_subcommand("dark", "Record a lens-cap dark series with sensor temperatures");
  add_recording_options(dark, *dark_options, true);
  return [=] {
    if (list->parsed()) run_list(*list_options);
    if (record_verb->parsed()) run_record(*record_options, false);
    if (dark->parsed()) run_record(*dark_options, true);
  };
}

const VerbRegistration registration("capture", 60, add_capture);

}  // namespace

}  // namespace perfuse::cli
