/// @brief libFuzzer target: any bytes given to the control page's request parsing path (the
/// Beast parser with the server's limits, the head checks, the path decoding) give a request,
/// a refusal or "incomplete"; never a crash, and a request never breaks the limits.
#include "lightbox/web/HttpServer.h"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    lightbox::web::HttpLimits limits;
    limits.maxHeadBytes = 4096;  // small, so that the fuzzer reaches the limits
    limits.maxBodyBytes = 8192;
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    const auto r = lightbox::web::parseHttpRequest(bytes, limits);
    using Outcome = lightbox::web::HttpParseResult::Outcome;
    if (r.outcome == Outcome::Request) {
        const auto& q = r.request;
        if (q.body.size() > limits.maxBodyBytes) __builtin_trap();
        if (q.target.empty() || q.target.front() != '/') __builtin_trap();
        if (q.path.find('\0') != std::string::npos) __builtin_trap();
        (void)q.header("Cookie");
    } else if (r.outcome == Outcome::Refused) {
        if (r.status < 400 || r.status > 599 || r.message.empty()) __builtin_trap();
    }
    return 0;
}
