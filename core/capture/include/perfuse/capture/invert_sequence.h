// perfuse/capture/invert_sequence.h — the chromophore inversion (docs/science.md §3) of one photo or a
// sequence of photos into files, end to end: what `perfuse invert` runs, and what a host or the farm
// calls to do the same without the CLI.
//
// Per frame it writes, into out_dir, melanin, haemoglobin, shading and confidence as EXR (each map's pixel
// type and compression: perfuse/capture/inversion_outputs.h) and, with previews, the four PNG previews with
// their keys. One photo writes melanin.exr, …; a photo path with a frame pattern (`####`, `%04d`, `$F4`:
// perfuse/base/sequence.h) and a frame list writes melanin.0001.exr, … (at least four digits). Existing
// outputs follow the output policy (refused, overwritten, or kept frame by frame). The dense inverse is
// built once; in a sequence the next frame is read and inverted while this frame's files are written.
//
// Errors: bad options, a LUT that is not a skin table or was built for another camera or light than the
// one given, a missing photo (one photo): perfuse::Error naming the file or option, before anything is
// written. In a sequence a frame that fails (a missing or unreadable photo, a mask of the wrong size) is
// that frame's failure: the others are still written and the result lists it (throw_if_failed).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "perfuse/base/progress.h"
#include "perfuse/base/sequence.h"
#include "perfuse/capture/skin_inversion.h"

namespace perfuse::capture {

struct InvertSequenceOptions {
  std::string photo;   // one photo (TIFF, EXR, …), or a path with a frame pattern
  std::string frames;  // the frame list for a pattern ("1-150", "1-150x2", "1,3,5-9"); empty for one photo
  std::string lut;     // skin table EXR (`perfuse lut build`)
  std::filesystem::path out_dir;        // made when missing
  std::string method = "mesh";          // mesh, natural, nearest or bilinear
  std::string normalise = "spherical";  // spherical or cotton
  int grid = 1024;                      // dense inverse nodes per side; 0: every pixel solved exactly
  std::string mask;           // skin mask (one channel, skin > 0.5) of the photo's size; empty: none
  std::string shading;        // known shading map for the fold choice; empty: none
  bool resolve_folds = true;  // false: the dominant sheet's answer at a fold (no continuity)
  double dark_level = 0.002;
  std::optional<double> saturation_level;  // unset: invert_photo's default for the photo's pixel type
  bool assume_linear = false;              // take 8-bit photos as linear (no sRGB decoding)
  // The photo's calibration, checked against the LUT's (camera: same file, contents or curves up to
  // scale; light: same name or file). Empty: not checked.
  std::string camera, light;
  std::string compression;  // EXR compression of every map (lossless); empty: per map
  // PNG previews; unset: written for one photo, not in a sequence.
  std::optional<bool> previews;
  OutputPolicy output;
  // Progress bars for the long steps (building the inverse, inverting a photo), made by the caller;
  // empty: none.
  std::function<std::unique_ptr<Progress>(const std::string& label, std::int64_t total)> progress;
  // Warnings (an 8-bit photo, a LUT that records no camera or light), one line each, without a prefix.
  std::function<void(const std::string& warning)> warn;
};

// One frame of the run (one photo: frame 0).
struct InvertedFrame {
  int frame = 0;
  std::string photo;              // this frame's photo
  std::filesystem::path melanin;  // its melanin map (the other outputs lie beside it)
  FrameStatus status = FrameStatus::kWritten;
  std::string message;        // why it failed
  int width = 0, height = 0;  // the photo's size (written frames)
  InversionCounts counts;     // (written frames)
  // Wall time of each step: `inverse` is the one build for the whole run; `write` is the EXRs and the
  // previews, written side by side.
  double inverse_seconds = 0, read_seconds = 0, invert_seconds = 0, write_seconds = 0;
};

struct InvertSequenceResult {
  bool sequence = false;       // the photo held a frame pattern
  bool nothing_to_do = false;  // every frame's outputs existed and were kept (the inverse was not built)
  std::vector<InvertedFrame> frames;  // every frame, in order, written, skipped or failed
  SequenceReport report;

  // When a frame failed: one photo, its own Error as it was; a sequence, SequenceReport::throw_if_failed.
  void throw_if_failed() const;
};

// Called after each frame with its result, how many frames are done and of how many.
using InvertedFrameCallback =
    std::function<void(const InvertedFrame& frame, std::size_t done, std::size_t total)>;

// Runs the inversion described by `options` (see the top of this file).
InvertSequenceResult invert_sequence(const InvertSequenceOptions& options,
                                     const InvertedFrameCallback& on_frame = {});

}  // namespace perfuse::capture
