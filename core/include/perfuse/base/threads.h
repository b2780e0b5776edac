// perfuse/base/threads.h — one thread count for the whole core.
//
// Core operations take `nthreads` (0 = the process default, as in OpenImageIO's ImageBufAlgo). The
// process default is every core, or what set_default_threads() (the CLI's --threads) chose.
#pragma once

namespace perfuse {

// Sets the process-wide thread count for oneTBB and OpenImageIO. 0 restores "all cores".
void set_default_threads(int nthreads);
int default_threads();

}  // namespace perfuse
