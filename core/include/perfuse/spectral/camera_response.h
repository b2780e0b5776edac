// perfuse/spectral/camera_response.h — the three channel curves of a camera on a wavelength grid, and
// the pixel values they give (docs/science.md §2, Eq 3.6).
#pragma once

#include <array>
#include <filesystem>
#include <string>

#include "perfuse/spectral/spectrum.h"

namespace perfuse::spectral {

struct CameraResponse {
  std::array<Spectrum, 3> curves;  // R, G, B on one grid (relative sensitivity, or camera × light)
  std::string origin;              // file path, for metadata and messages
  std::string resampling_note;     // "" when the file was on the grid already
};

// The "format" of the camera.json that `perfuse calibrate` writes (docs/calibration.md).
constexpr const char* kCameraJsonFormat = "perfuse camera 1";

// Reads a camera and resamples it onto `grid` linearly: either CSV `wavelength_nm,R,G,B` ('#' comment
// lines allowed; the format of ../shared/data/cameras), or, for a name ending in .json, the camera.json
// of `perfuse calibrate` (format kCameraJsonFormat: "wavelengths_nm" and "curves" {R, G, B}; the curves
// there are camera × calibration light). Throws Error naming the file when it is missing, malformed,
// has negative or NaN values, lacks a column or curve, or does not cover the grid.
CameraResponse read_camera_response(const std::filesystem::path& path, const WavelengthGrid& grid);

// F_c = camera_c · light (the combined filter × light curve of Eq 3.6). Grids must match.
CameraResponse combined_with_light(const CameraResponse& camera, const Spectrum& light);

// P_c = Σ R(λ) F_c(λ) Δλ for c = R, G, B (Eq 3.6, before quantisation).
std::array<double, 3> camera_rgb(const Spectrum& reflectance, const CameraResponse& filters);

}  // namespace perfuse::spectral
