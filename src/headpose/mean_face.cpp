#include "headpose/mean_face.hpp"

#include <fstream>
#include <sstream>

#include "slface/core/types.hpp"

namespace slface::detail {

MeanFace load_mean_face(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw Error(ErrorCode::model, path + ": cannot open the 3D mean face");
    std::string line;
    if (!std::getline(in, line) || line.rfind("# slface mean face 3D v1", 0) != 0)
        throw Error(ErrorCode::model, path + ": not a 'slface mean face 3D v1' file");
    MeanFace face;
    std::array<bool, 68> seen{};
    int line_no = 1;
    while (std::getline(in, line)) {
        ++line_no;
        if (line.empty() || line[0] == '#') continue;
        std::istringstream fields(line);
        int index = -1;
        double x, y, z;
        if (!(fields >> index >> x >> y >> z) || index < 0 || index >= 68)
            throw Error(ErrorCode::model, path + ":" + std::to_string(line_no) + ": expected 'index x y z'");
        face.points[index] = {x, y, z};
        seen[index] = true;
    }
    for (int i = 0; i < 68; ++i)
        if (!seen[i]) throw Error(ErrorCode::model, path + ": point " + std::to_string(i) + " is missing");
    return face;
}

}  // namespace slface::detail
