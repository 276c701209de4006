#include "slface/io/avatech.hpp"

#include <charconv>
#include <cmath>

#include "core/atomic_file.hpp"
#include "slface/core/types.hpp"

namespace slface {
inline namespace v1 {
namespace {

[[noreturn]] void invalid(const std::string& what) { throw Error(ErrorCode::invalid_argument, "AVATecH export: " + what); }

bool has_space(const std::string& s) {
    for (const unsigned char c : s)
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v') return true;
    return false;
}

// XML 1.0 cannot carry these at all, escaped or not.
void check_text(const std::string& s, const std::string& where) {
    for (const unsigned char c : s)
        if ((c < 0x20 && c != '\t' && c != '\n' && c != '\r') || c == 0x7f)
            invalid(where + " has a control character, which XML cannot carry");
}

std::string escaped(const std::string& s) {
    std::string out;
    for (const char c : s) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

// One <TIER>: each span on one line, <span start="ms" end="ms"><v>value</v></span>, as ELAN's
// own tier files have them (and as the line-by-line readers of some recognizers expect).
std::string tier_xml(const EafTier& t, const std::string& root_attributes, const std::string& indent) {
    if (t.id.empty() || has_space(t.id))
        invalid("tier id \"" + t.id + "\" is empty or has white space (ELAN splits the columns on it)");
    check_text(t.id, "tier id \"" + t.id + "\"");
    std::string out = indent + "<TIER" + root_attributes + " columns=\"" + escaped(t.id) + "\">\n";
    long long last_end = -1;
    for (const Segment& seg : t.segments) {
        if (!std::isfinite(seg.start_ms) || !std::isfinite(seg.end_ms)) invalid("tier " + t.id + ": a non-finite time");
        const long long start = std::llround(seg.start_ms), end = std::llround(seg.end_ms);
        if (start < 0) invalid("tier " + t.id + ": a segment starts before 0 ms");
        if (end <= start) continue;
        if (start < last_end) invalid("tier " + t.id + ": segments overlap or are out of order at " + std::to_string(start) + " ms");
        last_end = end;
        check_text(seg.value, "a value of tier " + t.id);
        out += indent + "    <span start=\"" + std::to_string(start) + "\" end=\"" + std::to_string(end) + "\"><v>" +
               escaped(seg.value) + "</v></span>\n";
    }
    return out + indent + "</TIER>\n";
}

std::string schema(const char* xsd) {
    return std::string(" xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" xsi:noNamespaceSchemaLocation=\"") + xsd + "\"";
}

// std::to_chars: "." whatever the host program's locale. ELAN reads a value into a float
// (Float.parseFloat): the shortest text that reads back as the same float loses nothing it keeps.
std::string number_text(double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, float(v));
    return std::string(buf, r.ptr);
}

}  // namespace

std::string avatech_tiers_xml(const std::vector<EafTier>& tiers) {
    std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    if (tiers.size() == 1) return out + tier_xml(tiers.front(), schema("file:avatech-tier.xsd"), "");
    out += "<TIERS" + schema("file:avatech-tiers.xsd") + ">\n";
    for (const EafTier& t : tiers) out += tier_xml(t, "", "    ");
    return out + "</TIERS>\n";
}

std::string avatech_time_series_csv(const TimeSeries& series) {
    std::string out = "#timestamp";
    for (const TimeSeriesColumn& c : series.columns) {
        if (c.name.empty() || c.name.find_first_of(";\r\n") != std::string::npos)
            invalid("time-series column \"" + c.name + "\" is empty or has \";\" or a line break");
        if (series.sample ? !c.values.empty() : c.values.size() != series.times_ms.size())
            invalid("time-series column " + c.name + " has " + std::to_string(c.values.size()) + " values for " +
                    std::to_string(series.sample ? 0 : series.times_ms.size()) + " times");
        out += ";" + c.name;
    }
    out += "\n";
    double previous = -1.0;
    std::vector<std::optional<double>> row(series.columns.size());
    for (std::size_t i = 0; i < series.size(); ++i) {
        double t = 0.0;
        series.at(i, t, row.data());
        if (!std::isfinite(t) || t < 0.0 || t < previous) invalid("time-series times must be finite, >= 0 and ascending");
        previous = t;
        out += std::to_string(std::llround(t));
        for (std::size_t c = 0; c < row.size(); ++c) {
            const auto& v = row[c];
            if (v && !std::isfinite(*v)) invalid("time-series column " + series.columns[c].name + " has a non-finite value");
            out += ";" + (v ? number_text(*v) : std::string("NaN"));
        }
        out += "\n";
    }
    return out;
}

void write_avatech_tiers(const std::vector<EafTier>& tiers, const std::string& path, bool overwrite) {
    detail::write_file_atomically(path, avatech_tiers_xml(tiers), overwrite);
}

void write_avatech_time_series(const TimeSeries& series, const std::string& path, bool overwrite) {
    detail::write_file_atomically(path, avatech_time_series_csv(series), overwrite);
}

}  // namespace v1
}  // namespace slface
