/// @brief libFuzzer target: any text given to the scene reader (display::parseSceneText, what
/// POST /api/scene and --scene use) gives a Scene or a ConfigError; never a crash or any other
/// exception.
#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/Scene.h"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        (void)lightbox::display::parseSceneText(text, "fuzz");
    } catch (const lightbox::display::ConfigError&) {
    }
    return 0;
}
