// The files ELAN's recognizers hand back (the AVATecH interface ELAN's Recognizer mode reads, see
// docs/ELAN_RECOGNIZER.md): tiers as XML (<TIER columns="NAME"> with <span start end><v>value</v>
// </span>, or several in <TIERS>) and time series as a ";"-separated CSV. They carry the same
// segments and samples as the .eaf and its linked time series; only the container differs.
#pragma once

#include <string>
#include <vector>

#include "slface/core/export.hpp"
#include "slface/io/eaf.hpp"

namespace slface {
inline namespace v1 {

/// `tiers` as an AVATecH tier document: one tier as <TIER columns="ID"> (the single-tier form,
/// avatech-tier.xsd), several (or none) as <TIERS> holding one <TIER> each, in order. Span times
/// are integer milliseconds, rounded as write_eaf rounds them (ELAN's reader takes a time
/// without "." as milliseconds and one with "." as seconds parsed into a float, which loses
/// milliseconds past a few minutes); a segment that rounds to nothing is left out, as write_eaf
/// leaves it out. Tier ids must be non-empty and free of white space (ELAN splits the columns
/// attribute on it). Throws Error(invalid_argument) otherwise or for a non-finite time.
SLFACE_API std::string avatech_tiers_xml(const std::vector<EafTier>& tiers);

/// `series` as an AVATecH CSV time series: a header "#timestamp;NAME;..." then one line per
/// sample: the time in integer milliseconds, then each column's value ("NaN" where it has
/// none). Column names must be free of ";" and line breaks; times as write_time_series_csv
/// requires. Throws Error(invalid_argument) otherwise.
SLFACE_API std::string avatech_time_series_csv(const TimeSeries& series);

/// Writes avatech_tiers_xml(tiers) / avatech_time_series_csv(series) to `path`, atomically (a
/// temporary file beside it, then one rename); an existing file is refused unless `overwrite`
/// (Error(exists)), Error(io) when it cannot be written.
SLFACE_API void write_avatech_tiers(const std::vector<EafTier>& tiers, const std::string& path, bool overwrite = false);
SLFACE_API void write_avatech_time_series(const TimeSeries& series, const std::string& path, bool overwrite = false);

}  // namespace v1
}  // namespace slface
