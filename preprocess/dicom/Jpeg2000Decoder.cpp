/// @brief Decodes one JPEG 2000 frame (codestream or JP2 file) with OpenJPEG.
#include "dicom/Jpeg2000Decoder.h"

#include <openjpeg.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace lightbox::dicom {
namespace {

struct MemoryStream {
    const std::uint8_t* data;
    std::size_t size;
    std::size_t pos;
};

OPJ_SIZE_T readCallback(void* buffer, OPJ_SIZE_T bytes, void* user) {
    auto* s = static_cast<MemoryStream*>(user);
    if (s->pos >= s->size) return static_cast<OPJ_SIZE_T>(-1);
    const std::size_t n = std::min<std::size_t>(bytes, s->size - s->pos);
    std::memcpy(buffer, s->data + s->pos, n);
    s->pos += n;
    return n;
}

OPJ_OFF_T skipCallback(OPJ_OFF_T bytes, void* user) {
    auto* s = static_cast<MemoryStream*>(user);
    if (bytes < 0) {
        const auto back = std::min<std::size_t>(static_cast<std::size_t>(-bytes), s->pos);
        s->pos -= back;
        return -static_cast<OPJ_OFF_T>(back);
    }
    const auto fwd = std::min<std::size_t>(static_cast<std::size_t>(bytes), s->size - s->pos);
    s->pos += fwd;
    return static_cast<OPJ_OFF_T>(fwd);
}

OPJ_BOOL seekCallback(OPJ_OFF_T pos, void* user) {
    auto* s = static_cast<MemoryStream*>(user);
    if (pos < 0 || static_cast<std::size_t>(pos) > s->size) return OPJ_FALSE;
    s->pos = static_cast<std::size_t>(pos);
    return OPJ_TRUE;
}

// OpenJPEG reports through callbacks; keep the last error so the exception can name it.
void errorCallback(const char* msg, void* user) {
    auto* last = static_cast<std::string*>(user);
    *last = msg ? msg : "";
    while (!last->empty() && (last->back() == '\n' || last->back() == '\r')) last->pop_back();
    std::replace(last->begin(), last->end(), '\n', ' ');
}
void quietCallback(const char*, void*) {}

}  // namespace

Jpeg2000Image decodeJpeg2000(const std::uint8_t* data, std::size_t size) {
    static const std::uint8_t jp2Magic[] = {0x00, 0x00, 0x00, 0x0C, 0x6A, 0x50, 0x20, 0x20};
    if (size < 12) throw std::runtime_error("JPEG 2000 frame is too short");
    const bool jp2 = std::memcmp(data, jp2Magic, sizeof jp2Magic) == 0;
    if (!jp2 && !(data[0] == 0xFF && data[1] == 0x4F))
        throw std::runtime_error("JPEG 2000 frame has no codestream (SOC) marker");

    std::unique_ptr<opj_codec_t, decltype(&opj_destroy_codec)> codec(
        opj_create_decompress(jp2 ? OPJ_CODEC_JP2 : OPJ_CODEC_J2K), &opj_destroy_codec);
    std::string lastError;
    opj_set_error_handler(codec.get(), errorCallback, &lastError);
    opj_set_warning_handler(codec.get(), quietCallback, nullptr);
    opj_set_info_handler(codec.get(), quietCallback, nullptr);
    opj_dparameters_t params;
    opj_set_default_decoder_parameters(&params);
    if (!opj_setup_decoder(codec.get(), &params))
        throw std::runtime_error("OpenJPEG decoder setup failed");

    MemoryStream ms{data, size, 0};
    std::unique_ptr<opj_stream_t, decltype(&opj_stream_destroy)> stream(
        opj_stream_create(OPJ_J2K_STREAM_CHUNK_SIZE, OPJ_TRUE), &opj_stream_destroy);
    opj_stream_set_user_data(stream.get(), &ms, nullptr);
    opj_stream_set_user_data_length(stream.get(), size);
    opj_stream_set_read_function(stream.get(), readCallback);
    opj_stream_set_skip_function(stream.get(), skipCallback);
    opj_stream_set_seek_function(stream.get(), seekCallback);

    opj_image_t* raw = nullptr;
    if (!opj_read_header(stream.get(), codec.get(), &raw))
        throw std::runtime_error("JPEG 2000 header unreadable: " + lastError);
    std::unique_ptr<opj_image_t, decltype(&opj_image_destroy)> image(raw, &opj_image_destroy);
    if (!opj_decode(codec.get(), stream.get(), image.get()) ||
        !opj_end_decompress(codec.get(), stream.get()))
        throw std::runtime_error("JPEG 2000 decode failed: " + lastError);
    if (image->numcomps < 1 || !image->comps[0].data)
        throw std::runtime_error("JPEG 2000 frame has no image component");

    const opj_image_comp_t& c = image->comps[0];
    Jpeg2000Image out;
    out.width = c.w;
    out.height = c.h;
    out.components = image->numcomps;
    out.precision = c.prec;
    out.isSigned = c.sgnd != 0;
    out.samples.assign(c.data, c.data + static_cast<std::size_t>(c.w) * c.h);
    return out;
}

}  // namespace lightbox::dicom
