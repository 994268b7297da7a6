#include "lightbox/display/PresetDirectory.h"

#include "lightbox/display/DisplayModel.h"

#include <cstdlib>
#include <string>

namespace lightbox::display {

namespace fs = std::filesystem;

fs::path executableDir() {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    return ec ? fs::path() : exe.parent_path();
}

fs::path findPresetDirectory(const std::optional<fs::path>& flag, const fs::path& sourceTreeDir) {
    std::error_code ec;
    if (flag) {
        if (!fs::is_directory(*flag, ec))
            throw ConfigError("--presets " + flag->string() + ": no such folder");
        return *flag;
    }
    if (const char* env = std::getenv("LIGHTBOX_CONFIG_DIR"); env && *env) {
        const fs::path p = fs::path(env) / "presets";
        if (!fs::is_directory(p, ec))
            throw ConfigError("LIGHTBOX_CONFIG_DIR=" + std::string(env) + ": no presets folder " +
                              p.string());
        return p;
    }
    if (!sourceTreeDir.empty() && fs::is_directory(sourceTreeDir, ec)) return sourceTreeDir;
    const fs::path installed = executableDir() / ".." / "share" / "lightbox" / "presets";
    if (fs::is_directory(installed, ec)) return installed.lexically_normal();
    return {};
}

}  // namespace lightbox::display
