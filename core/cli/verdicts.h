// The verdicts of `evaluate calibration` and `evaluate inversion`: a figure against the thresholds stated
// in docs/calibration.md and docs/inversion.md ("Verdict"), and the one paragraph that answers "good enough
// for what?" (also in --json as "verdict").
#pragma once

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "perfuse/base/error.h"
#include "perfuse/capture/inversion_evaluation.h"

namespace perfuse::cli {

// A figure against the thresholds of a verdict (docs/calibration.md, docs/inversion.md: "Verdict").
struct Verdict {
  std::string answer;                      // "good", "usable" or "not good enough"
  std::string figure;                      // what was measured
  double value = 0, good = 0, usable = 0;  // the figure and its two thresholds (fractions)
  std::string text;                        // the one paragraph
  nlohmann::json json() const {
    return {{"answer", answer},       {"figure", figure},           {"value", value},
            {"good_threshold", good}, {"usable_threshold", usable}, {"text", text}};
  }
};

inline std::string percent(double fraction) {
  return fmt::format("{:.3g} %", 100 * fraction);
}

// "a, b and c".
inline std::string listing(const std::vector<std::string>& items) {
  std::string text;
  for (std::size_t i = 0; i < items.size(); ++i)
    text += (i == 0 ? "" : i + 1 == items.size() ? " and " : ", ") + items[i];
  return text;
}

// Conditions within `good` and those over it, each with its figure: "bits8 (9.1 %)".
inline std::pair<std::vector<std::string>, std::vector<std::string>> split_conditions(
    const std::vector<std::pair<std::string, double>>& figures, double good) {
  std::vector<std::string> within, over;
  for (const auto& [name, value] : figures)
    (value <= good ? within : over).push_back(fmt::format("{} ({})", name, percent(value)));
  return {within, over};
}

// What each of the three answers says before the figure, and what to do when it is not good enough.
struct VerdictSentences {
  std::string good, usable, poor, poor_advice;
};

// Grades v.value against v.good and v.usable and writes the paragraph: "Verdict: <sentence>: <figure>,
// <against the threshold> (<page>, Verdict). Within <good> also: …. Over it: …."
inline void grade(Verdict& v, const std::string& figure, const VerdictSentences& says,
                  const std::string& page,
                  const std::vector<std::pair<std::string, double>>& other_conditions) {
  if (v.value <= v.good) {
    v.answer = "good";
    v.text = fmt::format("Verdict: {}: {}, within the {} threshold", says.good, figure, percent(v.good));
  } else if (v.value <= v.usable) {
    v.answer = "usable";
    v.text = fmt::format("Verdict: {}: {}, over the {} threshold but within {}", says.usable, figure,
                         percent(v.good), percent(v.usable));
  } else {
    v.answer = "not good enough";
    v.text = fmt::format("Verdict: {}: {}, over the {} threshold; {}", says.poor, figure, percent(v.usable),
                         says.poor_advice);
  }
  v.text += fmt::format(" ({}, Verdict).", page);
  const auto [within, over] = split_conditions(other_conditions, v.good);
  if (!within.empty()) v.text += fmt::format(" Within {} also: {}.", percent(v.good), listing(within));
  if (!over.empty()) v.text += fmt::format(" Over it: {}.", listing(over));
}

// Thresholds of docs/calibration.md, "Verdict": the worst channel's curve RMS under ideal capture.
constexpr double kCalibrationGood = 0.05, kCalibrationUsable = 0.15;

inline Verdict calibration_verdict(const nlohmann::json& summary, const std::vector<std::string>& conditions,
                                   const std::string& camera, const std::string& light) {
  const auto worst = [&](const std::string& name) {
    double w = 0;
    for (const auto& [channel, value] : summary.at(name).items())
      w = std::max(w, value.get<double>());
    return w;
  };
  std::string worst_channel;
  double ideal = -1;
  for (const auto& [channel, value] : summary.at("ideal").items())
    if (value.get<double>() > ideal) ideal = value.get<double>(), worst_channel = channel;
  std::vector<std::pair<std::string, double>> figures;
  for (const std::string& name : conditions)
    if (name != "ideal") figures.emplace_back(name, worst(name));
  Verdict v;
  v.figure = "ideal: worst channel's curve RMS relative to its peak";
  v.value = ideal, v.good = kCalibrationGood, v.usable = kCalibrationUsable;
  const std::string figure = fmt::format(
      "the recovered {} x {} curves are within {} of the true ones (worst channel {}, RMS relative to its "
      "peak, under ideal capture: 16-bit linear, even light, no noise)",
      camera, light, percent(ideal), worst_channel);
  grade(v, figure,
        {"good enough to calibrate from a chart photo and build the skin table for the inversion",
         "usable for the inversion (its normalisation absorbs most of a curve error), not for colorimetry",
         "not good enough to calibrate from a chart", "measure the camera's curves instead"},
        "docs/calibration.md", figures);
  v.text += " Capture the chart as linear 16-bit RAW.";
  return v;
}

// Thresholds of docs/inversion.md, "Verdict": median relative errors of a 16-bit linear photo.
constexpr double kInversionGood = 0.01, kInversionUsable = 0.05;

inline Verdict inversion_verdict(const std::vector<std::pair<std::string, capture::InversionErrors>>& effects,
                                 const std::string& lut, const std::string& method) {
  const auto worse = [](const capture::InversionErrors& e) {
    return std::max(e.haemoglobin_median, e.melanin_median);
  };
  const capture::InversionErrors* linear = nullptr;
  std::vector<std::pair<std::string, double>> figures;
  for (const auto& [name, e] : effects) {
    if (name == "bits16") linear = &e;
    if (name != "bits16") figures.emplace_back(name, worse(e));
  }
  if (!linear) throw Error(ErrorCode::kInternal, "inversion_verdict: no bits16 condition");
  const double value = worse(*linear);
  const std::string figure = fmt::format(
      "a 16-bit linear photo inverts through {} ({}) to a median error of {} (haemoglobin) and {} (melanin)",
      lut, method, percent(linear->haemoglobin_median), percent(linear->melanin_median));
  Verdict v;
  v.figure = "bits16: the larger of the haemoglobin and melanin median relative errors";
  v.value = value, v.good = kInversionGood, v.usable = kInversionUsable;
  grade(v, figure,
        {"good enough for melanin and haemoglobin maps from 16-bit linear photos",
         "usable for relative maps (expression changes), not absolute values", "not good enough",
         "rebuild the table (finer --grid, the camera's own curves)"},
        "docs/inversion.md", figures);
  return v;
}

}  // namespace perfuse::cli
