#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "../scratch_folder.h"
#include "perfuse/base/error.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/weights_curve.h"
#include "perfuse/rig/wheel_weights.h"

using perfuse::rig::blend_weights;
using perfuse::rig::wheel_weights;

namespace {

double total(const perfuse::rig::Weights& w) {
  double sum = w.neutral;
  for (const auto& [name, v] : w.expressions)
    sum += v;
  return sum;
}

TEST(BlendWeights, NeutralTakesTheRestThenAllAreNormalised) {
  auto w = blend_weights({{"joy", 0.6}, {"anger", 0.4}});
  EXPECT_DOUBLE_EQ(w.neutral, 0.0);
  EXPECT_DOUBLE_EQ(w.expressions["joy"], 0.6);
  w = blend_weights({{"joy", 0.3}});
  EXPECT_DOUBLE_EQ(w.neutral, 0.7);
  w = blend_weights({{"joy", 1.0}, {"anger", 1.0}});  // Σ = 2: divided by 2, neutral 0
  EXPECT_DOUBLE_EQ(w.expressions["joy"], 0.5);
  EXPECT_DOUBLE_EQ(w.neutral, 0.0);
  w = blend_weights({{"joy", 0.0}, {"fear", 0.0}});  // the zero sum: the neutral alone
  EXPECT_DOUBLE_EQ(w.neutral, 1.0);
  w = blend_weights({{"joy", 1.5}, {"fear", 0.5}, {"sadness", 0.5}});
  EXPECT_NEAR(total(w), 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(w.expressions["joy"], 0.6);
}

TEST(BlendWeights, NegativeAndNonFiniteWeightsFollowTheRule) {
  EXPECT_THROW(blend_weights({{"joy", -0.2}}), perfuse::Error);
  EXPECT_THROW(blend_weights({{"joy", std::nan("")}}), perfuse::Error);
  EXPECT_THROW(blend_weights({{"joy", INFINITY}}), perfuse::Error);
  const auto clamped = blend_weights({{"joy", -0.2}, {"fear", 0.5}}, true);
  EXPECT_DOUBLE_EQ(clamped.expressions.at("joy"), 0.0);
  EXPECT_DOUBLE_EQ(clamped.neutral, 0.5);
  const auto round_off = blend_weights({{"joy", -1e-9}});  // curve round-off counts as 0
  EXPECT_DOUBLE_EQ(round_off.neutral, 1.0);
}

TEST(WheelWeights, CentreSpokesAndBarycentricReconstruction) {
  const auto wheel = perfuse::rig::default_wheel();
  ASSERT_EQ(wheel.size(), 6u);
  EXPECT_DOUBLE_EQ(wheel_weights(wheel, 0, 0).neutral, 1.0);
  for (const auto& spoke : wheel) {
    const double a = spoke.angle_degrees * M_PI / 180;
    const auto w = wheel_weights(wheel, std::cos(a), std::sin(a));
    EXPECT_NEAR(w.expressions.at(spoke.name), 1.0, 1e-12) << spoke.name;
    EXPECT_NEAR(w.neutral, 0.0, 1e-12);
  }
  // Inside a triangle the weights reproduce the point: Σ wi · spoke_i = (x, y), Σ w = 1, all >= 0.
  for (double x = -0.8; x <= 0.8; x += 0.1) {
    for (double y = -0.8; y <= 0.8; y += 0.1) {
      if (std::hypot(x, y) > 1) continue;
      const auto w = wheel_weights(wheel, x, y);
      double px = 0, py = 0;
      for (const auto& spoke : wheel) {
        const double v = w.expressions.at(spoke.name);
        ASSERT_GE(v, 0.0);
        px += v * std::cos(spoke.angle_degrees * M_PI / 180);
        py += v * std::sin(spoke.angle_degrees * M_PI / 180);
      }
      ASSERT_NEAR(total(w), 1.0, 1e-12);
      const double r = std::hypot(x, y);
      if (r <= std::cos(M_PI / 6) - 1e-9) {  // inside every triangle's chord
        ASSERT_NEAR(px, x, 1e-12);
        ASSERT_NEAR(py, y, 1e-12);
      }
    }
  }
  // Halfway between joy (0°) and fear (60°) on the rim: half each, neutral 0.
  const auto rim = wheel_weights(wheel, std::cos(M_PI / 6), std::sin(M_PI / 6));
  EXPECT_NEAR(rim.expressions.at("joy"), 0.5, 1e-12);
  EXPECT_NEAR(rim.expressions.at("fear"), 0.5, 1e-12);
}

TEST(WheelWeights, BadWheelsAndPositionsThrow) {
  const auto wheel = perfuse::rig::default_wheel();
  EXPECT_THROW(wheel_weights(wheel, 1.2, 0), perfuse::Error);
  EXPECT_THROW(wheel_weights(wheel, std::nan(""), 0), perfuse::Error);
  EXPECT_THROW(wheel_weights({{"joy", 0}}, 0.1, 0), perfuse::Error);
  EXPECT_THROW(wheel_weights({{"joy", 0}, {"anger", 180}}, 0.1, 0), perfuse::Error);  // 180° apart
  EXPECT_THROW(wheel_weights({{"joy", 0}, {"anger", 360}, {"fear", 90}}, 0.1, 0), perfuse::Error);
  // Three spokes 120° apart is a valid wheel; its configurable angles are honoured.
  const auto w = wheel_weights({{"joy", 90}, {"anger", 210}, {"fear", 330}}, 0, 1);
  EXPECT_NEAR(w.expressions.at("joy"), 1.0, 1e-12);
}

TEST(WeightsCurve, CsvAndJsonInterpolateBetweenKeys) {
  perfuse::testing::ScratchFolder folder;
  {
    std::ofstream csv(folder / "curve.csv");
    csv << "frame,joy,anger\n1,0,1\n5,0.8,0\n";
    std::ofstream json(folder / "curve.json");
    json << R"([{"frame": 1, "joy": 0, "anger": 1}, {"frame": 5, "joy": 0.8}])";
  }
  for (const char* name : {"curve.csv", "curve.json"}) {
    const auto curve = perfuse::rig::read_weights_curve(folder / name);
    for (int frame = 1; frame <= 5; ++frame) {
      const double t = (frame - 1) / 4.0;
      const auto w = curve.at(frame);
      EXPECT_NEAR(w.at("joy"), 0.8 * t, 1e-12) << name;
      EXPECT_NEAR(w.at("anger"), 1 - t, 1e-12) << name;
    }
    EXPECT_THROW(curve.at(6), perfuse::Error);
  }
  {
    std::ofstream bad(folder / "bad.csv");
    bad << "frame,joy\n1,0.5\n2,abc\n";
  }
  EXPECT_THROW(perfuse::rig::read_weights_curve(folder / "bad.csv"), perfuse::Error);
  EXPECT_THROW(perfuse::rig::read_weights_curve(folder / "missing.csv"), perfuse::Error);
  {
    std::ofstream camera(folder / "camera.csv");
    camera << "# a camera\nwavelength_nm,R,G,B\n400,0.1,0.2,0.3\n";
  }
  try {
    perfuse::rig::read_weights_curve(folder / "camera.csv");
    ADD_FAILURE() << "camera curves read as a weights curve";
  } catch (const perfuse::Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("camera.csv is a camera sensitivity table (CSV wavelength_nm,R,G,B); "
                                   "rig eval --curve needs a weights curve"),
        std::string::npos)
        << e.what();
  }
}

}  // namespace
