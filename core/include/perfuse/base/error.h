// perfuse/base/error.h — the one exception type of the core.
//
// Bad input is the normal case for a capture tool: every core function validates what it is given and
// throws perfuse::Error with a message that names the file, channel or parameter and what was expected.
// The C API turns the code into its error enum and keeps the message as the last error; the CLI prints
// the message on one line and exits 1.
#pragma once

#include <stdexcept>
#include <string>

namespace perfuse {

// Kept in the same order as PerfuseError in perfuse.h (checked by a static_assert in the C API).
enum class ErrorCode {
  kInvalidArgument = 1,  // a parameter is out of range or malformed
  kFileNotFound = 2,     // an input path does not exist
  kFileRead = 3,         // an input exists but cannot be read or decoded (corrupt, a directory, ...)
  kFileWrite = 4,        // an output cannot be written (folder missing or unwritable, disk full, ...)
  kChannelNotFound = 5,  // a named channel is not in the file or map
  kColorSpace = 6,       // an unknown colour space or a bad OpenColorIO config
  kOutOfMemory = 7,
  kInternal = 8,  // a broken invariant: a bug in Perfuse
};

const char* error_code_name(ErrorCode code);

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const noexcept { return code_; }

 private:
  ErrorCode code_;
};

}  // namespace perfuse
