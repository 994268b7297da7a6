/// @brief retainFreedMemory: mallopt settings that stop heap trim / refault churn.
#include "lightbox/transport/MallocTuning.h"

#include <malloc.h>

#include <algorithm>

namespace lightbox::transport {

bool retainFreedMemory(std::size_t trimThresholdBytes) {
    const int trim = static_cast<int>(std::min<std::size_t>(trimThresholdBytes, 1u << 30));
    bool ok = ::mallopt(M_TRIM_THRESHOLD, trim) == 1;
    // 32 MiB is glibc's largest mmap threshold on 64-bit: blobs and batches stay on the heap.
    ok = ::mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 && ok;
    ok = ::mallopt(M_TOP_PAD, 64 << 20) == 1 && ok;
    return ok;
}

}  // namespace lightbox::transport
