// expect_error(call, fragment): runs `call`, expecting a perfuse::Error whose message holds `fragment`
// (the tests' check that an error names the file, option or value and what was expected).
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "perfuse/base/error.h"

namespace perfuse::testing {

template <class Call>
void expect_error(Call call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "expected an error containing: " << fragment;
  } catch (const perfuse::Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

}  // namespace perfuse::testing
