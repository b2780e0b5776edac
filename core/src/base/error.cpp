#include "perfuse/base/error.h"

namespace perfuse {

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid argument";
    case ErrorCode::kFileNotFound:
      return "file not found";
    case ErrorCode::kFileRead:
      return "cannot read file";
    case ErrorCode::kFileWrite:
      return "cannot write file";
    case ErrorCode::kChannelNotFound:
      return "channel not found";
    case ErrorCode::kColorSpace:
      return "colour space error";
    case ErrorCode::kOutOfMemory:
      return "out of memory";
    case ErrorCode::kInternal:
      return "internal error";
  }
  return "unknown error";
}

}  // namespace perfuse
