// perfuse/base/sequence.h — the conventions every per-frame tool shares, written once.
//
//   frame lists          "1-150", "1-150x2", "1,3,5-9": parse_frame_list (perfuse/base/frame_list.h)
//   frame-path patterns  where the frame number goes in a path: "%04d", "####", "$F4"  (FramePattern)
//   the output policy    an existing output is refused unless --overwrite; --skip-existing keeps it in
//                        per-frame batches                                              (OutputPolicy)
//   per-frame failures   a batch goes on past a failed frame, lists it, and exits 1     (SequenceReport)
//
// The CLI's verbs, the farm and the host bakes use these, so a frame pattern or a rerun means the same
// everywhere. Errors are perfuse::Error naming the path or option and what was expected; nothing here
// touches pixels or threads (it is part of the host runtime too).
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "perfuse/base/error.h"
#include "perfuse/base/frame_list.h"

namespace perfuse {

// ---- Frame-path patterns ---------------------------------------------------------------------------
//
// A frame token in a path stands for the frame number; each spelling has one meaning:
//   %d     the frame with as many digits as it has             frame 7: "7",     frame 1234: "1234"
//   %0Nd   zero-padded to N digits (printf), N = 1 … 9         %04d:    "0007",  "1234", 12345: "12345"
//   #…#    one '#' per digit, zero-padded (Nuke, Maya)         ####:    "0007";  a single #: as %d
//   $F     the frame, as %d (Houdini)                          $F4:     "0007" (as %04d); $F: "7"
//   %%     a literal '%' (only in a path that has a token)
// A path may hold several tokens (a folder and a file per frame: "f####/mesh_####.obj"); each is the
// same frame, with its own padding. A negative frame keeps its sign in front of the padding, as printf
// does (-7 with %04d: "-007"). Refused, naming the option: %Nd without the 0 (printf pads it with
// spaces; write %0Nd), %00d, $F0 and $F with more than one digit. "$F" followed by a letter ("$FOO") is
// not a token. A path without a token is one file, used exactly as written.
struct FramePattern {
  enum class Style { kNone, kPrintf, kHashes, kHoudini };
  struct Token {
    Style style = Style::kNone;
    int digits = 0;    // zero-padded to this many digits; 0: no padding
    std::string text;  // as written: "%04d", "####", "$F4"
  };

  std::string source;                 // the path as written
  std::vector<std::string> literals;  // the text around the tokens (%% made %): tokens.size() + 1 pieces
  std::vector<Token> tokens;

  bool has_frame() const { return !tokens.empty(); }
  // The path of `frame`; without a token, the path as written.
  std::string path(int frame) const;
  // The first token as written ("%04d", "####", "$F4"); empty without one.
  std::string token() const { return tokens.empty() ? std::string() : tokens.front().text; }
  // The first token's digits of padding (0: none, or no token).
  int digits() const { return tokens.empty() ? 0 : tokens.front().digits; }
  Style style() const { return tokens.empty() ? Style::kNone : tokens.front().style; }
};

// Reads the tokens of `path`; `option` (e.g. "--out") is named in errors.
FramePattern parse_frame_pattern(std::string_view path, std::string_view option = "path");
// Whether `path` holds a frame token (false where parse_frame_pattern would throw, too).
bool has_frame_token(std::string_view path);
// `frame` with at least `digits` digits, zero-padded, sign first ("-007"); digits 0: no padding.
std::string padded_frame(int frame, int digits);

// ---- The output policy -------------------------------------------------------------------------------

enum class ExistingOutput {
  kRefuse,     // an output that exists is an error (the default: nothing is replaced unasked)
  kOverwrite,  // --overwrite: replaced (atomically, by the writer)
  kSkip,       // --skip-existing (per-frame batches): a frame whose outputs all exist is left as it is
};

struct OutputPolicy {
  ExistingOutput existing = ExistingOutput::kRefuse;
  bool offers_skip = false;  // the verb has --skip-existing (named in the refusal)
  // How the refusal names the ways out: the CLI's flags, or a host's own words (the C API's hints,
  // e.g. existing="overwrite" in perfuse.host.bake_sequence).
  std::string overwrite_flag = "--overwrite";
  std::string skip_flag = "--skip-existing";

  // From a verb's flags. Both flags: Error(kInvalidArgument) "--overwrite and --skip-existing exclude
  // each other".
  static OutputPolicy from_flags(bool overwrite, bool skip_existing = false, bool offers_skip = false);
};

// The outputs of a single run (one call, every file it will write, folders included), checked before
// the long part: under kRefuse, an output that exists is Error(kFileWrite) "PATH already exists (and N
// more outputs of this run): pass --overwrite to replace it[ or --skip-existing to keep it]" (the policy's
// overwrite_flag and skip_flag). Every output
// must also be writable: its folder exists and is a folder (Error(kFileWrite) naming both otherwise).
// Under kSkip an existing output is not an error (the caller skips it).
void check_outputs(const std::vector<std::filesystem::path>& outputs, const OutputPolicy& policy);
inline void check_output(const std::filesystem::path& output, const OutputPolicy& policy) {
  check_outputs({output}, policy);
}

// ---- Per-frame batches -----------------------------------------------------------------------------

struct FrameOutputs {
  int frame = 0;
  std::vector<std::filesystem::path> outputs;  // every file this frame writes
};

enum class FrameAction { kWrite, kSkip };

// What to do with each frame, decided before anything is written:
//   kRefuse     an output of any frame exists: Error(kFileWrite) as check_outputs (names the first)
//   kOverwrite  every frame is written
//   kSkip       a frame whose outputs all exist is skipped; one with only some (an interrupted run) is
//               written again, whole
// Outputs to be written are checked writable as in check_outputs.
std::vector<FrameAction> plan_frames(const std::vector<FrameOutputs>& frames, const OutputPolicy& policy);

// ---- Per-frame failures and the exit code ------------------------------------------------------------

enum class FrameStatus { kWritten, kSkipped, kFailed };
const char* frame_status_name(FrameStatus status);  // "written", "skipped", "failed"

struct FrameResult {
  int frame = 0;
  FrameStatus status = FrameStatus::kWritten;
  std::string message;  // why it failed; empty otherwise
  ErrorCode code = ErrorCode::kInvalidArgument;
  double seconds = 0;
};

class SequenceReport {
 public:
  void add(FrameResult result) { frames_.push_back(std::move(result)); }
  const std::vector<FrameResult>& frames() const { return frames_; }
  std::size_t count(FrameStatus status) const;
  std::vector<FrameResult> failures() const;
  // 0 when no frame failed, else 1 (the CLI's "failed"; bad usage is 2 and never reaches a batch).
  int exit_code() const { return count(FrameStatus::kFailed) > 0 ? 1 : 0; }
  // "12 written, 3 skipped, 1 failed".
  std::string summary() const;
  // When a frame failed: Error (the first failure's code) "N of M frames failed: frame 3: …; frame 7: …"
  // (the first five listed, then how many more).
  void throw_if_failed() const;

 private:
  std::vector<FrameResult> frames_;
};

// Called after each frame: its result, how many frames are done, and of how many.
using FrameCallback = std::function<void(const FrameResult&, std::size_t done, std::size_t total)>;

// Runs `work(index)` for every frame the plan writes, in order; skipped frames are reported as such. A
// perfuse::Error from one frame is that frame's failure and the next frame still runs (any other
// exception propagates: a bug, not bad input). The caller ends with report.throw_if_failed().
SequenceReport run_frames(const std::vector<FrameOutputs>& frames, const std::vector<FrameAction>& plan,
                          const std::function<void(std::size_t index)>& work,
                          const FrameCallback& on_frame = {});

}  // namespace perfuse
