// A Gaussian prior on camera × light curves learned from measured cameras (docs/calibration.md, "A prior
// learned from measured cameras").
#include "perfuse/capture/camera_prior.h"

#include <algorithm>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <Eigen/Dense>

#include "perfuse/base/error.h"

namespace perfuse::capture {

CameraPrior camera_prior(const std::vector<spectral::CameraResponse>& cameras,
                         const spectral::Spectrum& light, int components) {
  const int count = static_cast<int>(cameras.size());
  if (count < 3)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("camera prior: {} cameras given, expected at least 3", count));
  if (components < 1)
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("camera prior: {} components asked for, expected at least 1", components));
  const int l = light.size();
  const int k = std::min(components, count - 1);
  CameraPrior prior;
  prior.cameras = count;
  for (int c = 0; c < 3; ++c) {
    // One row per camera: camera × light, scaled to unit peak (the calibration's scale is arbitrary).
    Eigen::MatrixXd curves(count, l);
    for (int i = 0; i < count; ++i) {
      const spectral::Spectrum& curve = cameras[i].curves[c];
      if (curve.size() != l)
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("camera prior: {} is on {} wavelengths, the light on {}", cameras[i].origin,
                                curve.size(), l));
      double peak = 0;
      for (int j = 0; j < l; ++j)
        peak = std::max(peak, curve[j] * light[j]);
      if (!(peak > 0))
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("camera prior: {}: channel {} has no positive value under the light",
                                cameras[i].origin, "RGB"[c]));
      for (int j = 0; j < l; ++j)
        curves(i, j) = curve[j] * light[j] / peak;
    }
    const Eigen::RowVectorXd mean = curves.colwise().mean();
    const Eigen::MatrixXd centred = curves.rowwise() - mean;
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinV);
    prior.mean[c].assign(mean.data(), mean.data() + l);
    for (int m = 0; m < k && m < svd.singularValues().size(); ++m) {
      const Eigen::VectorXd direction = svd.matrixV().col(m);
      prior.components[c].emplace_back(direction.data(), direction.data() + l);
      prior.variances[c].push_back(
          std::max(svd.singularValues()[m] * svd.singularValues()[m] / count, 1e-300));
    }
  }
  prior.description = fmt::format("{} cameras, {} components", count, k);
  return prior;
}

std::vector<spectral::CameraResponse> read_prior_cameras(const std::string& folder,
                                                         const spectral::WavelengthGrid& grid,
                                                         const std::vector<std::string>& leave_out) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(folder))
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("camera prior: {} is not a folder of camera CSVs", folder));
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".csv") continue;
    const std::string name = entry.path().filename().string();
    const bool skipped = std::any_of(leave_out.begin(), leave_out.end(), [&](const std::string& prefix) {
      return !prefix.empty() && name.rfind(prefix, 0) == 0;
    });
    if (!skipped) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<spectral::CameraResponse> cameras;
  for (const fs::path& file : files) {
    try {
      cameras.push_back(spectral::read_camera_response(file, grid));
    } catch (const Error&) {
      // Not a camera CSV (an index, a note): skipped, as documented.
    }
  }
  if (cameras.size() < 3)
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("camera prior: {} holds {} camera CSVs (after leaving out {}), expected at least 3",
                    folder, cameras.size(), fmt::join(leave_out, ", ")));
  return cameras;
}

std::vector<std::string> split_prefixes(const std::string& text) {
  std::vector<std::string> prefixes;
  std::string item;
  for (char ch : text + ",") {
    if (ch != ',') {
      item += ch;
    } else if (!item.empty()) {
      prefixes.push_back(item);
      item.clear();
    }
  }
  return prefixes;
}

}  // namespace perfuse::capture
