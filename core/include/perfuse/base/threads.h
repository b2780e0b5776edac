// perfuse/base/threads.h — one thread count for the whole core.
//
// Core operations take `nthreads` (0 = the process default, as in OpenImageIO's ImageBufAlgo). The
// process default is every core, or what set_default_threads() (the CLI's --threads) chose.
#pragma once

namespace perfuse {

// Sets the process-wide thread count of the core's parallel work (and, in libperfuse, of OpenImageIO's
// reads and writes). 0 restores "all cores".
void set_default_threads(int nthreads);
// The thread count parallel work uses when given nthreads = 0: the set count, else every core.
int default_threads();
// What set_default_threads() last set: 0 when "all cores".
int requested_threads();

}  // namespace perfuse
