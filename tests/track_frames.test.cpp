// TrackFrames: a Track's frames in memory or, past a limit, in an unlinked temporary file
// whose pages the container gives back as it goes (issue 12's flat memory).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>

#include "slface/pipeline/track.hpp"
#include "test_support.hpp"

using namespace slface;

namespace {

TrackFrame numbered(std::int64_t i) {
    TrackFrame f;
    f.index = i;
    f.time_ms = 40.0 * double(i);
    if (i % 3) f.box = Box{float(i % 100), 2.0f, 50.0f, 60.0f};
    f.pose_confidence = double(i % 7) / 7.0;
    f.states[1].state = int(i % 2);
    return f;
}

void require_numbered(const TrackFrames& frames, std::size_t n) {
    REQUIRE(frames.size() == n);
    std::size_t i = 0;
    for (const TrackFrame& f : frames) {  // iteration and indexing see the same records
        if (f.index != std::int64_t(i) || f.time_ms != 40.0 * double(i) || f.box.has_value() != (i % 3 != 0) ||
            f.states[1].state != int(i % 2) || frames[i].pose_confidence != double(i % 7) / 7.0)
            FAIL("frame " << i << " differs");
        ++i;
    }
    REQUIRE(i == n);
}

// Resident memory of this process, from /proc/self/statm (pages).
double resident_mib() {
    std::ifstream statm("/proc/self/statm");
    long pages = 0, resident = 0;
    statm >> pages >> resident;
    return double(resident) * double(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// Files in `dir` (the spill file is unlinked at once: none).
std::size_t files_in(const std::filesystem::path& dir) {
    return std::size_t(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()));
}

}  // namespace

TEST_CASE("TrackFrames without a limit is an in-memory vector", "[track_frames]") {
    TrackFrames frames;
    for (int i = 0; i < 1000; ++i) frames.push_back(numbered(i));
    CHECK_FALSE(frames.spilled());
    require_numbered(frames, 1000);
    frames[5].index = 77;
    CHECK(frames.at(5).index == 77);
    CHECK_THROWS_WITH(frames.at(1000), Catch::Contains("past the track's 1000 frames"));
    const TrackFrames from_vector(std::vector<TrackFrame>{numbered(0), numbered(1)});
    require_numbered(from_vector, 2);
}

TEST_CASE("past its limit TrackFrames moves the frames to an unlinked file: same records, deep copies", "[track_frames]") {
    const auto dir = slface_test::scratch_dir("track_frames");
    TrackFrames frames;
    frames.spill_after(100, dir.string());
    CHECK(frames.spill_dir() == dir.string());
    for (int i = 0; i < 100; ++i) frames.push_back(numbered(i));
    CHECK_FALSE(frames.spilled());
    frames.push_back(numbered(100));
    CHECK(frames.spilled());
    CHECK(files_in(dir) == 0);  // unlinked as soon as made
    for (int i = 101; i < 70000; ++i) frames.push_back(numbered(i));  // grows the file (65536 + ...)
    require_numbered(frames, 70000);
    CHECK(frames.capacity() >= 70000);

    frames[123].index = 9;  // writes go to the file, and are read back after the pages are given back
    std::int64_t later = 0;
    for (std::size_t i = 124; i < frames.size(); ++i) later += frames[i].index;  // many releases
    CHECK(later > 0);
    CHECK(frames[123].index == 9);
    frames[123].index = 123;

    TrackFrames copy = frames;  // a file of its own
    CHECK(copy.spilled());
    copy[0].index = 42;
    CHECK(frames[0].index == 0);
    TrackFrames moved = std::move(copy);
    CHECK(moved[0].index == 42);
    CHECK(moved.size() == 70000);
    CHECK(copy.empty());  // NOLINT: a moved-from container is empty
    const std::vector<TrackFrame> back = frames.to_vector();
    CHECK(back.size() == 70000);
    CHECK(back[69999].index == 69999);
    frames.clear();
    CHECK(frames.empty());
    CHECK_FALSE(frames.spilled());
}

TEST_CASE("a spilled TrackFrames gives its pages back: resident memory does not grow with the frames", "[track_frames]") {
    const auto dir = slface_test::scratch_dir("track_frames_rss");
    // 100000 frames are 121 MiB of records; the container holds at most 8192 of them (9.9 MiB)
    // resident between two releases.
    const std::size_t n = 100000;
    TrackFrames frames;
    frames.spill_after(1000, dir.string());
    frames.reserve(n);
    CHECK(frames.spilled());
    const double before = resident_mib();
    double peak = before;
    for (std::size_t i = 0; i < n; ++i) {
        frames.push_back(numbered(std::int64_t(i)));
        if (i % 4096 == 0) peak = std::max(peak, resident_mib());
    }
    std::int64_t sum = 0;
    for (int pass = 0; pass < 2; ++pass)
        for (std::size_t i = 0; i < n; ++i) {
            sum += frames[i].index;
            if (i % 4096 == 0) peak = std::max(peak, resident_mib());
        }
    CHECK(sum == 2 * std::int64_t(n) * std::int64_t(n - 1) / 2);
    INFO("resident " << before << " MiB before, peak " << peak << " MiB; the records are "
                     << double(n * sizeof(TrackFrame)) / (1024 * 1024) << " MiB");
    CHECK(peak - before < 25.0);
    // The same frames in memory do take their room (the measurement can see it).
    TrackFrames in_memory;
    in_memory.reserve(n);
    for (std::size_t i = 0; i < n; ++i) in_memory.push_back(numbered(std::int64_t(i)));
    CHECK(resident_mib() - before > 100.0);
}

TEST_CASE("TrackFrames refuses, in one line naming it, a spill folder that cannot take the file", "[track_frames]") {
    TrackFrames frames;
    frames.spill_after(10, "/nonexistent/slface-spill");
    for (int i = 0; i < 10; ++i) frames.push_back(numbered(i));
    try {
        frames.push_back(numbered(10));
        FAIL("no error");
    } catch (const Error& e) {
        CHECK(e.code() == ErrorCode::io);
        const std::string what = e.what();
        CHECK(what.find("/nonexistent/slface-spill") != std::string::npos);
        CHECK(what.find("--spill-dir") != std::string::npos);
        CHECK(what.find('\n') == std::string::npos);
    }
    require_numbered(frames, 10);  // nothing lost
    CHECK_THROWS_AS(frames.reserve(1000), Error);
    require_numbered(frames, 10);
}
