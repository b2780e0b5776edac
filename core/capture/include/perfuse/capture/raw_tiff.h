// perfuse/capture/raw_tiff.h — raw camera frames as 16-bit TIFF, written straight from the payload.
//
// A recorded frame is a baseline TIFF any reader opens (OpenImageIO, libtiff, perfuse::image::read_map):
// little-endian, one strip, uncompressed, one 16-bit unsigned channel (BlackIsZero). Samples are the
// sensor's data numbers as the camera delivered them — not rescaled: a 12-bit camera's white is 4095
// (read_map, which divides by 65535, gives 4095 / 65535). 8-bit formats are widened to 16 bits, values
// unchanged. Bayer mosaics stay mosaics (the pattern is in the manifest and in the description), so dark
// frames can be subtracted before demosaicing (docs/science.md §2.3). The ImageDescription tag holds one line
// of JSON with the frame's metadata (camera, frame id, timestamps, exposure, gain, temperature).
//
// This writer, rather than image::write_map, because a Map is float: converting 5 Mpixel frames to float
// and back costs more CPU per frame than a two-core recorder can spare at 60 frames a second.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "perfuse/capture/camera_source.h"

namespace perfuse::capture {

// Writes `pixels` (format.frame_bytes, laid out as the camera delivered them) to `path` atomically.
// Returns the bytes of the file. Throws Error(kFileWrite) naming the file (disk full, unwritable folder)
// and Error(kInvalidArgument) for a format that is not 8 or 16 bits per pixel.
std::uint64_t write_raw_tiff(const std::filesystem::path& path, const FrameFormat& format,
                             const std::uint8_t* pixels, const std::string& description);

// The size write_raw_tiff gives a frame of this format with a description of `description_bytes`.
std::uint64_t raw_tiff_bytes(const FrameFormat& format, std::size_t description_bytes);

}  // namespace perfuse::capture
