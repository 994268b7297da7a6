/// @brief Process-wide glibc malloc settings for blob streaming: keep freed buffers instead of
/// returning them to the kernel after every blob.
#pragma once

#include <cstddef>

namespace lightbox::transport {

/// Blob-sized buffers (tens to hundreds of KiB) are allocated and freed for every blob on both
/// sides of the brick stream; with glibc's defaults each free trims the heap and each allocation
/// faults fresh pages in again, which costs 2-3x throughput on this VM
/// (docs/benchmarks/cluster/brick-service.md). Call once at the start of main() in
/// lightbox-server and lightbox-node: freed memory up to `trimThresholdBytes` per arena stays
/// in the process. Same effect without code: GLIBC_TUNABLES=glibc.malloc.trim_threshold=
/// 536870912:glibc.malloc.mmap_threshold=33554432:glibc.malloc.top_pad=67108864.
/// Returns false if glibc refused a setting.
bool retainFreedMemory(std::size_t trimThresholdBytes = std::size_t{512} << 20);

}  // namespace lightbox::transport
