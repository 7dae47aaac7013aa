#pragma once
// mmap's failure value as a typed constant: MAP_FAILED is a C-style cast, which -Wold-style-cast
// rejects at every comparison; it is silenced here once.
#include <sys/mman.h>

namespace ave::devices::rig {

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"
inline void* const map_failed = MAP_FAILED;
#pragma GCC diagnostic pop

} // namespace ave::devices::rig
