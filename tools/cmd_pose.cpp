#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "../src/core/csv_text.hpp"
#include "args.hpp"
#include "slface/pipeline/analyzer.hpp"

namespace slface::cli {

namespace {
const char* pose_help =
    "usage: slface pose IMAGE... [--csv] [--pose pnp|svr] [--models DIR] [--shape-predictor FILE]\n"
    "\n"
    "Finds every face in each image and prints its box and head pose, one line per face.\n"
    "Angles are degrees: yaw > 0 nose toward the image's right, pitch > 0 face tilted up,\n"
    "roll > 0 counter-clockwise in the image (the eye on the image's right is higher).\n"
    "\n"
    "  --csv                  CSV with the header image,face,x,y,w,h,yaw,pitch,roll\n"
    "  --pose pnp|svr         yaw/pitch method: pnp (default: a 3D mean face fitted to the points)\n"
    "                         or svr (the paper's regression)\n"
    "  --models DIR           folder of the shipped models (default: the installed ones)\n"
    "  --shape-predictor FILE dlib's 68-point model (default: /usr/share/dlib/...)\n"
    "\n"
    "In CSV an image with no face has no row; an unreadable image, or one of more than 64\n"
    "megapixels (refused from its header, before decoding), is reported on stderr and the exit\n"
    "code is 1 (the other images are still processed).\n";
}  // namespace

int cmd_pose(const std::vector<std::string>& argv) {
    const Args args(argv, {"--pose", "--models", "--shape-predictor"}, {"--csv", "--help"}, {{"-h", "--help"}});
    if (args.flag("--help")) {
        std::cout << pose_help;
        return 0;
    }
    if (args.positionals().empty()) throw UsageError("no image given (see --help)");

    AnalyzerOptions options;
    options.pose_method = args.value_or("--pose", options.pose_method);
    options.models_dir = args.value_or("--models", "");
    options.shape_predictor_path = args.value_or("--shape-predictor", "");
    // Loaded at the first image that decodes: refusing the others costs no model loading.
    std::optional<VideoAnalyzer> analyzer;

    const bool csv = args.flag("--csv");
    if (csv) std::cout << "image,face,x,y,w,h,yaw,pitch,roll\n";
    int failures = 0;
    for (const auto& path : args.positionals()) {
        cv::Mat image;
        try {
            image = read_image(path);  // refuses images over the pixel limit before decoding
        } catch (const Error& e) {
            std::cerr << "slface pose: " << e.what() << "\n";
            ++failures;
            continue;
        }
        if (!analyzer) analyzer.emplace(options);
        const auto faces = analyzer->analyze_image(image);
        for (std::size_t i = 0; i < faces.size(); ++i) {
            const auto& f = faces[i];
            char line[512];
            if (csv)
                std::snprintf(line, sizeof line, ",%zu,%.1f,%.1f,%.1f,%.1f,%.2f,%.2f,%.2f\n", i, f.box.x, f.box.y,
                              f.box.width, f.box.height, f.pose.yaw, f.pose.pitch, f.pose.roll);
            else
                std::snprintf(line, sizeof line, " face %zu: box %.0f,%.0f %.0fx%.0f  yaw %+.1f  pitch %+.1f  roll %+.1f\n",
                              i, f.box.x, f.box.y, f.box.width, f.box.height, f.pose.yaw, f.pose.pitch, f.pose.roll);
            std::cout << (csv ? detail::csv_field(path) : path) << line;
        }
        if (!csv && faces.empty()) std::cout << path << " no face found\n";
    }
    return failures ? 1 : 0;
}

}  // namespace slface::cli
