#pragma once

#include <string>

#include "slface/core/export.hpp"
#include "slface/version.h"

namespace slface {
inline namespace v1 {

/// The version of the library that is running (may differ from SLFACE_VERSION_STRING, the
/// one compiled against).
SLFACE_API std::string version();

}  // namespace v1
}  // namespace slface
