// perfuse/base/version.h — the library's version, as built.
#pragma once

namespace perfuse {

const char* version_string();  // "MAJOR.MINOR.PATCH"
int version_major();
int version_minor();
int version_patch();

}  // namespace perfuse
