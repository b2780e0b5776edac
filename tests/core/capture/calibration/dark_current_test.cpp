// Dark current: the per-pixel fit recovers a known linear model exactly; subtraction removes it.
#include "perfuse/capture/dark_current.h"

#include <gtest/gtest.h>

#include "perfuse/base/error.h"

namespace perfuse::capture {
namespace {

image::Map dark_frame(double temperature) {
  image::Map frame(5, 4, {"Y"});
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x)
      frame.at(x, y, 0) = static_cast<float>(1e-4 * (x + 1) * temperature + 1e-3 * y);
  return frame;
}

TEST(DarkCurrent, RecoversAKnownLinearModel) {
  const std::vector<double> temperatures = {20, 25, 31, 40};
  std::vector<image::Map> frames;
  for (double t : temperatures)
    frames.push_back(dark_frame(t));
  const image::Map dark = fit_dark_current(frames, temperatures);
  ASSERT_EQ(dark.channel_names(), (std::vector<std::string>{"Y.scale", "Y.bias"}));
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) {
      EXPECT_NEAR(dark.at(x, y, 0), 1e-4 * (x + 1), 1e-7);
      EXPECT_NEAR(dark.at(x, y, 1), 1e-3 * y, 1e-6);
    }
  // Subtracting N(35 °C) from a frame of signal 0.2 plus the 35 °C dark signal gives 0.2 back.
  image::Map raw = dark_frame(35);
  for (std::size_t i = 0; i < raw.pixel_count(); ++i)
    raw.plane(0)[i] += 0.2f;
  const image::Map clean = subtract_dark_current(raw, dark, 35);
  for (std::size_t i = 0; i < clean.pixel_count(); ++i)
    EXPECT_NEAR(clean.plane(0)[i], 0.2, 1e-6);
}

TEST(DarkCurrent, OneTemperatureGivesTheAverageFrame) {
  const image::Map dark = fit_dark_current({dark_frame(30), dark_frame(30)}, {30, 30});
  EXPECT_EQ(dark.at(2, 1, 0), 0.0f);
  EXPECT_NEAR(dark.at(2, 1, 1), dark_frame(30).at(2, 1, 0), 1e-7);
}

TEST(DarkCurrent, MixedSizesAreAnError) {
  try {
    fit_dark_current({dark_frame(20), image::Map(6, 4, {"Y"})}, {20, 30});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit_dark_current({dark_frame(20)}, {20, 30}), Error);
  EXPECT_THROW(subtract_dark_current(image::Map(6, 4, {"Y"}), fit_dark_current({dark_frame(20)}, {20}), 20),
               Error);
}

}  // namespace
}  // namespace perfuse::capture
