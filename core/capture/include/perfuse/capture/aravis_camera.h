// perfuse/capture/aravis_camera.h — GigE Vision and USB3 Vision cameras through Aravis 0.8.
//
// Cameras are opened by any of: the Aravis device id ("Basler-21234567"), the serial number, the
// physical address (IP address for GigE Vision), or "fake:SERIAL" — an in-process Aravis simulated
// camera (ArvFakeDevice) with that serial, for tests and dry runs without hardware. The Aravis "Fake"
// interface ("Fake_1") is listed and opened too when enable_fake_interface is set.
//
// Errors: an unknown camera throws Error(kInvalidArgument) naming it and listing the cameras found; a
// setting the camera does not support throws naming the camera, the parameter and what it supports.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "perfuse/capture/camera_source.h"

namespace perfuse::capture {

struct AravisOptions {
  bool enable_fake_interface = false;  // list and open Aravis' "Fake" interface camera (Fake_1)
  int stream_buffers = 16;             // Aravis stream buffer pool per camera
  // GigE Vision: receive with plain sockets instead of the packet socket (loopback has none).
  bool disable_packet_socket = false;
};

// The cameras Aravis finds now (network discovery takes about a second).
std::vector<CameraInfo> list_cameras(const AravisOptions& options = {});

// Opens one camera by id, serial, address or "fake:SERIAL".
std::unique_ptr<CameraSource> open_aravis_camera(const std::string& id, const AravisOptions& options = {});

// Pixel formats the recorder stores (unpacked 8- and 16-bit containers): Mono8/10/12/14/16 and
// Bayer{RG,GR,GB,BG}{8,10,12,16}.
const std::vector<std::string>& recordable_pixel_formats();

}  // namespace perfuse::capture
