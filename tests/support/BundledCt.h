/// @brief The bundled abdomen CT ingested into a store by the real lightbox-ingest, for tests.
#pragma once

#include "Subprocess.h"
#include "TestData.h"

#include <filesystem>
#include <string>
#include <vector>

namespace lightbox::test {

inline std::filesystem::path bundledCtDicom() { return dataDir() / "dicom/ct-abdomen-philips"; }

/// Ingests the bundled CT into dir/ct.lbx (extra options appended) and returns the store path;
/// the result's exit code and stderr are in `result`.
inline std::filesystem::path ingestBundledCt(const std::filesystem::path& dir,
                                             const std::vector<std::string>& extra,
                                             ProcessResult& result) {
    const auto store = dir / "ct.lbx";
    std::vector<std::string> args{(binDir() / "lightbox-ingest").string(), bundledCtDicom().string(),
                                  "-o", store.string(), "--threads", "2", "--progress", "none"};
    args.insert(args.end(), extra.begin(), extra.end());
    result = runProcess(args, dir);
    return store;
}

}  // namespace lightbox::test
