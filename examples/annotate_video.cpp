// Analyse a video with the C++ API and write all its tiers (head pose, head movements, facial
// states, blinks) to an ELAN file, as `slface annotate VIDEO -o OUT.eaf --no-timeseries` does.
//   example_annotate_video VIDEO OUT.eaf
#include <cstdio>

#include <slface/slface.hpp>

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s VIDEO OUT.eaf\n", argv[0]);
        return 2;
    }
    try {
        // The default models: dlib's predictor, the PnP mean face, the shipped state models.
        slface::VideoAnalyzer analyzer;
        const slface::Track track = analyzer.analyze(argv[1], [](const slface::Progress& p) {
            std::fprintf(stderr, "\r%lld frames", static_cast<long long>(p.frames_done));
            return true;  // false would cancel
        });
        std::fprintf(stderr, "\n");
        slface::write_eaf(slface::track_document(track), argv[2]);  // <slface/io/track_eaf.hpp>
        std::printf("%zu of %zu frames with a face; wrote %s\n", track.faces_found(), track.frames.size(), argv[2]);
        return 0;
    } catch (const slface::Error& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
