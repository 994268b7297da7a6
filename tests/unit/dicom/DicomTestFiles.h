/// @brief Test helpers: real CT slices copied and edited with DCMTK, and their pixels read
/// straight through DCMTK as the independent expectation.
#pragma once

#include "SourceValues.h"
#include "TestData.h"
#include "volume/VolumeSource.h"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::test {

struct CtSlice {
    std::filesystem::path path;
    double z = 0.0;
};

/// The Philips abdomen slices, sorted by ImagePositionPatient z (read with DCMTK).
inline const std::vector<CtSlice>& philipsSlices() {
    static const std::vector<CtSlice> slices = [] {
        std::vector<CtSlice> out;
        for (const auto& e :
             std::filesystem::directory_iterator(dataDir() / "dicom/ct-abdomen-philips")) {
            if (e.path().extension() != ".dcm") continue;
            DcmFileFormat ff;
            if (ff.loadFile(e.path().c_str()).bad()) continue;
            Float64 z = 0;
            if (ff.getDataset()->findAndGetFloat64(DCM_ImagePositionPatient, z, 2).good())
                out.push_back({e.path(), z});
        }
        std::sort(out.begin(), out.end(), [](auto& a, auto& b) { return a.z < b.z; });
        return out;
    }();
    return slices;
}

/// Loads in, lets edit change the dataset, saves to out (same transfer syntax).
inline void editDicom(const std::filesystem::path& in, const std::filesystem::path& out,
                      const std::function<void(DcmDataset&)>& edit) {
    DcmFileFormat ff;
    if (ff.loadFile(in.c_str()).bad()) throw std::runtime_error("cannot load " + in.string());
    ff.loadAllDataIntoMemory();
    if (edit) edit(*ff.getDataset());
    if (ff.saveFile(out.c_str(), ff.getDataset()->getOriginalXfer()).bad())
        throw std::runtime_error("cannot save " + out.string());
}

inline void putDoubles(DcmDataset& ds, const DcmTagKey& tag, const std::vector<double>& v) {
    std::ostringstream s;
    s.precision(10);
    for (std::size_t i = 0; i < v.size(); ++i) s << (i ? "\\" : "") << v[i];
    if (ds.putAndInsertString(tag, s.str().c_str()).bad())
        throw std::runtime_error("cannot write tag");
}

/// A numeric tag, or fallback when absent (DCMTK zeroes its output on failure).
inline double tagOr(DcmItem* item, const DcmTagKey& tag, double fallback, unsigned long pos = 0) {
    Float64 v = 0;
    return item && item->findAndGetFloat64(tag, v, pos).good() ? v : fallback;
}
inline long intTagOr(DcmItem* item, const DcmTagKey& tag, long fallback) {
    long v = 0;
    return item && item->findAndGetLongInt(tag, v).good() ? v : fallback;
}

/// Real values of an uncompressed 16-bit slice by the DICOM formula: BitsStored bits,
/// sign from PixelRepresentation, then RescaleSlope/Intercept.
inline std::vector<double> dcmtkRealPixels(const std::filesystem::path& file) {
    DcmFileFormat ff;
    if (ff.loadFile(file.c_str()).bad()) throw std::runtime_error("cannot load " + file.string());
    DcmDataset* ds = ff.getDataset();
    const long bitsStored = intTagOr(ds, DCM_BitsStored, 16);
    const long pixelRep = intTagOr(ds, DCM_PixelRepresentation, 0);
    const double slope = tagOr(ds, DCM_RescaleSlope, 1.0);
    const double intercept = tagOr(ds, DCM_RescaleIntercept, 0.0);
    const Uint16* px = nullptr;
    unsigned long n = 0;
    if (ds->findAndGetUint16Array(DCM_PixelData, px, &n).bad())
        throw std::runtime_error("no 16-bit pixel data in " + file.string());
    const unsigned mask = bitsStored >= 16 ? 0xFFFFu : (1u << bitsStored) - 1;
    std::vector<double> out(n);
    for (unsigned long i = 0; i < n; ++i) {
        double v = px[i] & mask;
        if (pixelRep == 1 && (px[i] & (1u << (bitsStored - 1)))) v -= double(mask) + 1;
        out[i] = slope * v + intercept;
    }
    return out;
}

}  // namespace lightbox::test
