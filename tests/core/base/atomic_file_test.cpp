#include "perfuse/base/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>

#include <fstream>

#include "perfuse/base/error.h"
#include "scratch_folder.h"

namespace fs = std::filesystem;

namespace {

class AtomicFileTest : public ::testing::Test {
 protected:
  static std::string contents(const fs::path& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  int entries(const fs::path&) const { return scratch_.entries(); }

  perfuse::testing::ScratchFolder scratch_;
  const fs::path folder_ = scratch_.path();
  const pid_t parent_ = ::getpid();
};

TEST_F(AtomicFileTest, WritesThroughATemporaryBesideTheTarget) {
  const fs::path target = folder_ / "out.txt";
  fs::path seen_temporary;
  perfuse::write_atomically(target, [&](const fs::path& temporary) {
    seen_temporary = temporary;
    EXPECT_EQ(temporary.parent_path(), target.parent_path());
    EXPECT_EQ(temporary.extension(), ".txt");
    EXPECT_FALSE(fs::exists(target)) << "the target must not appear before the write finished";
    std::ofstream(temporary) << "complete";
  });
  EXPECT_EQ(contents(target), "complete");
  EXPECT_FALSE(fs::exists(seen_temporary));
  EXPECT_EQ(entries(folder_), 1);
}

TEST_F(AtomicFileTest, AFailedWriteLeavesTheOldFileAndNoTemporary) {
  const fs::path target = folder_ / "keep.txt";
  std::ofstream(target) << "old contents";
  EXPECT_THROW(perfuse::write_atomically(target,
                                         [](const fs::path& temporary) {
                                           std::ofstream(temporary) << "half";
                                           throw std::runtime_error("interrupted");
                                         }),
               std::runtime_error);
  EXPECT_EQ(contents(target), "old contents");
  EXPECT_EQ(entries(folder_), 1) << "the temporary must be removed";
}

TEST_F(AtomicFileTest, NamesAMissingFolder) {
  const fs::path target = folder_ / "missing" / "out.txt";
  try {
    perfuse::write_atomically(target, [](const fs::path&) { FAIL() << "must not be called"; });
    FAIL() << "expected an error";
  } catch (const perfuse::Error& error) {
    EXPECT_EQ(error.code(), perfuse::ErrorCode::kFileWrite);
    EXPECT_NE(std::string(error.what()).find((folder_ / "missing").string()), std::string::npos)
        << error.what();
  }
}

TEST_F(AtomicFileTest, RefusesADirectoryAsTarget) {
  fs::create_directories(folder_ / "adir.exr");
  try {
    perfuse::check_writable_target(folder_ / "adir.exr");
    FAIL() << "expected an error";
  } catch (const perfuse::Error& error) {
    EXPECT_EQ(error.code(), perfuse::ErrorCode::kFileWrite);
    EXPECT_NE(std::string(error.what()).find("directory"), std::string::npos) << error.what();
  }
}

TEST_F(AtomicFileTest, RefusesAnUnwritableFolder) {
  fs::permissions(folder_, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                               fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  // Root may write anywhere, so as root the check runs in a child that drops to the "nobody" user.
  const pid_t child = ::geteuid() == 0 ? ::fork() : 0;
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) std::_Exit(3);
    int status = 2;
    try {
      perfuse::write_atomically(folder_ / "out.txt", [](const fs::path&) {});
    } catch (const perfuse::Error& error) {
      const bool named = std::string(error.what()).find("is not writable") != std::string::npos;
      status = error.code() == perfuse::ErrorCode::kFileWrite && named ? 0 : 1;
    }
    if (::getpid() != parent_) std::_Exit(status);
    EXPECT_EQ(status, 0);
    return;
  }
  int status = -1;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: wrong error, 2: no error, 3: could not drop privileges";
  EXPECT_FALSE(fs::exists(folder_ / "out.txt"));
}

}  // namespace
