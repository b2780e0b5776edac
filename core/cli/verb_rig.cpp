// perfuse rig build|info|validate|eval — the appearance rig (docs/science.md §4; thesis §4, §5; docs/rig.md).
//   perfuse rig build --neutral H.exr --melanin M.exr --expression anger=Ha.exr … [--radius R]
//                     [--factor F] [--gain NAME=G …] [--angle NAME=DEG …] [--albedo-lut LUT.exr]
//                     [--beta BETA.exr] [--state NAME=GAIN.exr …] --out NAME.perfuse
//   perfuse rig info RIG [--json]
//   perfuse rig validate RIG
//   perfuse rig eval RIG (--weights anger=0.3,joy=0.7 | --wheel X,Y | --curve FILE [--frames A-B])
//                    [--state exercise=0.8,…] [--output haemoglobin|albedo|melanin] [--skip-existing |
//                    --overwrite] --out H.exr|H.%04d.exr
// The evaluation: perfuse/rig/evaluate_sequence.h (frame patterns and the output policy:
// perfuse/base/sequence.h). A sequence goes on past a frame that fails to write, lists it and exits 1.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "checked_inputs.h"
#include "name_values.h"
#include "output_flags.h"
#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/progress.h"
#include "perfuse/base/sequence.h"
#include "perfuse/base/text.h"
#include "perfuse/image/io.h"
#include "perfuse/image/map_algo.h"
#include "perfuse/rig/build_rig.h"
#include "perfuse/rig/build_rig_folder.h"
#include "perfuse/rig/evaluate_sequence.h"
#include "perfuse/rig/haemoglobin.h"
#include "perfuse/rig/rig_folder.h"
#include "perfuse/spectral/skin_lut.h"
#include "verbs.h"

namespace fs = std::filesystem;

namespace perfuse::cli {

namespace {

double number(const std::string& text, const std::string& what) {
  const std::optional<double> value = parse_finite_double(text);
  if (!value) throw CLI::ValidationError(what, fmt::format("\"{}\" is not a finite number", text));
  return *value;
}

std::map<std::string, double> named_numbers(const std::vector<std::string>& items,
                                            const std::string& option) {
  std::map<std::string, double> out;
  for (const auto& [name, value] : name_values(items, option)) {
    if (out.count(name)) throw CLI::ValidationError(option, fmt::format("\"{}\" given twice", name));
    out[name] = number(value, option);
  }
  return out;
}

// ---- build ----------------------------------------------------------------------------------------

// A spectral LUT axis as the rig stores it (perfuse/rig/rig.h restates LutAxis to keep rig free of spectral).
rig::RigLutAxis rig_axis(const spectral::LutAxis& axis) {
  return {axis.first, axis.last, axis.count, axis.spacing == spectral::AxisSpacing::kLog};
}

rig::RigAlbedoLut read_albedo_lut(const std::string& path) {
  image::Map lut = image::read_map(path);
  for (const char* channel : {"R", "G", "B"}) {
    if (lut.find_channel(channel) < 0) {
      throw Error(ErrorCode::kChannelNotFound,
                  fmt::format("--albedo-lut {}: no channel {} (an albedo LUT holds R, G, B)", path, channel));
    }
  }
  // The axes from the LUT's metadata, checked against its size.
  const spectral::SkinLutAxes axes = spectral::skin_lut_axes(lut, "--albedo-lut " + path);
  rig::RigAlbedoLut albedo;
  albedo.melanin = rig_axis(axes.melanin);
  albedo.haemoglobin = rig_axis(axes.haemoglobin);
  albedo.working_space = lut.color_space();
  albedo.source = path;
  const auto model = lut.metadata().find("perfuse:Model");
  if (model != lut.metadata().end()) albedo.source += " (model " + model->second.to_string() + ")";
  albedo.lut = lut.select_channels({"R", "G", "B"});
  return albedo;
}

struct BuildOptions {
  std::string neutral, melanin, out, subject, albedo_lut, beta, blending = "normalised";
  std::vector<std::string> expressions, gains, angles, states;
  int radius = 32, factor = 4;
  double sigma_floor = -1;
  bool json = false;
  OutputFlags output;
  // Parsed in the parse callback (usage errors exit 2).
  std::map<std::string, double> parsed_gains, parsed_angles;
  std::vector<std::pair<std::string, std::string>> parsed_expressions, parsed_states;
};

void check_build_usage(BuildOptions& o) {
  o.parsed_gains = named_numbers(o.gains, "--gain");
  o.parsed_angles = named_numbers(o.angles, "--angle");
  o.parsed_expressions = name_values(o.expressions, "--expression");
  o.parsed_states = name_values(o.states, "--state", "NAME=GAIN.exr (a state's gain map)");
}

// What the build wrote: the rig's size and the downsampling errors (--json), or one line.
void print_build(const BuildOptions& o, const rig::RigFolder& folder) {
  const rig::Rig& rig = folder.rig;
  for (const auto& [input, count] : folder.report.non_finite) {
    if (count > 0)
      std::fprintf(stderr, "perfuse: warning: %s: %lld NaN or Inf values, masked\n", input.c_str(),
                   (long long)count);
  }
  if (o.json) {
    nlohmann::json out = {{"rig", o.out},
                          {"width", rig.width},
                          {"height", rig.height},
                          {"guarded_pixels", folder.report.guarded_pixels},
                          {"non_finite", folder.report.non_finite}};
    for (const auto& e : rig.expressions)
      out["downsample_error"][e.name] = {{"bias", e.bias_error}, {"scale", e.scale_error}};
    for (const auto& state : rig.states)
      out["downsample_error"][state.name] = {{"gain", state.gain_error}};
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << fmt::format("{}: {} expression{}{}, {} x {}, radius {}, factor {}\n", o.out,
                             rig.expressions.size(), rig.expressions.size() == 1 ? "" : "s",
                             rig.states.empty() ? ""
                                                : fmt::format(", {} state{}", rig.states.size(),
                                                              rig.states.size() == 1 ? "" : "s"),
                             rig.width, rig.height, rig.radius, rig.downsample_factor);
  }
}

void run_build(const BuildOptions& o) {
  check_output(o.out, o.output.policy());
  const int total = 2 + 2 * int(o.parsed_expressions.size()) + 1 + !o.albedo_lut.empty() + !o.beta.empty() +
                    int(o.parsed_states.size());
  Progress progress("building rig " + o.out, total);
  check_not_swapped(o.melanin, o.neutral, "rig build");
  rig::RigFolderOptions options;
  if (!o.albedo_lut.empty()) {
    check_image_kind(o.albedo_lut, {"albedo_lut"}, "rig build --albedo-lut");
    options.albedo_lut = read_albedo_lut(o.albedo_lut);  // the rig knows no spectral axes: read here
    options.albedo_lut_path = o.albedo_lut;
  }
  options.neutral = o.neutral, options.melanin = o.melanin;
  options.expressions = o.parsed_expressions;
  options.build.radius = o.radius;
  options.build.downsample_factor = o.factor;
  options.build.gains = o.parsed_gains;
  options.build.angles = o.parsed_angles;
  options.build.sigma_floor = o.sigma_floor;
  options.build.subject = o.subject;
  options.build.blending = o.blending == "additive" ? rig::Blending::kAdditive : rig::Blending::kNormalised;
  options.beta = o.beta;
  options.states = o.parsed_states;
  options.out = o.out;
  options.overwrite = o.output.overwrite;
  options.progress = &progress;
  options.note = [](const std::string& note) { std::fprintf(stderr, "perfuse: note: %s\n", note.c_str()); };
  const rig::RigFolder folder = rig::build_rig_folder(options);
  progress.finish();
  print_build(o, folder);
}

// ---- info, validate ------------------------------------------------------------------------------

struct InfoOptions {
  std::string rig;
  bool json = false;
};

void run_info(const InfoOptions& o) {
  const rig::Rig rig = rig::read_rig(o.rig);
  if (o.json) {
    std::cout << rig::rig_json(rig);
    return;
  }
  std::cout << fmt::format("{}: {} x {}, radius {}, factor {} (maps {} x {}), subject \"{}\", {} blending\n",
                           o.rig, rig.width, rig.height, rig.radius, rig.downsample_factor, rig.low_width(),
                           rig.low_height(), rig.subject, rig::blending_name(rig.blending));
  if (rig.albedo_lut) {
    std::cout << fmt::format(
        "  albedo LUT   {} x {} in {} (melanin {}…{}, haemoglobin {}…{})\n", rig.albedo_lut->melanin.count,
        rig.albedo_lut->haemoglobin.count, rig.albedo_lut->working_space, rig.albedo_lut->melanin.first,
        rig.albedo_lut->melanin.last, rig.albedo_lut->haemoglobin.first, rig.albedo_lut->haemoglobin.last);
  }
  if (rig.beta) std::cout << "  beta         fitted (geometric model, docs/science.md §6)\n";
  for (const auto& e : rig.expressions) {
    std::cout << fmt::format("  {:<12} {:<12} gain {:<6g} downsampling error: bias {:.3g}, scale {:.3g}\n",
                             e.name,
                             e.wheel_angle_degrees ? fmt::format("{:g}°", *e.wheel_angle_degrees) : "(state)",
                             e.gain, e.bias_error, e.scale_error);
  }
  for (const auto& state : rig.states) {
    const auto stats = image::channel_stats(state.gain)[0];
    std::cout << fmt::format("  {:<12} {:<12} gain {:.3g} … {:.3g}    downsampling error: gain {:.3g}\n",
                             state.name, "(state map)", stats.min, stats.max, state.gain_error);
  }
}

void run_validate(const InfoOptions& o) {
  const rig::Rig rig = rig::read_rig(o.rig);
  std::cout << fmt::format("{}: valid ({} expressions, {} states, {} x {})\n", o.rig, rig.expressions.size(),
                           rig.states.size(), rig.width, rig.height);
}

// ---- eval ------------------------------------------------------------------------------------------

struct EvalOptions {
  std::string rig, out, curve, frames, neutral, output = "haemoglobin";
  std::vector<std::string> weights, wheel, gains, states;
  bool clamp_negative = false;
  OutputFlags existing;
  // Parsed in the parse callback (usage errors exit 2).
  std::map<std::string, double> parsed_weights, parsed_gains, parsed_states;
  double wheel_x = 0, wheel_y = 0;
  FramePattern out_pattern;
  std::vector<int> frame_list;  // --frames; empty: every keyed frame of the curve
};

void check_eval_usage(EvalOptions& o) {
  const int modes = !o.weights.empty() + !o.wheel.empty() + !o.curve.empty();
  // --state alone: the neutral face in that state (the weights default to the neutral's).
  if (modes > 1 || (modes == 0 && o.states.empty()))
    throw CLI::ValidationError(
        "rig eval",
        "give exactly one of --weights, --wheel, --curve (or --state alone: the neutral "
        "face in that state)");
  if (!o.frames.empty() && o.curve.empty()) throw CLI::ValidationError("--frames", "needs --curve");
  try {
    o.out_pattern = parse_frame_pattern(o.out, "--out");
    if (!o.frames.empty()) o.frame_list = parse_frame_list(o.frames, {"--frames", true});
  } catch (const Error& e) {
    throw CLI::ValidationError(e.what());
  }
  const bool sequence = !o.curve.empty();
  if (sequence != o.out_pattern.has_frame()) {
    throw CLI::ValidationError("--out", sequence ? "a sequence needs a frame pattern such as H.%04d.exr"
                                                 : "a frame pattern needs --curve");
  }
  o.parsed_weights = named_numbers(o.weights, "--weights");
  o.parsed_gains = named_numbers(o.gains, "--gain");
  o.parsed_states = named_numbers(o.states, "--state");
  for (const auto& [name, w] : o.parsed_states)
    if (w < 0 || w > 1)
      throw CLI::ValidationError("--state", fmt::format("{}={}: an intensity is 0 … 1", name, w));
  if (!o.wheel.empty()) {
    if (o.wheel.size() != 2) throw CLI::ValidationError("--wheel", "expected X,Y");
    o.wheel_x = number(o.wheel[0], "--wheel");
    o.wheel_y = number(o.wheel[1], "--wheel");
  }
}

// The rig with --gain and --neutral applied.
rig::Rig evaluated_rig(const EvalOptions& o) {
  rig::Rig rig = rig::read_rig(o.rig);
  for (const auto& [name, gain] : o.parsed_gains) {
    const int index = rig.find_expression(name);
    if (index < 0)
      throw Error(ErrorCode::kInvalidArgument, fmt::format("--gain: the rig has no expression \"{}\"", name));
    if (!(gain > 0)) throw Error(ErrorCode::kInvalidArgument, fmt::format("--gain {}: expected > 0", name));
    rig.expressions[index].gain = gain;
  }
  if (!o.neutral.empty())
    rig = rig::transferred_rig(rig, read_checked_quantity(o.neutral, "haemoglobin", "rig eval --neutral"));
  return rig;
}

void run_eval(const EvalOptions& o) {
  const rig::Rig rig = evaluated_rig(o);
  rig::EvalSequenceOptions options;
  options.rig_name = o.rig;
  options.curve = o.curve;
  options.frames = o.frame_list;
  if (!o.wheel.empty()) options.wheel = rig::WheelPosition{o.wheel_x, o.wheel_y};
  options.weights = o.parsed_weights;
  options.clamp_negative = o.clamp_negative;
  options.states = o.parsed_states;
  options.output = o.output;
  options.out = o.out_pattern;
  options.policy = o.existing.policy();
  options.progress = [](const std::string& label, std::int64_t total) {
    return std::make_unique<Progress>(label, total);
  };
  const rig::EvalSequenceResult result = rig::evaluate_sequence(rig, options);
  if (o.existing.skip_existing) {
    std::cout << fmt::format("{}: {} written, {} skipped (already there)\n", o.out,
                             result.report.count(FrameStatus::kWritten),
                             result.report.count(FrameStatus::kSkipped));
  }
  result.report.throw_if_failed();
}

// `rig build`: its options.
Run add_rig_build(CLI::App* verb) {
  auto build = std::make_shared<BuildOptions>();
  CLI::App* b = verb->add_subcommand("build", "Build a rig from neutral and expression haemoglobin maps");
  b->add_option("--neutral", build->neutral, "Neutral haemoglobin map")->required();
  b->add_option("--melanin", build->melanin, "Neutral melanin map")->required();
  b->add_option("--expression", build->expressions, "NAME=FILE, one per expression or state (repeatable)")
      ->required();
  b->add_option("--radius", build->radius, "Disc radius of the local statistics, pixels")
      ->check(CLI::PositiveNumber);
  b->add_option("--factor", build->factor, "Downsampling factor of the stored scale and bias")
      ->check(CLI::PositiveNumber);
  b->add_option("--gain", build->gains,
                "NAME=G: an expression's global gain (default anger 1.27, fear 0.81)");
  b->add_option("--angle", build->angles, "NAME=DEGREES: an expression's wheel angle");
  b->add_option("--sigma-floor", build->sigma_floor,
                "Absolute σn guard (default 1e-3 × the neutral's stddev)");
  b->add_option("--subject", build->subject, "Subject name recorded in rig.json");
  b->add_option("--blending", build->blending,
                "How blend-shape weights combine: normalised (Eq 5.1: alternatives such as the wheel's "
                "emotions; joy=1,anger=1 gives ½ each) or additive (a FACS rig's keys: each adds its change, "
                "H clamped at 0; docs/rig.md \"Weights\")")
      ->check(CLI::IsMember({"normalised", "additive"}));
  b->add_option("--albedo-lut", build->albedo_lut,
                "Albedo LUT (EXR from perfuse albedo --lut-out) stored in the rig for hosts' Albedo output");
  b->add_option("--beta", build->beta, "β map (from perfuse geo fit) stored for the geometric model");
  b->add_option("--state", build->states,
                "NAME=GAIN.exr: a physiological state (exercise, alcohol, …) as a per-texel gain map on the "
                "haemoglobin, the neutral's size, 1 = no change (repeatable; docs/rig.md \"States\")");
  b->add_option("--out", build->out, "Rig folder to write (NAME.perfuse)")->required();
  add_output_flags(b, build->output);
  b->add_flag("--json", build->json, "Machine-readable output");

  b->callback([build] { check_build_usage(*build); });
  return [b, build] {
    if (b->parsed()) run_build(*build);
  };
}

// `rig info`.
Run add_rig_info(CLI::App* verb) {
  auto info = std::make_shared<InfoOptions>();
  CLI::App* i = verb->add_subcommand("info", "What a rig holds");
  i->add_option("rig", info->rig, "Rig folder")->required();
  i->add_flag("--json", info->json, "Machine-readable output (the validated rig.json)");
  return [i, info] {
    if (i->parsed()) run_info(*info);
  };
}

// `rig validate`.
Run add_rig_validate(CLI::App* verb) {
  auto validate = std::make_shared<InfoOptions>();
  CLI::App* v = verb->add_subcommand("validate", "Check a rig; names the first problem");
  v->add_option("rig", validate->rig, "Rig folder")->required();
  return [v, validate] {
    if (v->parsed()) run_validate(*validate);
  };
}

// `rig eval`: its options.
Run add_rig_eval(CLI::App* verb) {
  auto eval = std::make_shared<EvalOptions>();
  CLI::App* e = verb->add_subcommand("eval", "Haemoglobin for weights, a wheel position or a weights curve");
  e->add_option("rig", eval->rig, "Rig folder")->required();
  e->add_option("--weights", eval->weights, "NAME=W,… blend-shape weights (Eq 5.1)")->delimiter(',');
  e->add_option("--wheel", eval->wheel, "X,Y position in the unit wheel")->delimiter(',');
  e->add_option("--curve", eval->curve, "Weights curve (CSV or JSON: frame, then one column per expression)");
  e->add_option(
      "--frames", eval->frames,
      "Frames of the curve: A-B, A-BxSTEP, a comma list (default: every frame from the first key to "
      "the last)");
  e->add_option("--gain", eval->gains, "NAME=G: override an expression's gain")->delimiter(',');
  e->add_option("--state", eval->states,
                "NAME=W,… state intensities 0 … 1 (H · max(0, 1 + Σ W (gain − 1)); rig info lists states)")
      ->delimiter(',');
  e->add_option("--neutral", eval->neutral, "Transfer to another neutral haemoglobin map");
  e->add_option("--output", eval->output, "What to write: haemoglobin, albedo (needs the rig's LUT), melanin")
      ->capture_default_str();
  e->add_flag("--clamp-negative", eval->clamp_negative, "Count negative weights as 0 instead of failing");
  e->add_option("--out", eval->out,
                "Output EXR, or a pattern (H.%04d.exr, H.####.exr, H.$F4.exr) for a curve")
      ->required();
  add_output_flags(e, eval->existing, true);
  e->callback([eval] { check_eval_usage(*eval); });
  return [e, eval] {
    if (e->parsed()) run_eval(*eval);
  };
}

Run add_rig(CLI::App& app) {
  CLI::App* verb = app.add_subcommand("rig", "Appearance rigs: build, inspect, validate, evaluate");
  verb->require_subcommand(1);

  return run_chosen({add_rig_build(verb), add_rig_info(verb), add_rig_validate(verb), add_rig_eval(verb)});
}

const VerbRegistration registration("rig", 40, add_rig);

}  // namespace

}  // namespace perfuse::cli
