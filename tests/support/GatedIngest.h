/// @brief An ingest the test holds at a gate: a shell script that waits on a FIFO beside the
/// job's store (`<store>.gate`), then runs the real lightbox-ingest with the same arguments. It
/// lets a test act while a job is known to be running (stop the server under it, fill the cap)
/// without guessing how long an ingest takes.
#pragma once

#include "TestData.h"

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

namespace lightbox::test {

/// Writes the script into `dir` and returns it (for --ingest-binary / ingestBinary). The
/// script's `read` blocks in the shell itself, so a SIGTERM to it leaves no child behind.
inline std::filesystem::path writeGatedIngest(const std::filesystem::path& dir) {
    const std::filesystem::path script = dir / "gated-ingest.sh";
    std::ofstream(script) << "#!/bin/sh\n"
                             "prev=\nfor a in \"$@\"; do [ \"$prev\" = -o ] && store=$a; prev=$a; done\n"
                             "mkfifo \"$store.gate.tmp\" && mv \"$store.gate.tmp\" \"$store.gate\"\n"
                             "read -r _ < \"$store.gate\" || true\n"
                             "rm -f \"$store.gate\"\n"
                             "exec "
                          << (binDir() / "lightbox-ingest").string() << " \"$@\"\n";
    std::filesystem::permissions(script, std::filesystem::perms::owner_all);
    return script;
}

/// Waits until job `job`'s gate exists in `dataDir` (its child runs, held); the bound is only a
/// failure's. False if it never appears.
inline bool waitForGate(const std::filesystem::path& dataDir, const std::string& job) {
    const auto gate = dataDir / (job + ".lbx.gate");
    for (int i = 0; i < 6000 && !std::filesystem::exists(gate); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return std::filesystem::exists(gate);
}

/// Lets the held job run: opening the FIFO waits for its reader, closing it is the reader's EOF.
inline bool openGate(const std::filesystem::path& dataDir, const std::string& job) {
    const int fd = ::open((dataDir / (job + ".lbx.gate")).c_str(), O_WRONLY);
    if (fd < 0) return false;
    ::close(fd);
    return true;
}

}  // namespace lightbox::test
