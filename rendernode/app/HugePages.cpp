/// @brief restartWithHugePagesIfUseful and the process's huge-page state.
#include "app/HugePages.h"

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string_view>

namespace lightbox::node {

namespace {

std::string kernelThpMode() {
    std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string line;
    if (!std::getline(f, line)) return "";
    // The mode in use is the bracketed word: "always [madvise] never".
    const auto a = line.find('['), b = line.find(']');
    return a == std::string::npos || b == std::string::npos || b < a ? ""
                                                                     : line.substr(a + 1, b - a - 1);
}

constexpr std::string_view kHugetlb = "glibc.malloc.hugetlb=";

std::string tunablesNow() {
    const char* t = std::getenv("GLIBC_TUNABLES");
    return t ? t : "";
}

}  // namespace

HugePageState hugePageState() {
    HugePageState s;
    s.kernelMode = kernelThpMode();
    s.glibcTunables = tunablesNow();
    const auto at = s.glibcTunables.find(kHugetlb);
    s.mallocHugetlb =
        at != std::string::npos && s.glibcTunables.compare(at + kHugetlb.size(), 1, "0") != 0;
    std::ifstream f("/proc/self/smaps_rollup");
    for (std::string line; std::getline(f, line);)
        if (line.rfind("AnonHugePages:", 0) == 0) {
            std::istringstream in(line.substr(14));
            std::uint64_t kb = 0;
            in >> kb;
            s.anonHugeBytes = kb * 1024;
        }
    return s;
}

void restartWithHugePagesIfUseful(char** argv) {
    if (const char* off = std::getenv("LIGHTBOX_HUGE_PAGES"); off && std::string(off) == "0")
        return;
    const std::string tunables = tunablesNow();
    // An explicit hugetlb setting, even 0, is the user's; without madvise mode it does nothing.
    if (tunables.find(kHugetlb) != std::string::npos || kernelThpMode() != "madvise") return;
    const std::string next = (tunables.empty() ? "" : tunables + ":") + std::string(kHugetlb) + "1";
    if (::setenv("GLIBC_TUNABLES", next.c_str(), 1) != 0) return;
    ::execv("/proc/self/exe", argv);
    // exec failed (no /proc, say): go on with 4 KiB pages, and do not try again in children.
    if (!tunables.empty())
        ::setenv("GLIBC_TUNABLES", tunables.c_str(), 1);
    else
        ::unsetenv("GLIBC_TUNABLES");
}

}  // namespace lightbox::node
