#include "app/NiftiExport.h"

#include "lightbox/brick/AtomicFile.h"
#include "lightbox/brick/StoreVerifier.h"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <unistd.h>

namespace lightbox::ingest {

namespace {
// The NIfTI-1 header, field for field (348 bytes, native byte order).
#pragma pack(push, 1)
struct Nifti1Header {
    std::int32_t sizeof_hdr = 348;
    char data_type[10]{};
    char db_name[18]{};
    std::int32_t extents = 0;
    std::int16_t session_error = 0;
    char regular = 'r';
    char dim_info = 0;
    std::int16_t dim[8]{};
    float intent_p1 = 0, intent_p2 = 0, intent_p3 = 0;
    std::int16_t intent_code = 0;
    std::int16_t datatype = 0;
    std::int16_t bitpix = 0;
    std::int16_t slice_start = 0;
    float pixdim[8]{};
    float vox_offset = 352;
    float scl_slope = 1, scl_inter = 0;
    std::int16_t slice_end = 0;
    char slice_code = 0;
    char xyzt_units = 2;  // millimetres
    float cal_max = 0, cal_min = 0;
    float slice_duration = 0;
    float toffset = 0;
    std::int32_t glmax = 0, glmin = 0;
    char descrip[80]{};
    char aux_file[24]{};
    std::int16_t qform_code = 0, sform_code = 0;
    float quatern_b = 0, quatern_c = 0, quatern_d = 0;
    float qoffset_x = 0, qoffset_y = 0, qoffset_z = 0;
    float srow_x[4]{}, srow_y[4]{}, srow_z[4]{};
    char intent_name[16]{};
    char magic[4] = {'n', '+', '1', '\0'};
};
#pragma pack(pop)
static_assert(sizeof(Nifti1Header) == 348);

/// Quaternion of a rotation with qfac for a left-handed frame, as the NIfTI-1 standard defines.
void setQuaternion(Nifti1Header& h, std::array<double, 9> r) {
    double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                 r[2] * (r[3] * r[7] - r[4] * r[6]);
    const double qfac = det < 0 ? -1.0 : 1.0;
    if (det < 0)
        for (int row = 0; row < 3; ++row) r[row * 3 + 2] = -r[row * 3 + 2];
    double a = r[0] + r[4] + r[8] + 1.0, b, c, d;
    if (a > 0.5) {
        a = 0.5 * std::sqrt(a);
        b = 0.25 * (r[7] - r[5]) / a;
        c = 0.25 * (r[2] - r[6]) / a;
        d = 0.25 * (r[3] - r[1]) / a;
    } else {
        const double xd = 1.0 + r[0] - (r[4] + r[8]), yd = 1.0 + r[4] - (r[0] + r[8]),
                     zd = 1.0 + r[8] - (r[0] + r[4]);
        if (xd > 1.0) {
            b = 0.5 * std::sqrt(xd);
            c = 0.25 * (r[1] + r[3]) / b;
            d = 0.25 * (r[2] + r[6]) / b;
            a = 0.25 * (r[7] - r[5]) / b;
        } else if (yd > 1.0) {
            c = 0.5 * std::sqrt(yd);
            b = 0.25 * (r[1] + r[3]) / c;
            d = 0.25 * (r[5] + r[7]) / c;
            a = 0.25 * (r[2] - r[6]) / c;
        } else {
            d = 0.5 * std::sqrt(zd);
            b = 0.25 * (r[2] + r[6]) / d;
            c = 0.25 * (r[5] + r[7]) / d;
            a = 0.25 * (r[3] - r[1]) / d;
        }
        if (a < 0) b = -b, c = -c, d = -d;
    }
    h.quatern_b = static_cast<float>(b);
    h.quatern_c = static_cast<float>(c);
    h.quatern_d = static_cast<float>(d);
    h.pixdim[0] = static_cast<float>(qfac);
}
}  // namespace

void exportNifti(const brick::BrickStoreReader& reader, int level, brick::Channel channel,
                 const std::filesystem::path& out) {
    if (level < 0 || level >= reader.layout().levelCount())
        throw brick::StoreError("level " + std::to_string(level) + " does not exist (the store has " +
                                std::to_string(reader.layout().levelCount()) + ")");
    const auto& m = reader.metadata();
    if (channel == brick::Channel::Label && !m.hasLabels)
        throw brick::StoreError("the store has no label channel");
    if (channel == brick::Channel::Gradient)
        throw brick::StoreError("gradients are not exported; extract scalar or label");
    const auto g = reader.layout().levelGeometry(m.geometry, level);

    Nifti1Header h;
    h.dim[0] = 3;
    for (int a = 0; a < 3; ++a) {
        if (g.dims[a] > 32767) throw brick::StoreError("level too large for NIfTI-1");
        h.dim[a + 1] = static_cast<std::int16_t>(g.dims[a]);
        h.pixdim[a + 1] = static_cast<float>(g.spacing[a]);
    }
    for (int a = 4; a < 8; ++a) h.dim[a] = 1;
    if (channel == brick::Channel::Label) {
        h.datatype = 512, h.bitpix = 16;  // uint16 ids, no rescale
        h.intent_code = 1002;             // NIFTI_INTENT_LABEL
    } else {
        switch (m.scalarType) {
        case brick::ScalarType::UInt8: h.datatype = 2, h.bitpix = 8; break;
        case brick::ScalarType::Int16: h.datatype = 4, h.bitpix = 16; break;
        case brick::ScalarType::UInt16: h.datatype = 512, h.bitpix = 16; break;
        case brick::ScalarType::Float32: h.datatype = 16, h.bitpix = 32; break;
        }
        h.scl_slope = static_cast<float>(m.rescaleSlope);
        h.scl_inter = static_cast<float>(m.rescaleIntercept);
    }
    // RAS = diag(-1,-1,1) * LPS.
    const double flip[3] = {-1, -1, 1};
    float* rows[3] = {h.srow_x, h.srow_y, h.srow_z};
    std::array<double, 9> rot{};
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            rot[r * 3 + c] = flip[r] * g.direction[r * 3 + c];
            rows[r][c] = static_cast<float>(rot[r * 3 + c] * g.spacing[c]);
        }
        rows[r][3] = static_cast<float>(flip[r] * g.origin[r]);
    }
    h.sform_code = 1;  // scanner anatomical
    h.qoffset_x = rows[0][3], h.qoffset_y = rows[1][3], h.qoffset_z = rows[2][3];
    // qform only holds rotations; a sheared grid keeps just the sform.
    double orth = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double dot = 0;
            for (int r = 0; r < 3; ++r) dot += g.direction[r * 3 + i] * g.direction[r * 3 + j];
            orth = std::max(orth, std::abs(dot - (i == j ? 1.0 : 0.0)));
        }
    if (orth < 1e-4) {
        h.qform_code = 1;
        setQuaternion(h, rot);
    } else {
        h.pixdim[0] = 1;
    }
    std::snprintf(h.descrip, sizeof h.descrip, "lightbox level %d", level);

    // An exclusive, unguessable temporary, renamed into place once whole.
    brick::TemporaryFile tmp;
    try {
        tmp = brick::createTemporaryBeside(out, 0640);
    } catch (const std::runtime_error& e) {
        throw brick::StoreError(e.what());
    }
    bool ok = true;
    const auto put = [&](const void* data, std::size_t size) {
        const auto* p = static_cast<const char*>(data);
        while (ok && size > 0) {
            const ssize_t n = ::write(tmp.fd, p, size);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) ok = false;
            else p += n, size -= std::size_t(n);
        }
    };
    put(&h, sizeof h);
    const char ext[4] = {0, 0, 0, 0};
    put(ext, 4);
    try {
        brick::decodeLevel(reader, level, channel,
                           [&](std::int64_t, std::int64_t, std::span<const std::byte> v) {
                               put(v.data(), v.size());
                           });
    } catch (...) {
        ::close(tmp.fd);
        std::error_code ec;
        std::filesystem::remove(tmp.path, ec);
        throw;
    }
    ok = ok && ::fsync(tmp.fd) == 0;
    ok = ::close(tmp.fd) == 0 && ok;
    if (!ok) {
        std::error_code ec;
        std::filesystem::remove(tmp.path, ec);
        throw brick::StoreError("cannot write " + out.string());
    }
    std::error_code ec;
    std::filesystem::rename(tmp.path, out, ec);
    if (ec) {
        std::filesystem::remove(tmp.path, ec);
        throw brick::StoreError("cannot write " + out.string() + ": " + ec.message());
    }
}

}  // namespace lightbox::ingest
