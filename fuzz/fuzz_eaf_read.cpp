// fuzz_eaf_read: the input bytes as an .eaf file, read with slface::read_eaf. Refusing the file
// with an slface::Error is fine; anything else (a crash, another exception, a sanitizer report,
// a timeout, unbounded memory) is a finding.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "slface/io/eaf.hpp"

void slface_fuzz::fuzz_eaf_read_one(const unsigned char* data, std::size_t size) {
    const std::string path = slface_fuzz::write_input("input.eaf", data, size);
    slface_fuzz::expect_only_slface_errors("read_eaf", [&] {
        const slface::EafContents eaf = slface::read_eaf(path);
        // Touch what the reader resolved, as a caller would.
        for (const auto& tier : eaf.tiers) (void)tier.segments();
    });
}

SLFACE_FUZZ_TARGET(fuzz_eaf_read)
