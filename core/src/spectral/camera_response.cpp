// camera_response.cpp — camera curves and Eq 3.6; the contract is in perfuse/spectral/camera_response.h.
#include "perfuse/spectral/camera_response.h"

#include "perfuse/spectral/spectral_table.h"

namespace perfuse::spectral {

CameraResponse read_camera_response(const std::filesystem::path& path, const WavelengthGrid& grid) {
  const SpectralTable table = read_spectral_table(path);
  CameraResponse camera;
  camera.origin = path.string();
  const char* names[3] = {"R", "G", "B"};
  for (int c = 0; c < 3; ++c)
    camera.curves[c] = table.resampled(names[c], grid);
  camera.resampling_note = table.resampling_note(grid);
  return camera;
}

CameraResponse combined_with_light(const CameraResponse& camera, const Spectrum& light) {
  CameraResponse combined = camera;
  for (Spectrum& curve : combined.curves)
    curve *= light;
  return combined;
}

std::array<double, 3> camera_rgb(const Spectrum& reflectance, const CameraResponse& filters) {
  return {camera_integral(reflectance, filters.curves[0]), camera_integral(reflectance, filters.curves[1]),
          camera_integral(reflectance, filters.curves[2])};
}

}  // namespace perfuse::spectral
