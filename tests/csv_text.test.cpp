// The one CSV quoter (src/core/csv_text.hpp, RFC 4180) and the CSV files that use it: the
// time-series CSV and `slface pose --csv` / `slface landmarks --csv` on a real photo whose
// path has a comma, a quote and a CR in it.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include "../src/core/csv_text.hpp"
#include "slface/io/eaf.hpp"
#include "test_support.hpp"

using slface::detail::csv_field;
namespace fs = std::filesystem;

TEST_CASE("csv_field quotes exactly what RFC 4180 requires", "[csv]") {
    CHECK(csv_field("") == "");
    CHECK(csv_field("plain text; with\ttab") == "plain text; with\ttab");
    CHECK(csv_field("caf\xC3\xA9") == "caf\xC3\xA9");
    CHECK(csv_field("a,b") == "\"a,b\"");
    CHECK(csv_field("say \"hi\"") == "\"say \"\"hi\"\"\"");
    CHECK(csv_field("\"") == "\"\"\"\"");
    CHECK(csv_field("line\nbreak") == "\"line\nbreak\"");
    CHECK(csv_field("carriage\rreturn") == "\"carriage\rreturn\"");
}

TEST_CASE("the time-series CSV quotes a column name with a quote", "[csv]") {
    const auto dir = slface_test::scratch_dir("csv_text_series");
    slface::TimeSeries series;
    series.times_ms = {0.0, 40.0};
    series.columns.push_back({"yaw \"smoothed\"", {1.0, std::nullopt}, "degrees", "", -60.0, 60.0, {}});
    const auto path = (dir / "series.csv").string();
    slface::write_time_series_csv(series, path);
    CHECK(slface_test::slurp(path) == "# time_s,\"yaw \"\"smoothed\"\"\"\n0.000,1.000\n0.040,NaN\n");
}

TEST_CASE("pose and landmarks quote an image path as CSV wants", "[csv][cli]") {
    const auto dir = slface_test::scratch_dir("csv_text_cli");
    const fs::path photo = dir / "a, \"b\"\r.jpg";
    fs::copy_file(slface_test::media("audrey.jpg"), photo);
    const std::string quoted = "\"" + (dir / "a, \"\"b\"\"\r.jpg").string() + "\"";
    const std::string arg = "'" + photo.string() + "'";

    const auto pose = slface_test::run_program("slface", "pose --csv " + arg, dir);
    REQUIRE(pose.status == 0);
    CHECK(pose.out.rfind("image,face,x,y,w,h,yaw,pitch,roll\n" + quoted + ",0,", 0) == 0);

    const auto landmarks = slface_test::run_program("slface", "landmarks --csv " + arg, dir);
    REQUIRE(landmarks.status == 0);
    CHECK(landmarks.out.rfind("image,face,point,x,y\n" + quoted + ",0,0,", 0) == 0);
}
