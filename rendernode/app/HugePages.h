/// @brief Transparent huge pages for the node's host memory: llvmpipe's texture atlases.
#pragma once

#include <cstdint>
#include <string>

namespace lightbox::node {

/// What the kernel and glibc do about transparent huge pages for this process.
struct HugePageState {
    std::string kernelMode;   ///< "always", "madvise", "never", or "" when unknown
    std::string glibcTunables;   ///< the process's GLIBC_TUNABLES ("" when unset)
    bool mallocHugetlb = false;  ///< it sets glibc.malloc.hugetlb to 1 or 2
    std::uint64_t anonHugeBytes = 0;  ///< AnonHugePages of /proc/self/smaps_rollup
};
HugePageState hugePageState();

/// llvmpipe zero-fills each texture atlas when it is created, so a pool's first frame faults
/// in all of its memory: 1.4 s for the bundled CT's lit working set (517 MB) on this VM, in
/// 4 KiB pages. With glibc's hugetlb tunable, malloc asks for transparent huge pages: 0.3-0.9 s.
/// glibc reads tunables only when a process starts, so this re-executes the process once with
/// the tunable added, when the kernel's mode is "madvise" (with "always" the pages are huge
/// already) and GLIBC_TUNABLES lacks it. LIGHTBOX_HUGE_PAGES=0 turns it off. Call first thing
/// in main(); it returns when it does not re-execute, or when exec fails.
void restartWithHugePagesIfUseful(char** argv);

}  // namespace lightbox::node
