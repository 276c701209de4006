// The per-frame CSV in OpenFace 2.2's layout (--format openface), read as OpenFace's readers
// read it: its recorder (RecorderCSV) writes ", " between the cells of the header and of every
// row, names the columns of FeatureExtraction -pose -2Dfp in this order, counts frames from 1.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <sys/wait.h>

#include <opencv2/core.hpp>

#include "slface/io/csv.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {
using slface_test::Run;
using slface_test::slurp;
using slface_test::cells;
using slface_test::lines_of;

// OpenFace's header for a sequence with -pose -2Dfp and 68 landmarks, as RecorderCSV::Open
// builds it.
std::string openface_header() {
    std::string h = "frame, face_id, timestamp, confidence, success";
    h += ", pose_Tx, pose_Ty, pose_Tz, pose_Rx, pose_Ry, pose_Rz";
    for (int i = 0; i < 68; ++i) h += ", x_" + std::to_string(i);
    for (int i = 0; i < 68; ++i) h += ", y_" + std::to_string(i);
    return h;
}

// OpenFace's Utilities::Euler2RotationMatrix (RotationHelpers.h): R = Rx * Ry * Rz.
cv::Matx33d euler_to_rotation(double a, double b, double c) {
    const double s1 = std::sin(a), s2 = std::sin(b), s3 = std::sin(c), c1 = std::cos(a), c2 = std::cos(b), c3 = std::cos(c);
    return {c2 * c3, -c2 * s3, s2, c1 * s3 + c3 * s1 * s2, c1 * c3 - s1 * s2 * s3, -c2 * s1,
            s1 * s3 - c1 * c3 * s2, c3 * s1 + c1 * s2 * s3, c1 * c2};
}

// OpenFace's Utilities::RotationMatrix2Euler (its quaternion route), giving (pitch, yaw, roll).
cv::Vec3d rotation_to_euler(const cv::Matx33d& r) {
    const double q0 = std::sqrt(1 + r(0, 0) + r(1, 1) + r(2, 2)) / 2.0;
    const double q1 = (r(2, 1) - r(1, 2)) / (4.0 * q0), q2 = (r(0, 2) - r(2, 0)) / (4.0 * q0),
                 q3 = (r(1, 0) - r(0, 1)) / (4.0 * q0);
    return {std::atan2(2.0 * (q0 * q1 - q2 * q3), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3),
            std::asin(2.0 * (q0 * q2 + q1 * q3)),
            std::atan2(2.0 * (q0 * q3 - q1 * q2), q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3)};
}
}  // namespace

TEST_CASE("openface_rotation gives OpenFace's Euler angles of the face's direction, with OpenFace's signs") {
    const double deg = M_PI / 180.0;
    for (double yaw : {-60.0, -20.0, 0.0, 15.0, 45.0})
        for (double pitch : {-30.0, 0.0, 10.0, 35.0})
            for (double roll : {-20.0, 0.0, 12.0}) {
                INFO(yaw << " " << pitch << " " << roll);
                const auto r = slface::openface_rotation({yaw, pitch, roll});
                const cv::Matx33d R = euler_to_rotation(r[0], r[1], r[2]);
                // The model faces the camera at R = I: its forward direction is -z (OpenCV's
                // camera frame, x right, y down). Read back as slface's yaw and pitch.
                const cv::Vec3d f = R * cv::Vec3d(0, 0, -1);
                CHECK(std::atan2(f[0], -f[2]) / deg == Approx(yaw).margin(1e-9));
                CHECK(std::atan2(-f[1], std::hypot(f[0], f[2])) / deg == Approx(pitch).margin(1e-9));
                CHECK(r[2] == Approx(-roll * deg));
                // OpenFace's own decomposition of that rotation gives the same three numbers.
                const cv::Vec3d e = rotation_to_euler(R);
                for (int k = 0; k < 3; ++k) CHECK(e[k] == Approx(r[std::size_t(k)]).margin(1e-9));
            }
    // The signs: nose toward the image's right (yaw > 0): pose_Ry < 0; face up: pose_Rx < 0;
    // counter-clockwise head tilt in the image (roll > 0): pose_Rz < 0.
    CHECK(slface::openface_rotation({20, 0, 0})[1] == Approx(-20 * deg));
    CHECK(slface::openface_rotation({0, 10, 0})[0] == Approx(-10 * deg));
    CHECK(slface::openface_rotation({0, 0, 8})[2] == Approx(-8 * deg));
}

TEST_CASE("a Track written as OpenFace's CSV: the header, 1-based frames, zeros without a face, slface's columns after") {
    slface::Track track;
    track.video.width = 320;
    track.video.height = 240;
    for (int i = 0; i < 3; ++i) {
        slface::TrackFrame f;
        f.index = i;
        f.time_ms = 40.0 * i;
        if (i != 1) {
            f.box = slface::Box{10, 10, 100, 100};
            f.face_source = slface::TrackSource::detected;
            std::array<slface::Point2, slface::shape_point_count> shape{};
            for (int k = 0; k < slface::shape_point_count; ++k) shape[std::size_t(k)] = {float(k) + 0.25f, float(100 + k)};
            f.shape = shape;
            f.pose = f.smoothed = slface::HeadPose{20.0, 10.0, 8.0};
            f.pose_confidence = 0.875;
        } else {
            f.pose_confidence = 0.0;
        }
        track.frames.push_back(f);
    }
    track.duration_ms = 120.0;
    const auto dir = slface_test::scratch_dir("openface_csv_track");
    const fs::path path = dir / "frames.csv";
    slface::write_frames_csv(track, path.string(), slface::CsvFormat::openface, true);
    std::ostringstream streamed;
    slface::write_frames_csv(track, streamed, slface::CsvFormat::openface);
    const std::string text = slurp(path);
    CHECK(streamed.str() == text);
    const auto lines = lines_of(text);
    REQUIRE(lines.size() == 4);
    CHECK(lines[0].rfind(openface_header() + ", yaw, pitch, roll, eyebrow, eye,", 0) == 0);
    const auto header = cells(lines[0]);
    std::map<std::string, std::size_t> column;
    for (std::size_t c = 0; c < header.size(); ++c) column[header[c]] = c;
    for (std::size_t r = 1; r < lines.size(); ++r) CHECK(cells(lines[r]).size() == header.size());
    const auto first = cells(lines[1]), gap = cells(lines[2]);
    CHECK(first[column["frame"]] == "1");
    CHECK(gap[column["frame"]] == "2");
    CHECK(cells(lines[3])[column["timestamp"]] == "0.080");
    CHECK(first[column["face_id"]] == "0");
    CHECK(first[column["confidence"]] == "0.88");  // 2 decimals, as OpenFace
    CHECK(first[column["success"]] == "1");
    CHECK(gap[column["success"]] == "0");
    CHECK(gap[column["confidence"]] == "0.00");
    CHECK(first[column["pose_Ry"]] == "-0.344");  // asin(-cos(pitch) sin(yaw)): the nose toward the image's right
    CHECK(first[column["pose_Rz"]] == "-0.140");
    CHECK(std::stod(first[column["pose_Rx"]]) < 0);
    CHECK(first[column["pose_Tz"]] == "0.0");
    CHECK(first[column["x_0"]] == "0.2");  // 1 decimal, as OpenFace
    CHECK(first[column["x_67"]] == "67.2");
    CHECK(first[column["y_67"]] == "167.0");
    CHECK(gap[column["x_10"]] == "0.0");
    CHECK(gap[column["pose_Rx"]] == "0.000");
    // slface's own cells: the degrees, the source and the confidence, empty where none.
    CHECK(first[column["yaw"]] == "20.00");
    CHECK(first[column["face_source"]] == "detected");
    CHECK(first[column["pose_confidence"]] == "0.875");
    CHECK(gap[column["yaw"]] == "");
    // No column of OpenFace that libslface cannot fill.
    for (const char* absent : {"gaze_0_x", "X_0", "p_scale", "AU01_r", "AU45_c", "eye_lmk_x_0"}) CHECK(column.count(absent) == 0);
}

TEST_CASE("slface annotate --csv --format openface: franck.mp4 has OpenFace's exact header and 4800 rows") {
    const auto dir = slface_test::scratch_dir("openface_csv_cli");
    const std::string video = slface_test::media("franck.mp4");
    const fs::path csv = dir / "franck.csv";
    const Run r = slface_test::run_program(
        "slface", "annotate '" + video + "' -o '" + (dir / "franck.eaf").string() + "' --csv '" + csv.string() + "' --format openface", dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto lines = lines_of(slurp(csv));
    REQUIRE(!lines.empty());
    const std::string expected = openface_header();
    CHECK(lines[0].substr(0, expected.size()) == expected);
    CHECK(lines[0].substr(expected.size(), 2) == ", ");  // slface's columns follow OpenFace's
    CHECK(lines.size() - 1 == 4800);
    const auto header = cells(lines[0]);
    std::size_t successes = 0;
    for (std::size_t i = 1; i < lines.size(); ++i) {
        const auto row = cells(lines[i]);
        REQUIRE(row.size() == header.size());
        REQUIRE(row[0] == std::to_string(i));  // frame, from 1
        // OpenFace's columns are numbers on every row (its readers parse them as such).
        for (std::size_t c = 0; c < 147; ++c) {
            std::size_t used = 0;
            (void)std::stod(row[c], &used);
            REQUIRE(used == row[c].size());
        }
        successes += row[4] == "1";
    }
    CHECK(successes == 4800);  // `annotate` finds the face in every frame of franck.mp4

    // The same bytes on standard output with "--csv -" as in a file, and the summary on stderr.
    const std::string clip = "annotate '" + video + "' -o '" + (dir / "clip.eaf").string() + "' --format openface --max-frames 30";
    const Run piped = slface_test::run_program("slface", clip + " --csv -", dir);
    REQUIRE(piped.status == 0);
    const Run filed = slface_test::run_program("slface", clip + " --force --csv '" + (dir / "clip.csv").string() + "'", dir);
    REQUIRE(filed.status == 0);
    CHECK(piped.out == slurp(dir / "clip.csv"));
    CHECK(lines_of(piped.out).size() == 31);
    CHECK(lines_of(piped.out)[0] == lines[0]);
    CHECK(piped.err.find("wrote --csv to standard output") != std::string::npos);
}

TEST_CASE("annotate's usage errors for --format") {
    const auto dir = slface_test::scratch_dir("openface_csv_usage");
    const std::string video = slface_test::media("franck.mp4");
    for (const std::string args : {"--format openface", "--csv x.csv --format excel"}) {
        INFO(args);
        const Run r = slface_test::run_program("slface", "annotate '" + video + "' -o x.eaf " + args, dir);
        CHECK(r.status == 2);
        CHECK(r.err.find("--format") != std::string::npos);
    }
}

TEST_CASE("'-' is standard output for --csv and --pose-file only; -o - is refused; check-eaf - reads standard input") {
    const auto dir = slface_test::scratch_dir("cli_standard_streams");
    const std::string video = slface_test::media("franck.mp4");
    const std::string eaf = (dir / "clip.eaf").string();
    const Run refused = slface_test::run_program("slface", "annotate '" + video + "' -o -", dir);
    CHECK(refused.status == 2);
    CHECK(refused.err.find("-o - is refused") != std::string::npos);
    CHECK(std::count(refused.err.begin(), refused.err.end(), '\n') == 1);
    CHECK(refused.out.empty());
    for (const std::string args : {"--timeline -", "--overlay -", "--csv - --pose-file -"}) {
        INFO(args);
        const Run r = slface_test::run_program("slface", "annotate '" + video + "' -o '" + eaf + "' " + args, dir);
        CHECK(r.status == 2);
        CHECK_FALSE(fs::exists(eaf));
        CHECK_FALSE(fs::exists(dir / "-"));
    }
    // The slface CSV on stdout equals the file the same run would write.
    const Run piped = slface_test::run_program("slface", "annotate '" + video + "' -o '" + eaf + "' --csv - --max-frames 20", dir);
    REQUIRE(piped.status == 0);
    CHECK(piped.out.rfind("frame,time_ms,face,yaw,", 0) == 0);
    CHECK(std::count(piped.out.begin(), piped.out.end(), '\n') == 21);
    CHECK(piped.err.find("wrote " + eaf) != std::string::npos);  // the summary, on stderr
    CHECK_FALSE(fs::exists(dir / "-"));
    const Run filed = slface_test::run_program(
        "slface", "annotate '" + video + "' -o '" + eaf + "' --csv '" + (dir / "clip.csv").string() + "' --max-frames 20 --force", dir);
    REQUIRE(filed.status == 0);
    CHECK(slurp(dir / "clip.csv") == piped.out);

    // check-eaf - : the same verdict as for the file, named "-".
    auto check_stdin = [&](const fs::path& input) {
        const std::string cmd = "'" + slface_test::bin_dir() + "/slface' check-eaf - <'" + input.string() + "' >'" +
                                (dir / "check.out").string() + "' 2>&1";
        const int raw = std::system(cmd.c_str());
        return std::pair{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(dir / "check.out")};
    };
    const auto [ok_status, ok_text] = check_stdin(eaf);
    CHECK(ok_status == 0);
    CHECK(ok_text == "-: ok\n");
    const fs::path broken = dir / "broken.eaf";
    std::ofstream(broken) << "<ANNOTATION_DOCUMENT><TIER>\n";
    const auto [bad_status, bad_text] = check_stdin(broken);
    CHECK(bad_status == 1);
    CHECK(bad_text.rfind("-: error: ", 0) == 0);
    CHECK(bad_text.find("/proc/") == std::string::npos);
    const Run twice = slface_test::run_program("slface", "check-eaf - -", dir);
    CHECK(twice.status == 2);
}
