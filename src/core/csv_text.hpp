// The one CSV field quoter of the library and the CLI (RFC 4180), so that every CSV file we
// write quotes text the same way. Internal to the library; not installed. Exported (SLFACE_API)
// only because the io library and the programs use it.
#pragma once

#include <string>

#include "slface/core/export.hpp"

namespace slface {
namespace detail {

/// `text` as one CSV field (RFC 4180): unchanged when it has no comma, double quote, CR or LF;
/// otherwise in double quotes, with each double quote doubled ("a,b" -> "\"a,b\"",
/// "say \"hi\"" -> "\"say \"\"hi\"\"\""). Any bytes (UTF-8 passes through). Thread-safe.
SLFACE_API std::string csv_field(const std::string& text);

}  // namespace detail
}  // namespace slface
