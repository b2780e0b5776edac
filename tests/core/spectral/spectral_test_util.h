// Helpers shared by the spectral tests.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "perfuse/base/error.h"

namespace perfuse::testing {

// The message of the perfuse::Error that `body` throws with `code`; fails the test otherwise.
inline std::string error_message(const std::function<void()>& body,
                                 ErrorCode code = ErrorCode::kInvalidArgument) {
  try {
    body();
  } catch (const Error& error) {
    EXPECT_EQ(static_cast<int>(error.code()), static_cast<int>(code)) << error.what();
    return error.what();
  }
  ADD_FAILURE() << "expected a perfuse::Error";
  return "";
}

}  // namespace perfuse::testing
