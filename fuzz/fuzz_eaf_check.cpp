// fuzz_eaf_check: the input bytes as an .eaf file, judged by slface::check_eaf. check_eaf reports
// problems as lines and is not meant to throw at all: any exception, crash, sanitizer report,
// timeout or unbounded memory is a finding.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "slface/io/eaf.hpp"

void slface_fuzz::fuzz_eaf_check_one(const unsigned char* data, std::size_t size) {
    const std::string path = slface_fuzz::write_input("input.eaf", data, size);
    try {
        const std::vector<std::string> problems = slface::check_eaf(path);
        for (const auto& p : problems)
            if (p.empty()) slface_fuzz::fuzz_fail("check_eaf reported an empty problem line");
    } catch (const std::exception& e) {
        slface_fuzz::fuzz_fail(std::string("check_eaf threw (it reports problems as lines): ") + e.what());
    }
}

SLFACE_FUZZ_TARGET(fuzz_eaf_check)
