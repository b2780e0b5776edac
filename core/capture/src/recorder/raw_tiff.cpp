#include "perfuse/capture/raw_tiff.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/version.h"

namespace perfuse::capture {

namespace {

// TIFF field types.
constexpr std::uint16_t kShort = 3, kLong = 4, kAscii = 2;
constexpr int kEntries = 13;
constexpr std::size_t kIfdOffset = 8;
constexpr std::size_t kIfdBytes = 2 + kEntries * 12 + 4;

std::string software_tag() {
  return std::string("perfuse ") + version_string() + " capture recorder";
}

void put16(std::vector<std::uint8_t>& out, std::size_t at, std::uint16_t value) {
  out[at] = value & 0xff;
  out[at + 1] = value >> 8;
}
void put32(std::vector<std::uint8_t>& out, std::size_t at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i)
    out[at + i] = (value >> (8 * i)) & 0xff;
}

// The layout of the file: header, IFD, the two strings, then the pixels at an even offset.
struct Layout {
  std::size_t description_at, software_at, pixels_at, pixel_bytes;
};

Layout layout_for(const FrameFormat& format, std::size_t description_bytes, std::size_t software_bytes) {
  Layout layout;
  layout.description_at = kIfdOffset + kIfdBytes;
  layout.software_at = layout.description_at + description_bytes + 1;
  layout.pixels_at = layout.software_at + software_bytes + 1;
  layout.pixels_at += layout.pixels_at % 2;
  layout.pixel_bytes = std::size_t(format.region.width) * format.region.height * 2;
  return layout;
}

void check_format(const FrameFormat& format) {
  if (format.bits_per_pixel != 8 && format.bits_per_pixel != 16) {
    throw Error(ErrorCode::kInvalidArgument, "raw TIFF: pixel format " + format.pixel_format + " has " +
                                                 std::to_string(format.bits_per_pixel) +
                                                 " bits per pixel, expected an unpacked 8- or 16-bit format");
  }
  if (format.region.width <= 0 || format.region.height <= 0 ||
      format.frame_bytes !=
          std::size_t(format.region.width) * format.region.height * format.bits_per_pixel / 8) {
    throw Error(ErrorCode::kInvalidArgument, "raw TIFF: frame of " + std::to_string(format.frame_bytes) +
                                                 " bytes does not match its region " +
                                                 std::to_string(format.region.width) + " x " +
                                                 std::to_string(format.region.height));
  }
}

void write_all(int fd, const std::uint8_t* data, std::size_t bytes, const std::filesystem::path& path) {
  while (bytes > 0) {
    const ssize_t done = ::write(fd, data, std::min<std::size_t>(bytes, std::size_t(1) << 30));
    if (done < 0 && errno == EINTR) continue;
    if (done <= 0) {
      const int error = done < 0 ? errno : ENOSPC;
      throw Error(ErrorCode::kFileWrite, "cannot write frame " + path.string() + ": " + std::strerror(error));
    }
    data += done;
    bytes -= std::size_t(done);
  }
}

}  // namespace

std::uint64_t raw_tiff_bytes(const FrameFormat& format, std::size_t description_bytes) {
  const Layout layout = layout_for(format, description_bytes, software_tag().size());
  return layout.pixels_at + layout.pixel_bytes;
}

std::uint64_t write_raw_tiff(const std::filesystem::path& path, const FrameFormat& format,
                             const std::uint8_t* pixels, const std::string& description) {
  check_format(format);
  const std::string software = software_tag();
  const Layout layout = layout_for(format, description.size(), software.size());

  // Header and IFD (tags in ascending order, as TIFF requires).
  std::vector<std::uint8_t> head(layout.pixels_at, 0);
  head[0] = 'I';
  head[1] = 'I';
  put16(head, 2, 42);
  put32(head, 4, kIfdOffset);
  put16(head, kIfdOffset, kEntries);
  std::size_t entry = kIfdOffset + 2;
  auto tag = [&](std::uint16_t id, std::uint16_t type, std::uint32_t count, std::uint32_t value) {
    put16(head, entry, id);
    put16(head, entry + 2, type);
    put32(head, entry + 4, count);
    if (type == kShort && count == 1) {
      put16(head, entry + 8, std::uint16_t(value));
    } else {
      put32(head, entry + 8, value);
    }
    entry += 12;
  };
  const auto width = std::uint32_t(format.region.width), height = std::uint32_t(format.region.height);
  tag(256, kLong, 1, width);   // ImageWidth
  tag(257, kLong, 1, height);  // ImageLength
  tag(258, kShort, 1, 16);     // BitsPerSample
  tag(259, kShort, 1, 1);      // Compression: none
  tag(262, kShort, 1, 1);      // Photometric: BlackIsZero
  tag(270, kAscii, std::uint32_t(description.size() + 1), std::uint32_t(layout.description_at));
  tag(273, kLong, 1, std::uint32_t(layout.pixels_at));    // StripOffsets
  tag(277, kShort, 1, 1);                                 // SamplesPerPixel
  tag(278, kLong, 1, height);                             // RowsPerStrip
  tag(279, kLong, 1, std::uint32_t(layout.pixel_bytes));  // StripByteCounts
  tag(284, kShort, 1, 1);                                 // PlanarConfiguration
  tag(305, kAscii, std::uint32_t(software.size() + 1), std::uint32_t(layout.software_at));
  tag(339, kShort, 1, 1);  // SampleFormat: unsigned
  put32(head, entry, 0);   // no next IFD
  std::memcpy(head.data() + layout.description_at, description.data(), description.size());
  std::memcpy(head.data() + layout.software_at, software.data(), software.size());

  write_atomically(path, [&](const std::filesystem::path& temporary) {
    const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw Error(ErrorCode::kFileWrite,
                  "cannot create frame " + path.string() + ": " + std::strerror(errno));
    }
    try {
      write_all(fd, head.data(), head.size(), path);
      if (format.bits_per_pixel == 16) {
        write_all(fd, pixels, layout.pixel_bytes, path);
      } else {
        // 8-bit samples widened to 16 bits, values unchanged, a row block at a time.
        std::vector<std::uint8_t> wide(std::size_t(width) * 2 * 64);
        for (std::uint32_t y = 0; y < height; y += 64) {
          const std::uint32_t rows = std::min<std::uint32_t>(64, height - y);
          const std::uint8_t* source = pixels + std::size_t(y) * width;
          for (std::size_t i = 0; i < std::size_t(rows) * width; ++i) {
            wide[2 * i] = source[i];
            wide[2 * i + 1] = 0;
          }
          write_all(fd, wide.data(), std::size_t(rows) * width * 2, path);
        }
      }
    } catch (...) {
      ::close(fd);
      throw;
    }
    if (::close(fd) != 0) {
      throw Error(ErrorCode::kFileWrite, "cannot write frame " + path.string() + ": " + std::strerror(errno));
    }
  });
  return layout.pixels_at + layout.pixel_bytes;
}

}  // namespace perfuse::capture
