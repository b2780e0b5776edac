// The frame sequences of the C ABI (core/c_api/perfuse.h): frame lists, frame-path patterns and the output
// plan of a batch, as perfuse/base/frame_list.h and perfuse/base/sequence.h define them. In libperfuse and
// in the host runtime (libperfuse_runtime), so that a host's bake and the farm read them as the CLI does.
#include <filesystem>
#include <string>
#include <vector>

#include "c_api_internal.h"
#include "perfuse/base/frame_list.h"
#include "perfuse/base/sequence.h"

using namespace perfuse::c_api;
using perfuse::Error;
using perfuse::ErrorCode;

namespace {

thread_local std::vector<int> t_frames;  // perfuse_frame_list's result, until the next call

const char* or_default(const char* option, const char* fallback) {
  return option ? option : fallback;
}

}  // namespace

extern "C" {

PerfuseError perfuse_frame_list(const char* text, const char* option, int allow_negative,
                                const int** out_frames, int* out_count) {
  return guarded([&] {
    require(out_frames != nullptr && out_count != nullptr, "out_frames and out_count must not be NULL");
    *out_frames = nullptr;
    *out_count = 0;
    require(text != nullptr, "text is NULL");
    perfuse::FrameListOptions options;
    options.option = or_default(option, "--frames");
    options.allow_negative = allow_negative != 0;
    t_frames = perfuse::parse_frame_list(text, options);
    *out_frames = t_frames.data();
    *out_count = static_cast<int>(t_frames.size());
  });
}

PerfuseError perfuse_frame_pattern(const char* pattern, const char* option, int* out_tokens,
                                   int* out_digits) {
  return guarded([&] {
    if (out_tokens) *out_tokens = 0;
    if (out_digits) *out_digits = 0;
    require(pattern != nullptr, "pattern is NULL");
    const perfuse::FramePattern parsed = perfuse::parse_frame_pattern(pattern, or_default(option, "path"));
    if (out_tokens) *out_tokens = static_cast<int>(parsed.tokens.size());
    if (out_digits) *out_digits = parsed.digits();
  });
}

PerfuseError perfuse_frame_path(const char* pattern, int frame, const char* option, const char** out_path) {
  return guarded([&] {
    require(out_path != nullptr, "out_path is NULL");
    *out_path = nullptr;
    require(pattern != nullptr, "pattern is NULL");
    string_result() = perfuse::parse_frame_pattern(pattern, or_default(option, "path")).path(frame);
    *out_path = string_result().c_str();
  });
}

PerfuseError perfuse_padded_frame(int frame, int digits, const char** out_text) {
  return guarded([&] {
    require(out_text != nullptr, "out_text is NULL");
    *out_text = nullptr;
    if (digits < 0 || digits > 9) {
      throw Error(ErrorCode::kInvalidArgument, "digits " + std::to_string(digits) +
                                                   ": expected 0 (no padding) … 9 digits of zero padding");
    }
    string_result() = perfuse::padded_frame(frame, digits);
    *out_text = string_result().c_str();
  });
}

PerfuseError perfuse_sequence_plan(const int* frames, int frame_count, const int* output_counts,
                                   const char* const* outputs, int existing, const char* overwrite_hint,
                                   const char* skip_hint, int* out_actions) {
  return guarded([&] {
    require(frame_count >= 0, "frame_count must not be negative");
    require(frame_count == 0 || (frames != nullptr && output_counts != nullptr && out_actions != nullptr),
            "frames, output_counts and out_actions must not be NULL");
    perfuse::OutputPolicy policy;
    switch (existing) {
      case PERFUSE_EXISTING_REFUSE:
        policy.existing = perfuse::ExistingOutput::kRefuse;
        break;
      case PERFUSE_EXISTING_OVERWRITE:
        policy.existing = perfuse::ExistingOutput::kOverwrite;
        break;
      case PERFUSE_EXISTING_SKIP:
        policy.existing = perfuse::ExistingOutput::kSkip;
        break;
      default:
        throw Error(ErrorCode::kInvalidArgument,
                    "existing is " + std::to_string(existing) +
                        ", not a PerfuseExistingOutput (0 refuse, 1 overwrite, 2 skip)");
    }
    if (overwrite_hint) policy.overwrite_flag = overwrite_hint;
    policy.offers_skip = skip_hint != nullptr;
    if (skip_hint) policy.skip_flag = skip_hint;
    std::vector<perfuse::FrameOutputs> batch(static_cast<std::size_t>(frame_count));
    std::size_t next = 0;
    for (int i = 0; i < frame_count; ++i) {
      if (output_counts[i] < 0) {
        throw Error(ErrorCode::kInvalidArgument, "output_counts[" + std::to_string(i) + "] is negative");
      }
      batch[i].frame = frames[i];
      for (int k = 0; k < output_counts[i]; ++k, ++next) {
        require(outputs != nullptr, "outputs is NULL");
        if (!outputs[next]) {
          throw Error(ErrorCode::kInvalidArgument, "outputs[" + std::to_string(next) + "] is NULL");
        }
        batch[i].outputs.emplace_back(outputs[next]);  // bytes as given (POSIX paths)
      }
    }
    const std::vector<perfuse::FrameAction> plan = perfuse::plan_frames(batch, policy);
    for (int i = 0; i < frame_count; ++i)
      out_actions[i] = plan[i] == perfuse::FrameAction::kSkip ? PERFUSE_FRAME_SKIP : PERFUSE_FRAME_WRITE;
  });
}

}  // extern "C"
