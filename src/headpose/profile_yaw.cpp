#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "core/atomic_file.hpp"
#include "core/image.hpp"
#include "slface/headpose/profile_yaw.hpp"

namespace slface {
inline namespace v1 {

namespace {
constexpr const char* magic = "# slface profile yaw v1";

const cv::HOGDescriptor& hog() {
    static const cv::HOGDescriptor d(cv::Size(ProfileYaw::patch_side, ProfileYaw::patch_side), cv::Size(16, 16),
                                     cv::Size(8, 8), cv::Size(8, 8), 9);
    return d;
}

std::size_t feature_count() { return hog().getDescriptorSize(); }
}  // namespace

std::vector<float> ProfileYaw::features(const cv::Mat& image, const Box& box, int side) {
    const cv::Mat gray = detail::to_gray(image);
    if (gray.empty() || box.width < 1 || box.height < 1)
        throw Error(ErrorCode::invalid_argument, "profile yaw: an empty image or box");
    // The grown box, its parts outside the image repeating the border, scaled to the patch.
    const double w = box.width * crop_scale, h = box.height * crop_scale;
    const cv::Rect grown(int(std::lround(box.x + box.width / 2.0 - w / 2)), int(std::lround(box.y + box.height / 2.0 - h / 2)),
                         std::max(1, int(std::lround(w))), std::max(1, int(std::lround(h))));
    const cv::Rect inside = grown & cv::Rect(0, 0, gray.cols, gray.rows);
    if (inside.empty()) throw Error(ErrorCode::invalid_argument, "profile yaw: the box is outside the image");
    cv::Mat grown_patch, patch;
    cv::copyMakeBorder(gray(inside), grown_patch, inside.y - grown.y, grown.br().y - inside.br().y, inside.x - grown.x,
                       grown.br().x - inside.br().x, cv::BORDER_REPLICATE);
    cv::resize(grown_patch, patch, cv::Size(patch_side, patch_side), 0, 0, cv::INTER_AREA);
    if (side < 0) cv::flip(patch, patch, 1);
    std::vector<float> out;
    hog().compute(patch, out);
    return out;
}

ProfileYaw ProfileYaw::train(const std::vector<std::vector<float>>& samples, const std::vector<double>& abs_yaw,
                             double lambda) {
    const std::size_t n = samples.size(), d = feature_count();
    if (n < 2 || abs_yaw.size() != n) throw Error(ErrorCode::invalid_argument, "profile yaw: need at least 2 samples, one angle each");
    if (!(lambda > 0)) throw Error(ErrorCode::invalid_argument, "profile yaw: lambda must be positive");
    Eigen::MatrixXd x(n, d);
    Eigen::VectorXd y(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (samples[i].size() != d) throw Error(ErrorCode::invalid_argument, "profile yaw: a sample of the wrong length");
        for (std::size_t j = 0; j < d; ++j) x(Eigen::Index(i), Eigen::Index(j)) = samples[i][j];
        y(Eigen::Index(i)) = std::fabs(abs_yaw[i]);
    }
    ProfileYaw m{Untrained{}};
    m.lambda_ = lambda;
    const Eigen::RowVectorXd mean = x.colwise().mean();
    x.rowwise() -= mean;
    Eigen::RowVectorXd sd = (x.array().square().colwise().sum() / double(n)).sqrt();
    for (Eigen::Index j = 0; j < sd.size(); ++j) sd(j) = sd(j) > 1e-6 ? sd(j) : 1.0;
    for (Eigen::Index j = 0; j < x.cols(); ++j) x.col(j) /= sd(j);
    const double ybar = y.mean();
    // (X'X + lambda I) w = X'(y - ybar): with fewer samples than features, solved in the dual.
    Eigen::VectorXd w;
    if (n < d) {
        Eigen::MatrixXd k = x * x.transpose();
        k.diagonal().array() += lambda;
        w = x.transpose() * k.ldlt().solve((y.array() - ybar).matrix());
    } else {
        Eigen::MatrixXd g = x.transpose() * x;
        g.diagonal().array() += lambda;
        w = g.ldlt().solve(x.transpose() * (y.array() - ybar).matrix());
    }
    m.mean_.assign(mean.data(), mean.data() + d);
    m.scale_.assign(sd.data(), sd.data() + d);
    m.weights_.assign(w.data(), w.data() + d);
    m.bias_ = ybar;
    m.lo_ = y.minCoeff();
    m.hi_ = y.maxCoeff();
    return m;
}

double ProfileYaw::abs_yaw(const std::vector<float>& f) const {
    if (f.size() != weights_.size()) throw Error(ErrorCode::invalid_argument, "profile yaw: features of the wrong length");
    double s = bias_;
    for (std::size_t j = 0; j < f.size(); ++j) s += weights_[j] * (f[j] - mean_[j]) / scale_[j];
    return std::clamp(s, lo_, hi_);
}

double ProfileYaw::estimate(const cv::Mat& image, const Box& box, int side) const {
    return (side < 0 ? -1.0 : 1.0) * abs_yaw(features(image, box, side));
}

ProfileYaw::ProfileYaw(const std::string& model_path) {
    const std::string path = model_path.empty() ? default_models_dir() + "/profile_yaw.txt" : model_path;
    std::ifstream in(path);
    if (!in) throw Error(ErrorCode::model, path + ": cannot open the profile yaw model");
    std::string line;
    if (!std::getline(in, line) || line != magic)
        throw Error(ErrorCode::model, path + ": not a '" + std::string(magic + 2) + "' file");
    auto fail = [&](const std::string& what) { return Error(ErrorCode::model, path + ": " + what); };
    const std::size_t d = feature_count();
    auto read_vector = [&](std::vector<double>& v, const std::string& name) {
        std::size_t count = 0;
        if (!(in >> count) || count != d) throw fail(name + ": expected " + std::to_string(d) + " values");
        v.resize(count);
        for (auto& x : v)
            if (!(in >> x) || !std::isfinite(x)) throw fail(name + ": a value is missing or not a number");
    };
    std::string key;
    int found = 0;
    // Each entry once: its bit in `found`.
    auto entry = [&](int bit) {
        if (found & bit) throw fail("'" + key + "' given twice");
        found |= bit;
    };
    while (in >> key) {
        if (key[0] == '#') {
            std::getline(in, line);
            continue;
        }
        if (key == "patch") {
            entry(1);
            double c = 0;
            int s = 0;
            if (!(in >> c >> s) || c != crop_scale || s != patch_side) throw fail("made for another patch (crop scale, side)");
        } else if (key == "range") {
            entry(2);
            if (!(in >> lo_ >> hi_) || !(lo_ >= 0) || !(hi_ >= lo_) || hi_ > 180) throw fail("bad range");
        } else if (key == "lambda") {
            entry(64);
            if (!(in >> lambda_) || !(lambda_ > 0) || !std::isfinite(lambda_)) throw fail("bad lambda");
        } else if (key == "bias") {
            entry(4);
            if (!(in >> bias_) || !std::isfinite(bias_)) throw fail("bad bias");
        } else if (key == "mean") {
            entry(8);
            read_vector(mean_, "mean");
        } else if (key == "scale") {
            entry(16);
            read_vector(scale_, "scale");
            for (double s : scale_)
                if (!(s > 0)) throw fail("scale: values must be positive");
        } else if (key == "weights") {
            entry(32);
            read_vector(weights_, "weights");
        } else {
            throw fail("unknown entry '" + key + "'");
        }
    }
    if (found != 127) throw fail("needs patch, range, lambda, bias, mean, scale and weights");
}

void ProfileYaw::save(const std::string& path, const std::vector<std::string>& provenance, bool overwrite) const {
    std::ostringstream out;
    out << magic << "\n";
    for (const auto& p : provenance) out << "# " << p << "\n";
    out << std::setprecision(9);
    out << "patch " << crop_scale << " " << patch_side << "\n";
    out << "range " << lo_ << " " << hi_ << "\n";
    out << "lambda " << lambda_ << "\n";
    out << "bias " << bias_ << "\n";
    auto write = [&](const char* name, const std::vector<double>& v) {
        out << name << " " << v.size();
        for (std::size_t j = 0; j < v.size(); ++j) out << (j % 10 == 0 ? "\n" : " ") << v[j];
        out << "\n";
    };
    write("mean", mean_);
    write("scale", scale_);
    write("weights", weights_);
    detail::write_file_atomically(path, out.str(), overwrite);
}

}  // namespace v1
}  // namespace slface
