#include "perfuse/base/error.h"

#include <gtest/gtest.h>

#include <string>

#include "perfuse/base/threads.h"
#include "perfuse/base/version.h"

TEST(Error, CarriesCodeAndMessage) {
  const perfuse::Error error(perfuse::ErrorCode::kChannelNotFound, "x.exr: no channel \"melanin\"");
  EXPECT_EQ(error.code(), perfuse::ErrorCode::kChannelNotFound);
  EXPECT_STREQ(error.what(), "x.exr: no channel \"melanin\"");
  EXPECT_STREQ(perfuse::error_code_name(perfuse::ErrorCode::kFileWrite), "cannot write file");
}

TEST(Version, StringMatchesNumbers) {
  const std::string expected = std::to_string(perfuse::version_major()) + "." +
                               std::to_string(perfuse::version_minor()) + "." +
                               std::to_string(perfuse::version_patch());
  EXPECT_EQ(expected, perfuse::version_string());
}

TEST(Threads, SetAndRestoreDefault) {
  perfuse::set_default_threads(1);
  EXPECT_EQ(perfuse::default_threads(), 1);
  perfuse::set_default_threads(0);
  EXPECT_GE(perfuse::default_threads(), 1);
  EXPECT_THROW(perfuse::set_default_threads(-3), perfuse::Error);
}
