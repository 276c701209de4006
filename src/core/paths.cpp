#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "slface/core/types.hpp"

// SLFACE_MODELS_RELATIVE_DIR: the models folder relative to the folder of libslface's shared
// library, from the install layout (CMAKE_INSTALL_LIBDIR -> CMAKE_INSTALL_DATADIR/slface/models,
// e.g. "../share/slface/models"). The build tree copies models/ to the same place relative to its
// own library, so one rule serves the build tree, an installed copy and a moved installed copy.
#ifndef SLFACE_MODELS_RELATIVE_DIR
#error "SLFACE_MODELS_RELATIVE_DIR must be defined by the build (see CMakeLists.txt)"
#endif

namespace slface {
inline namespace v1 {

namespace {
// Any object of this library: dladdr() names the shared object that holds it.
const char library_anchor = 0;

// The folders the models may be in: beside the library as the dynamic loader named it, and
// beside its real file when that name goes through symbolic links (a libslface.so linked into
// another lib/ folder still finds the models of the tree it belongs to).
std::vector<std::filesystem::path> candidate_dirs(std::string& library) {
    std::vector<std::filesystem::path> dirs;
    Dl_info info{};
    if (dladdr(&library_anchor, &info) == 0 || !info.dli_fname || !*info.dli_fname) return dirs;
    library = info.dli_fname;
    std::error_code ec;
    const std::filesystem::path named = std::filesystem::absolute(library, ec);
    if (ec) return dirs;
    dirs.push_back((named.parent_path() / SLFACE_MODELS_RELATIVE_DIR).lexically_normal());
    const std::filesystem::path real = std::filesystem::canonical(named, ec);
    if (!ec) {
        const auto dir = (real.parent_path() / SLFACE_MODELS_RELATIVE_DIR).lexically_normal();
        if (dir != dirs.front()) dirs.push_back(dir);
    }
    return dirs;
}
}  // namespace

std::string default_models_dir() {
    if (const char* env = std::getenv("SLFACE_MODELS_DIR"); env && *env) return env;
    std::string library;
    const std::vector<std::filesystem::path> dirs = candidate_dirs(library);
    std::string looked;
    for (const auto& dir : dirs) {
        std::error_code ec;
        if (std::filesystem::is_directory(dir, ec)) return dir.string();
        looked += (looked.empty() ? "" : " and ") + dir.string();
    }
    if (dirs.empty())
        throw Error(ErrorCode::model,
                    "libslface's models not found: the library could not find its own file (dladdr); "
                    "set SLFACE_MODELS_DIR to the models folder");
    throw Error(ErrorCode::model, "libslface's models not found: looked in " + looked + " (" +
                                      SLFACE_MODELS_RELATIVE_DIR + " from " + library +
                                      "); install them there or set SLFACE_MODELS_DIR");
}

}  // namespace v1
}  // namespace slface
