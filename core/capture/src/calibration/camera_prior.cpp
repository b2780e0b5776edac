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

namespace {

// The mean and first k principal directions (columns) of the rows of `curves`.
struct PrincipalBasis {
  Eigen::RowVectorXd mean;
  Eigen::MatrixXd directions;  // #grid by k
  Eigen::VectorXd singular_values;
};

PrincipalBasis principal_basis(const Eigen::MatrixXd& curves, int k) {
  PrincipalBasis basis;
  basis.mean = curves.colwise().mean();
  const Eigen::MatrixXd centred = curves.rowwise() - basis.mean;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinV);
  const int kept = std::min<int>(k, static_cast<int>(svd.singularValues().size()));
  basis.directions = svd.matrixV().leftCols(kept);
  basis.singular_values = svd.singularValues().head(kept);
  return basis;
}

// Row i of `curves` minus its least-squares reconstruction by [mean, directions] of the other rows.
Eigen::MatrixXd held_out_residuals(const Eigen::MatrixXd& curves, int k) {
  const int count = static_cast<int>(curves.rows()), l = static_cast<int>(curves.cols());
  Eigen::MatrixXd residuals(count, l);
  for (int i = 0; i < count; ++i) {
    Eigen::MatrixXd others(count - 1, l);
    for (int j = 0, row = 0; j < count; ++j)
      if (j != i) others.row(row++) = curves.row(j);
    const PrincipalBasis basis = principal_basis(others, std::min(k, count - 2));
    Eigen::MatrixXd span(l, basis.directions.cols() + 1);
    span << basis.mean.transpose(), basis.directions;
    const Eigen::VectorXd curve = curves.row(i).transpose();
    residuals.row(i) = (curve - span * span.colPivHouseholderQr().solve(curve)).transpose();
  }
  return residuals;
}

}  // namespace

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
    const PrincipalBasis basis = principal_basis(curves, k);
    prior.mean[c].assign(basis.mean.data(), basis.mean.data() + l);
    for (int m = 0; m < basis.directions.cols(); ++m) {
      const Eigen::VectorXd direction = basis.directions.col(m);
      prior.components[c].emplace_back(direction.data(), direction.data() + l);
      prior.variances[c].push_back(
          std::max(basis.singular_values[m] * basis.singular_values[m] / count, 1e-300));
    }
    const Eigen::MatrixXd residuals = held_out_residuals(curves, k);
    for (int i = 0; i < count; ++i) {
      const Eigen::VectorXd residual = residuals.row(i).transpose();
      prior.held_out_residuals[c].emplace_back(residual.data(), residual.data() + l);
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
