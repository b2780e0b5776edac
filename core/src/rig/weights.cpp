// Rig names, blend-shape weights (Eq 5.1) and the wheel (docs/science.md §4).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/rig.h"
#include "perfuse/rig/wheel_weights.h"

namespace perfuse::rig {

int Rig::find_expression(const std::string& name) const {
  for (std::size_t i = 0; i < expressions.size(); ++i)
    if (expressions[i].name == name) return static_cast<int>(i);
  return -1;
}

int Rig::find_state(const std::string& name) const {
  for (std::size_t i = 0; i < states.size(); ++i)
    if (states[i].name == name) return static_cast<int>(i);
  return -1;
}

bool valid_expression_name(const std::string& name) {
  if (name.empty() || name.size() > 64 || name == "neutral") return false;
  return std::all_of(name.begin(), name.end(), [](unsigned char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

const char* blending_name(Blending blending) {
  return blending == Blending::kAdditive ? "additive" : "normalised";
}

Weights blend_weights(const std::map<std::string, double>& blend_shape_weights, bool clamp_negative,
                      Blending blending) {
  constexpr double kRoundOff = 1e-6;
  Weights weights;
  double sum = 0;
  for (const auto& [name, w] : blend_shape_weights) {
    if (!std::isfinite(w)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("weight of \"{}\" is {}, expected a finite number", name, w));
    }
    if (w < -kRoundOff && !clamp_negative) {
      throw Error(
          ErrorCode::kInvalidArgument,
          fmt::format("weight of \"{}\" is {}, expected >= 0 (clamp negative weights to 0 to accept it)",
                      name, w));
    }
    const double kept = std::max(0.0, w);
    weights.expressions[name] = kept;
    sum += kept;
  }
  if (blending == Blending::kAdditive) {  // each key adds its change; the neutral may go negative
    weights.neutral = 1.0 - sum;
    return weights;
  }
  weights.neutral = std::max(0.0, 1.0 - sum);  // Eq 5.1: the neutral takes what is left
  const double total = weights.neutral + sum;  // >= 1
  weights.neutral /= total;
  for (auto& [name, w] : weights.expressions)
    w /= total;
  return weights;
}

std::vector<WheelSpoke> default_wheel() {
  return {{"joy", 0}, {"fear", 60}, {"surprise", 120}, {"sadness", 180}, {"disgust", 240}, {"anger", 300}};
}

Weights wheel_weights(const std::vector<WheelSpoke>& wheel, double x, double y) {
  if (wheel.size() < 2) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("the wheel needs at least two expressions, it has {}", wheel.size()));
  }
  if (!std::isfinite(x) || !std::isfinite(y) || x * x + y * y > 1 + 1e-9) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("wheel position ({}, {}) is outside the unit disc", x, y));
  }
  // Spokes sorted by angle in [0, 360).
  std::vector<std::pair<double, std::string>> spokes;
  for (const auto& spoke : wheel) {
    if (!std::isfinite(spoke.angle_degrees)) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("wheel angle of \"{}\" is not finite", spoke.name));
    }
    double a = std::fmod(spoke.angle_degrees, 360.0);
    if (a < 0) a += 360.0;
    for (const auto& [other, name] : spokes) {
      if (name == spoke.name)
        throw Error(ErrorCode::kInvalidArgument, fmt::format("\"{}\" is on the wheel twice", name));
      if (std::abs(other - a) < 1e-9) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("\"{}\" and \"{}\" share the wheel angle {}°", name, spoke.name, a));
      }
    }
    spokes.emplace_back(a, spoke.name);
  }
  std::sort(spokes.begin(), spokes.end());
  for (std::size_t i = 0; i < spokes.size(); ++i) {
    const auto& a = spokes[i];
    const auto& b = spokes[(i + 1) % spokes.size()];
    const double gap = i + 1 < spokes.size() ? b.first - a.first : b.first + 360.0 - a.first;
    if (gap >= 180.0 - 1e-9) {
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("wheel expressions \"{}\" and \"{}\" are {}° apart, expected under 180°",
                              a.second, b.second, gap));
    }
  }
  Weights weights;
  for (const auto& spoke : spokes)
    weights.expressions[spoke.second] = 0.0;
  const double radius = std::hypot(x, y);
  if (radius < 1e-12) return weights;  // the centre: neutral alone
  double theta = std::atan2(y, x) * 180.0 / M_PI;
  if (theta < 0) theta += 360.0;
  // The sector [a, b) holding theta.
  std::size_t i = spokes.size() - 1;
  for (std::size_t k = 0; k < spokes.size(); ++k)
    if (spokes[k].first <= theta) i = k;
  const auto& a = spokes[i];
  const auto& b = spokes[(i + 1) % spokes.size()];
  const double ax = std::cos(a.first * M_PI / 180), ay = std::sin(a.first * M_PI / 180);
  const double bx = std::cos(b.first * M_PI / 180), by = std::sin(b.first * M_PI / 180);
  // Solve (x, y) = α a + β b.
  const double det = ax * by - ay * bx;
  double alpha = (x * by - y * bx) / det, beta = (ax * y - ay * x) / det;
  alpha = std::max(0.0, alpha);
  beta = std::max(0.0, beta);
  if (alpha + beta > 1.0) {  // between the chord and the rim
    const double s = alpha + beta;
    alpha /= s;
    beta /= s;
  }
  weights.expressions[a.second] = alpha;
  weights.expressions[b.second] = beta;
  weights.neutral = 1.0 - alpha - beta;
  return weights;
}

}  // namespace perfuse::rig
