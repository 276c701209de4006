// fuzz_eaf_merge: the input bytes as an existing .eaf file, merged with a small fixed document
// (two tiers with a vocabulary, as the annotate command adds them) into a second file.
// Findings: a crash, a sanitizer report, a timeout, unbounded memory, an exception other than
// slface::Error, and two oracles on a merge that succeeded:
//  - the input must be one read_eaf accepts (merge_eaf "throws as read_eaf for an unreadable
//    existing file"): oracle "merge-accepts-unreadable";
//  - its output must be readable by read_eaf;
//  - when check_eaf accepts the input, it must accept the output (a merge must not make a good
//    file bad). The input's own problems are not the merge's fault, so they are not findings.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "slface/io/eaf.hpp"

namespace {

slface::EafDocument added_document() {
    slface::EafDocument doc;
    doc.media_path = slface_fuzz::scratch_path("signer.mp4");
    doc.author = "fuzz";
    slface::ControlledVocabulary yaw{"HeadYawValues", "head yaw", {{"left", "turned left"}, {"frontal", ""}, {"right", ""}}};
    doc.vocabularies.push_back(yaw);
    slface::EafTier head{"HeadYaw", "HeadYawValues", {{0.0, 400.0, "left"}, {400.0, 1000.0, "frontal"}, {1200.0, 2000.0, "right"}}};
    slface::EafTier blink{"Blink", "", {{120.0, 280.0, "blink"}, {1500.0, 1640.0, "blink"}}};
    doc.tiers = {head, blink};
    doc.properties["slface:fuzz"] = "1";
    return doc;
}

std::string joined(const std::vector<std::string>& lines) {
    std::string s;
    for (const auto& l : lines) s += "\n    " + l;
    return s;
}

}  // namespace

void slface_fuzz::fuzz_eaf_merge_one(const unsigned char* data, std::size_t size) {
    static const slface::EafDocument added = added_document();
    const std::string in = slface_fuzz::write_input("existing.eaf", data, size);
    const std::string out = slface_fuzz::scratch_path("merged.eaf");

    bool merged = false;
    slface_fuzz::expect_only_slface_errors("merge_eaf", [&] {
        slface::MergeOptions options;
        options.on_clash = slface::TierClash::replace_ours;
        options.overwrite = true;
        slface::merge_eaf(in, added, out, options);
        merged = true;
    });
    if (!merged) return;

    try {
        (void)slface::read_eaf(in);
    } catch (const std::exception& e) {
        if (slface_fuzz::ignored("merge-accepts-unreadable")) return;  // nothing else to judge then
        slface_fuzz::fuzz_fail(std::string("merge_eaf accepted an existing file that read_eaf refuses: ") + e.what());
    }
    try {
        (void)slface::read_eaf(out);
    } catch (const std::exception& e) {
        slface_fuzz::fuzz_fail(std::string("merge_eaf succeeded on a file read_eaf accepts, but read_eaf refuses its output: ") +
                               e.what());
    }
    const std::vector<std::string> input_problems = slface::check_eaf(in);
    if (input_problems.empty()) {
        const std::vector<std::string> output_problems = slface::check_eaf(out);
        if (!output_problems.empty())
            slface_fuzz::fuzz_fail("check_eaf accepts the input but not merge_eaf's output:" + joined(output_problems));
    }
}

SLFACE_FUZZ_TARGET(fuzz_eaf_merge)
