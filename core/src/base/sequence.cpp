// sequence.cpp — frame-path patterns, the output policy and per-frame failures (perfuse/base/sequence.h).
#include "perfuse/base/sequence.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <system_error>

namespace fs = std::filesystem;

namespace perfuse {

// ---- Frame-path patterns -----------------------------------------------------------------------------

namespace {

bool is_digit(char c) {
  return std::isdigit(static_cast<unsigned char>(c)) != 0;
}

struct Token {
  std::size_t begin = 0, end = 0;  // [begin, end) in the path
  FramePattern::Style style = FramePattern::Style::kNone;
  int digits = 0;
};

// Every token of `path`, in order (a %% is skipped: it is a literal '%').
std::vector<Token> find_tokens(std::string_view path, std::string_view option) {
  std::vector<Token> tokens;
  for (std::size_t i = 0; i < path.size();) {
    const char c = path[i];
    if (c == '%') {
      if (i + 1 < path.size() && path[i + 1] == '%') {
        i += 2;
        continue;
      }
      std::size_t k = i + 1;
      while (k < path.size() && is_digit(path[k]))
        ++k;
      if (k < path.size() && path[k] == 'd') {
        const std::string_view spec = path.substr(i + 1, k - i - 1);
        int digits = 0;
        if (!spec.empty()) {
          if (spec.front() != '0' || spec.size() == 1 || spec.size() > 2) {
            throw Error(ErrorCode::kInvalidArgument,
                        fmt::format("{} \"{}\": \"%{}d\" is not a frame token Perfuse reads: write %0Nd "
                                    "(zero-padded to N = 1 … 9 digits), %d, #### or $F4",
                                    option, path, spec));
          }
          digits = spec[1] - '0';
          if (digits == 0) {
            throw Error(ErrorCode::kInvalidArgument,
                        fmt::format("{} \"{}\": \"%00d\" pads to no digits: write %d", option, path));
          }
        }
        tokens.push_back({i, k + 1, FramePattern::Style::kPrintf, digits});
        i = k + 1;
        continue;
      }
      ++i;  // a '%' that starts no token is a character of the path
      continue;
    }
    if (c == '#') {
      std::size_t k = i;
      while (k < path.size() && path[k] == '#')
        ++k;
      const int run = static_cast<int>(k - i);
      tokens.push_back({i, k, FramePattern::Style::kHashes, run == 1 ? 0 : run});
      i = k;
      continue;
    }
    if (c == '$' && i + 1 < path.size() && path[i + 1] == 'F') {
      std::size_t k = i + 2;
      while (k < path.size() && is_digit(path[k]))
        ++k;
      const bool letter_follows =
          k < path.size() && (std::isalpha(static_cast<unsigned char>(path[k])) || path[k] == '_');
      if (k == i + 2 && letter_follows) {  // $FOO: another variable, not the frame
        i = k;
        continue;
      }
      const std::string_view spec = path.substr(i + 2, k - i - 2);
      if (spec.size() > 1 || (spec.size() == 1 && spec[0] == '0')) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("{} \"{}\": \"$F{}\": expected $F or $F1 … $F9 (digits of zero padding)",
                                option, path, spec));
      }
      tokens.push_back({i, k, FramePattern::Style::kHoudini, spec.empty() ? 0 : spec[0] - '0'});
      i = k;
      continue;
    }
    ++i;
  }
  return tokens;
}

std::string unescape_percent(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    out += text[i];
    if (text[i] == '%' && i + 1 < text.size() && text[i + 1] == '%') ++i;
  }
  return out;
}

}  // namespace

std::string padded_frame(int frame, int digits) {
  if (digits <= 0) return fmt::format("{}", frame);
  return fmt::format("{:0{}d}", frame, digits);  // fmt, as printf, puts the sign before the zeros
}

std::string FramePattern::path(int frame) const {
  if (!has_frame()) return source;
  std::string out = literals.front();
  for (std::size_t t = 0; t < tokens.size(); ++t)
    out += padded_frame(frame, tokens[t].digits) + literals[t + 1];
  return out;
}

FramePattern parse_frame_pattern(std::string_view path, std::string_view option) {
  const std::vector<Token> tokens = find_tokens(path, option);
  FramePattern pattern;
  pattern.source = std::string(path);
  if (tokens.empty()) return pattern;
  std::size_t at = 0;
  for (const Token& t : tokens) {
    pattern.literals.push_back(unescape_percent(path.substr(at, t.begin - at)));
    pattern.tokens.push_back({t.style, t.digits, std::string(path.substr(t.begin, t.end - t.begin))});
    at = t.end;
  }
  pattern.literals.push_back(unescape_percent(path.substr(at)));
  return pattern;
}

bool has_frame_token(std::string_view path) {
  try {
    return parse_frame_pattern(path).has_frame();
  } catch (const Error&) {
    return false;
  }
}

// ---- The output policy -----------------------------------------------------------------------------

OutputPolicy OutputPolicy::from_flags(bool overwrite, bool skip_existing, bool offers_skip) {
  if (overwrite && skip_existing)
    throw Error(ErrorCode::kInvalidArgument, "--overwrite and --skip-existing exclude each other");
  OutputPolicy policy;
  policy.existing = overwrite       ? ExistingOutput::kOverwrite
                    : skip_existing ? ExistingOutput::kSkip
                                    : ExistingOutput::kRefuse;
  policy.offers_skip = offers_skip || skip_existing;
  return policy;
}

namespace {

bool output_exists(const fs::path& path) {
  std::error_code ec;
  return fs::exists(fs::symlink_status(path, ec)) || fs::exists(path, ec);
}

// The folder an output goes into must be there: a missing folder fails now, not after the long part.
void check_folder(const fs::path& output) {
  if (output.empty()) throw Error(ErrorCode::kFileWrite, "output path is empty");
  const fs::path folder = output.parent_path().empty() ? fs::path(".") : output.parent_path();
  std::error_code ec;
  if (!fs::exists(folder, ec)) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("cannot write {}: folder {} does not exist", output.string(), folder.string()));
  }
  if (!fs::is_directory(folder, ec)) {
    throw Error(ErrorCode::kFileWrite,
                fmt::format("cannot write {}: {} is not a folder", output.string(), folder.string()));
  }
}

[[noreturn]] void refuse(const fs::path& first, std::size_t more, const OutputPolicy& policy) {
  throw Error(
      ErrorCode::kFileWrite,
      fmt::format(
          "{} already exists{}: pass {} to replace it{}", first.string(),
          more == 0 ? "" : fmt::format(" (and {} more output{} of this run)", more, more == 1 ? "" : "s"),
          policy.overwrite_flag, policy.offers_skip ? " or " + policy.skip_flag + " to keep it" : ""));
}

// The first existing output is named; the others are counted.
void note_existing(const fs::path& output, const fs::path** first, std::size_t* more) {
  if (*first)
    ++*more;
  else
    *first = &output;
}

}  // namespace

void check_outputs(const std::vector<fs::path>& outputs, const OutputPolicy& policy) {
  if (policy.existing == ExistingOutput::kRefuse) {
    const fs::path* first = nullptr;
    std::size_t more = 0;
    for (const fs::path& output : outputs)
      if (output_exists(output)) note_existing(output, &first, &more);
    if (first) refuse(*first, more, policy);
  }
  for (const fs::path& output : outputs)
    check_folder(output);
}

std::vector<FrameAction> plan_frames(const std::vector<FrameOutputs>& frames, const OutputPolicy& policy) {
  std::vector<FrameAction> plan(frames.size(), FrameAction::kWrite);
  const fs::path* first = nullptr;
  std::size_t more = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const auto& outputs = frames[f].outputs;
    std::size_t present = 0;
    for (const fs::path& output : outputs) {
      if (!output_exists(output)) continue;
      ++present;
      if (policy.existing == ExistingOutput::kRefuse) note_existing(output, &first, &more);
    }
    if (policy.existing == ExistingOutput::kSkip && !outputs.empty() && present == outputs.size())
      plan[f] = FrameAction::kSkip;
  }
  if (first) refuse(*first, more, policy);
  for (std::size_t f = 0; f < frames.size(); ++f)
    if (plan[f] == FrameAction::kWrite)
      for (const fs::path& output : frames[f].outputs)
        check_folder(output);
  return plan;
}

// ---- Per-frame failures and the exit code ----------------------------------------------------------

const char* frame_status_name(FrameStatus status) {
  switch (status) {
    case FrameStatus::kWritten:
      return "written";
    case FrameStatus::kSkipped:
      return "skipped";
    case FrameStatus::kFailed:
      return "failed";
  }
  return "?";
}

std::size_t SequenceReport::count(FrameStatus status) const {
  return static_cast<std::size_t>(std::count_if(
      frames_.begin(), frames_.end(), [status](const FrameResult& r) { return r.status == status; }));
}

std::vector<FrameResult> SequenceReport::failures() const {
  std::vector<FrameResult> failed;
  std::copy_if(frames_.begin(), frames_.end(), std::back_inserter(failed),
               [](const FrameResult& r) { return r.status == FrameStatus::kFailed; });
  return failed;
}

std::string SequenceReport::summary() const {
  std::string text =
      fmt::format("{} written, {} skipped", count(FrameStatus::kWritten), count(FrameStatus::kSkipped));
  if (const std::size_t failed = count(FrameStatus::kFailed)) text += fmt::format(", {} failed", failed);
  return text;
}

void SequenceReport::throw_if_failed() const {
  const std::vector<FrameResult> failed = failures();
  if (failed.empty()) return;
  constexpr std::size_t kListed = 5;
  std::string list;
  for (std::size_t i = 0; i < failed.size() && i < kListed; ++i)
    list += fmt::format("{}frame {}: {}", i ? "; " : "", failed[i].frame, failed[i].message);
  if (failed.size() > kListed) list += fmt::format("; … and {} more", failed.size() - kListed);
  throw Error(failed.front().code,
              fmt::format("{} of {} frames failed: {}", failed.size(), frames_.size(), list));
}

SequenceReport run_frames(const std::vector<FrameOutputs>& frames, const std::vector<FrameAction>& plan,
                          const std::function<void(std::size_t index)>& work, const FrameCallback& on_frame) {
  if (plan.size() != frames.size()) {
    throw Error(ErrorCode::kInternal,
                fmt::format("run_frames: a plan of {} actions for {} frames", plan.size(), frames.size()));
  }
  SequenceReport report;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const auto start = std::chrono::steady_clock::now();
    FrameResult result;
    result.frame = frames[f].frame;
    if (plan[f] == FrameAction::kSkip) {
      result.status = FrameStatus::kSkipped;
    } else {
      try {
        work(f);
      } catch (const Error& error) {
        result.status = FrameStatus::kFailed;
        result.message = error.what();
        result.code = error.code();
      }
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    report.add(result);
    if (on_frame) on_frame(report.frames().back(), f + 1, frames.size());
  }
  return report;
}

}  // namespace perfuse
