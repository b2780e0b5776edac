// The capture suite's library (perfuse::capture). Its components live in the folders beside this file.
#include "perfuse/base/version.h"

namespace perfuse::capture {

const char* library_version() {
  return perfuse::version_string();
}

}  // namespace perfuse::capture
