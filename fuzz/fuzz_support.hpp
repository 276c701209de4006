// What the C++ fuzz targets share: one scratch folder per process (in /dev/shm when it exists,
// removed at exit) where the input bytes become a file, and the rule for what counts as a
// finding. libFuzzer reports a crash, a sanitizer report, a timeout or running out of memory by
// itself; an exception other than slface::Error is turned into a crash here (abort) after
// printing it, as is a broken oracle (fuzz_fail).
//
// Each target's work is a function slface_fuzz::<target>_one(data, size), called by its
// LLVMFuzzerTestOneInput. Compiled with SLFACE_FUZZ_NO_MAIN (tests/fuzz_regressions.test.cpp,
// the normal build), there is no LLVMFuzzerTestOneInput and fuzz_fail throws a Finding instead
// of aborting, so that a test can name the input.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <typeinfo>

#include "slface/core/types.hpp"

namespace slface_fuzz {

inline const std::filesystem::path& scratch_dir() {
    static const std::filesystem::path dir = [] {
        std::error_code ec;
        const std::filesystem::path base =
            std::filesystem::is_directory("/dev/shm", ec) ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
        std::filesystem::path d = base / ("slface-fuzz-" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        std::atexit([] {
            std::error_code ignored;
            std::filesystem::remove_all(scratch_dir(), ignored);
        });
        return d;
    }();
    return dir;
}

/// scratch_dir()/name (the same path on every call of this process).
inline std::string scratch_path(const std::string& name) { return (scratch_dir() / name).string(); }

/// Writes `size` bytes to scratch_path(name) (replacing it) and returns the path.
inline std::string write_input(const std::string& name, const unsigned char* data, std::size_t size) {
    const std::string path = scratch_path(name);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) {
        std::fprintf(stderr, "fuzz harness: cannot write %s\n", path.c_str());
        std::abort();
    }
    return path;
}

/// What fuzz_fail throws in the test build (not a std::exception: nothing catches it by mistake).
struct Finding {
    std::string what;
};

/// A finding that is not a crash by itself: print why, then abort so libFuzzer saves the input.
[[noreturn]] inline void fuzz_fail(const std::string& what) {
#ifdef SLFACE_FUZZ_NO_MAIN
    throw Finding{what};
#else
    std::fprintf(stderr, "\n==== slface fuzz finding: %s\n", what.c_str());
    std::fflush(stderr);
    std::abort();
#endif
}

/// True when $SLFACE_FUZZ_IGNORE (a comma-separated list) names the oracle `id`: a known finding,
/// reported and waiting for its fix, that would otherwise stop every campaign at once. Only the
/// oracles that name an id can be ignored; crashes and sanitizer reports never are.
inline bool ignored(const std::string& id) {
    static const std::string list = [] {
        const char* v = std::getenv("SLFACE_FUZZ_IGNORE");
        return "," + std::string(v ? v : "") + ",";
    }();
    return list.find("," + id + ",") != std::string::npos;
}

/// Runs `body`; an slface::Error is the expected way to refuse an input, anything else thrown is
/// a finding.
template <class Body>
void expect_only_slface_errors(const char* where, Body&& body) {
    try {
        body();
    } catch (const Finding&) {
        throw;
    } catch (const slface::Error&) {
    } catch (const std::exception& e) {
        fuzz_fail(std::string(where) + " threw a " + typeid(e).name() + " that is not slface::Error: " + e.what());
    } catch (...) {
        fuzz_fail(std::string(where) + " threw something that is not a std::exception");
    }
}

void fuzz_eaf_read_one(const unsigned char* data, std::size_t size);
void fuzz_eaf_merge_one(const unsigned char* data, std::size_t size);
void fuzz_eaf_check_one(const unsigned char* data, std::size_t size);
void fuzz_video_read_one(const unsigned char* data, std::size_t size);

}  // namespace slface_fuzz

#ifndef SLFACE_FUZZ_NO_MAIN
/// The libFuzzer entry point of a target: runs slface_fuzz::<name>_one.
#define SLFACE_FUZZ_TARGET(name)                                                                 \
    extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size) {        \
        slface_fuzz::name##_one(data, size);                                                     \
        return 0;                                                                                \
    }
#else
#define SLFACE_FUZZ_TARGET(name)
#endif
