// perfuse/capture/camera_prior.h — a Gaussian prior on camera × light curves learned from measured cameras
// (docs/calibration.md, "A prior learned from measured cameras", issue 23).
//
// The ColorChecker 24 observes 15 of the 31 directions of a 400:700:10 curve, and twelve of those only
// weakly (singular values 0.001–0.1 of the largest), so under 8-bit or JPEG rounding the prior decides
// them. A smoothness prior decides them alike for every camera; one learned from measured curves knows
// what real colour filters do there. The curves are read at run time (they may not be carried in the
// repository): calibrate_camera uses the prior for a channel only where its evidence beats the
// smoothness prior's.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "perfuse/spectral/camera_response.h"

namespace perfuse::capture {

// Per channel c (R, G, B): each training curve (camera × light, scaled to unit peak) is a row of an
// N by #grid matrix; mean[c] is its column mean (#grid), components[c] its first k principal directions
// (k rows of #grid, orthonormal) and variances[c] the variance along each (k, descending).
struct CameraPrior {
  std::array<std::vector<double>, 3> mean;
  std::array<std::vector<std::vector<double>>, 3> components;
  std::array<std::vector<double>, 3> variances;
  // held_out_residuals[c]: N rows of #grid, each training curve (unit peak) minus its least-squares
  // reconstruction κ μ + Σ a_m v_m by the mean and first k components of the other N − 1 curves (k clipped
  // to N − 2): the representation error of a camera the prior has not seen (spectral_calibration.h,
  // CalibrationOptions::prior_representation_error).
  std::array<std::vector<std::vector<double>>, 3> held_out_residuals;
  int cameras = 0;          // N
  std::string description;  // for camera.json and messages, e.g. "41 cameras x A, 8 components"
};

// The prior from `cameras` (N ≥ 3, on the grid of `light`) × `light`; `components` is clipped to N − 1.
// A channel with no positive value in some camera is an error naming that camera's origin.
CameraPrior camera_prior(const std::vector<spectral::CameraResponse>& cameras,
                         const spectral::Spectrum& light, int components = 8);

// The camera CSVs (`wavelength_nm,R,G,B`, spectral::read_camera_response) in `folder`, sorted by name, on
// `grid`; a file whose name starts with any of `leave_out` (e.g. "Sony_", to measure on a camera whose
// brand the prior has not seen) is skipped, and so is any file not a camera CSV (an index).
// Throws Error(kInvalidArgument) naming the folder when fewer than 3 cameras remain.
std::vector<spectral::CameraResponse> read_prior_cameras(const std::string& folder,
                                                         const spectral::WavelengthGrid& grid,
                                                         const std::vector<std::string>& leave_out = {});

// "Sony_,Canon_EOS_5D" → {"Sony_", "Canon_EOS_5D"} (empty items dropped; "" → none).
std::vector<std::string> split_prefixes(const std::string& text);

}  // namespace perfuse::capture
