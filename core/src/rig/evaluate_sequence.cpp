// A rig evaluated into files, frame by frame (perfuse/rig/evaluate_sequence.h).
#include "perfuse/rig/evaluate_sequence.h"

#include <algorithm>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "perfuse/base/atomic_file.h"
#include "perfuse/base/error.h"
#include "perfuse/base/text.h"
#include "perfuse/image/io.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_graph.h"
#include "perfuse/rig/weights_curve.h"
#include "perfuse/rig/wheel_weights.h"

namespace perfuse::rig {

namespace {

// Every frame's weights and output, first: bad input fails before anything is written.
struct PlannedFrames {
  std::vector<FrameOutputs> frames;
  std::vector<Weights> weights;
};

// `weights`, after checking that the rig has every expression they name.
Weights known_expressions(const EvalSequenceOptions& options, const Rig& rig, Weights weights) {
  for (const auto& [name, value] : weights.expressions) {
    if (rig.find_expression(name) < 0) {
      std::string known;
      for (const auto& e : rig.expressions)
        known += (known.empty() ? "" : ", ") + e.name;
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("{}: no expression \"{}\" (it has: {})", options.rig_name, name, known));
    }
  }
  return weights;
}

void plan_curve(const EvalSequenceOptions& options, const Rig& rig, PlannedFrames& planned) {
  const WeightsCurve curve = read_weights_curve(options.curve);
  std::vector<int> wanted = options.frames;
  if (wanted.empty())
    for (int frame = curve.frames.front(); frame <= curve.frames.back(); ++frame)
      wanted.push_back(frame);
  for (int frame : wanted) {
    try {
      planned.weights.push_back(known_expressions(
          options, rig, blend_weights(curve.at(frame), options.clamp_negative, rig.blending)));
      planned.frames.push_back({frame, {options.out.path(frame)}});
    } catch (const Error& e) {  // name the frame: a shot has hundreds
      throw Error(e.code(), fmt::format("{}: frame {}: {}", options.curve, frame, e.what()));
    }
  }
}

PlannedFrames plan_weights(const EvalSequenceOptions& options, const Rig& rig) {
  PlannedFrames planned;
  if (!options.curve.empty()) {
    plan_curve(options, rig, planned);
  } else if (options.wheel) {
    std::vector<WheelSpoke> wheel;
    for (const auto& e : rig.expressions)
      if (e.wheel_angle_degrees) wheel.push_back({e.name, *e.wheel_angle_degrees});
    planned.weights.push_back(
        known_expressions(options, rig, wheel_weights(wheel, options.wheel->x, options.wheel->y)));
    planned.frames.push_back({0, {options.out.source}});
  } else {
    planned.weights.push_back(known_expressions(
        options, rig, blend_weights(options.weights, options.clamp_negative, rig.blending)));
    planned.frames.push_back({0, {options.out.source}});
  }
  return planned;
}

// The states: a name the rig lacks fails before anything is written.
void check_states(const EvalSequenceOptions& options, const Rig& rig) {
  std::vector<std::string> state_names;
  for (const auto& state : rig.states)
    state_names.push_back(state.name);
  for (const auto& [name, w] : options.states) {
    if (rig.find_state(name) < 0) {
      const std::string guess = nearest_name(name, state_names);
      throw Error(ErrorCode::kInvalidArgument,
                  fmt::format("--state: {} has no state \"{}\"{} (it has: {})", options.rig_name, name,
                              guess.empty() ? "" : fmt::format("; did you mean {}?", guess),
                              state_names.empty() ? "none; add one with rig build --state NAME=GAIN.exr"
                                                  : fmt::format("{}", fmt::join(state_names, ", "))));
    }
  }
}

void check_output_kind(const EvalSequenceOptions& options, const Rig& rig) {
  if (options.output != "haemoglobin" && options.output != "albedo" && options.output != "melanin") {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("--output is \"{}\", expected haemoglobin, albedo or melanin", options.output));
  }
  if (options.output == "albedo" && !rig.albedo_lut) {
    throw Error(
        ErrorCode::kInvalidArgument,
        fmt::format("--output albedo: {} has no albedo LUT (build it with --albedo-lut)", options.rig_name));
  }
}

}  // namespace

EvalSequenceResult evaluate_sequence(const Rig& rig, const EvalSequenceOptions& options,
                                     const FrameCallback& on_frame) {
  PlannedFrames planned = plan_weights(options, rig);
  check_states(options, rig);
  for (auto& w : planned.weights)
    w.states = options.states;
  // Skip-existing: frames whose output is already there are left as they are (reruns, farm retries).
  const std::vector<FrameAction> plan = plan_frames(planned.frames, options.policy);
  for (std::size_t f = 0; f < planned.frames.size(); ++f)
    if (plan[f] == FrameAction::kWrite) check_writable_target(planned.frames[f].outputs.front());
  check_output_kind(options, rig);

  const RigGraph graph = rig_graph(rig);
  const auto to_write = std::count(plan.begin(), plan.end(), FrameAction::kWrite);
  std::unique_ptr<Progress> progress =
      options.progress ? options.progress("evaluating " + options.rig_name, to_write) : nullptr;
  image::Map map;
  EvalSequenceResult result;
  result.report = run_frames(
      planned.frames, plan,
      [&](std::size_t f) {
        const Weights& weights = planned.weights[f];
        if (options.output == "haemoglobin") {
          haemoglobin(map, rig, weights);
        } else {  // the graph, fed the normalised weights (its own normalisation leaves them as they are)
          std::map<std::string, double> inputs = weights.expressions;
          inputs.insert(weights.states.begin(), weights.states.end());
          map = interpret_graph(graph, rig, inputs, options.output);
          if (options.output == "albedo") map.set_color_space(rig.albedo_lut->working_space);
        }
        image::write_map(map, planned.frames[f].outputs.front());
        if (progress) progress->advance();
      },
      on_frame);
  if (progress) progress->finish();
  result.frames = std::move(planned.frames);
  return result;
}

}  // namespace perfuse::rig
