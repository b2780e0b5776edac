// tristimulus.cpp — CIE XYZ through the 2° observer; the contract is in perfuse/spectral/tristimulus.h.
#include "perfuse/spectral/tristimulus.h"

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/spectral/spectral_table.h"

namespace perfuse::spectral {

std::array<double, 3> tristimulus_xyz(const Spectrum& reflectance, const Spectrum& light) {
  if (reflectance.grid() != light.grid()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("tristimulus: reflectance on {} but light on {}", reflectance.grid().to_string(),
                            light.grid().to_string()));
  }
  const SpectralTable& observer = builtin_spectral_table("cie1931_2deg_observer");
  const WavelengthGrid& grid = light.grid();
  const Spectrum xbar = observer.resampled("xbar", grid);
  const Spectrum ybar = observer.resampled("ybar", grid);
  const Spectrum zbar = observer.resampled("zbar", grid);
  double x = 0, y = 0, z = 0, white_y = 0;
  for (int i = 0; i < grid.size(); ++i) {
    const double stimulus = reflectance[i] * light[i];
    x += stimulus * xbar[i];
    y += stimulus * ybar[i];
    z += stimulus * zbar[i];
    white_y += light[i] * ybar[i];
  }
  if (!(white_y > 0)) {
    throw Error(ErrorCode::kInvalidArgument, "tristimulus: the light is zero wherever the observer sees");
  }
  return {x / white_y, y / white_y, z / white_y};
}

std::array<double, 2> chromaticity_xy(const std::array<double, 3>& xyz) {
  const double sum = xyz[0] + xyz[1] + xyz[2];
  if (!(sum > 0)) throw Error(ErrorCode::kInvalidArgument, "chromaticity of XYZ with X + Y + Z <= 0");
  return {xyz[0] / sum, xyz[1] / sum};
}

}  // namespace perfuse::spectral
