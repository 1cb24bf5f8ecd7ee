#include "hapnet/modal/dfs.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <charconv>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace hapnet::modal {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::string FormatDeg(double rad) {
  std::ostringstream s;
  s << rad * kRadToDeg << " deg";
  return s.str();
}

// Wraps to [0, 2 pi) so that angles equal modulo 2 pi compare equal.
double Wrap(double rad) {
  double w = std::fmod(rad, 2.0 * std::numbers::pi);
  return w < 0.0 ? w + 2.0 * std::numbers::pi : w;
}

// The modal combination that (nearly) vanishes at every actuator, as "1.00 a2 - 0.30 a0".
std::string DescribeNullMode(const Eigen::VectorXd& v) {
  double largest = v.cwiseAbs().maxCoeff();
  std::ostringstream s;
  s.precision(2);
  s << std::fixed;
  bool first = true;
  for (int i = 0; i < v.size(); ++i) {
    double c = v(i) / largest;
    if (std::abs(c) < 0.05) continue;
    if (!first) s << (c < 0 ? " - " : " + ");
    if (first && c < 0) s << "-";
    s << std::abs(c) << " " << ModeName(i);
    first = false;
  }
  return s.str();
}

}  // namespace

std::string ModeName(int index) {
  if (index == 0) return "a0";
  return std::string(index % 2 == 1 ? "a" : "b") + std::to_string(ModeOrder(index));
}

AxisMatrix InverseTransformMatrix(std::span<const double> angles_rad) {
  const int n = static_cast<int>(angles_rad.size());
  if (n < 1 || n > kMaxAxes) {
    throw std::invalid_argument("DFS needs 1 to " + std::to_string(kMaxAxes) + " actuators, got " +
                                std::to_string(n));
  }
  AxisMatrix w(n, n);
  for (int k = 0; k < n; ++k) {
    for (int col = 0; col < n; ++col) {
      const double order = ModeOrder(col);
      if (col == 0) {
        w(k, col) = 1.0;
      } else if (col % 2 == 1) {
        w(k, col) = std::cos(order * angles_rad[k]);
      } else {
        w(k, col) = std::sin(order * angles_rad[k]);
      }
    }
  }
  return w;
}

DfsTransform::DfsTransform(std::span<const double> angles_rad, DfsOptions options)
    : angles_rad_(angles_rad.begin(), angles_rad.end()) {
  const int n = size();
  if (n < 1 || n > kMaxAxes) {
    throw std::invalid_argument("DFS needs 1 to " + std::to_string(kMaxAxes) +
                                " actuator angles, got " + std::to_string(n));
  }
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(angles_rad_[k])) {
      throw std::invalid_argument("actuator " + std::to_string(k + 1) + " angle is not finite");
    }
  }
  for (int k = 0; k < n; ++k) {
    for (int j = k + 1; j < n; ++j) {
      double d = std::abs(Wrap(angles_rad_[k]) - Wrap(angles_rad_[j]));
      d = std::min(d, 2.0 * std::numbers::pi - d);
      if (d < 1e-9) {
        throw std::invalid_argument(
            "actuators " + std::to_string(k + 1) + " and " + std::to_string(j + 1) +
            " are at the same angle (" + FormatDeg(angles_rad_[k]) + " and " +
            FormatDeg(angles_rad_[j]) +
            ", equal modulo 360 deg): they sample the same point of the spatial wave, so " +
            std::to_string(n) + " modes cannot be separated");
      }
    }
  }
  for (int i = 0; i < n; ++i) mode_names_.push_back(ModeName(i));

  inverse_ = InverseTransformMatrix(angles_rad_);
  Eigen::MatrixXd dense = inverse_;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(dense, Eigen::ComputeFullV);
  const auto& sigma = svd.singularValues();
  const double smallest = sigma(n - 1);
  condition_number_ = smallest > 0.0 ? sigma(0) / smallest : INFINITY;
  if (!(condition_number_ <= options.max_condition_number)) {
    std::ostringstream msg;
    msg << "actuator arrangement refused: T_N^-1 is "
        << (std::isinf(condition_number_) || condition_number_ > 1e12 ? "singular"
                                                                      : "ill-conditioned")
        << " (condition number " << condition_number_ << ", bound " << options.max_condition_number
        << "). The mode combination " << DescribeNullMode(svd.matrixV().col(n - 1))
        << " is (almost) zero at every actuator angle, so it cannot be observed with this layout";
    throw std::invalid_argument(msg.str());
  }
  forward_ = inverse_.inverse();
}

DfsTransform DfsTransform::FromDegrees(std::span<const double> angles_deg, DfsOptions options) {
  std::vector<double> rad(angles_deg.begin(), angles_deg.end());
  for (double& a : rad) a /= kRadToDeg;
  return DfsTransform(rad, options);
}

std::vector<double> ParseAnglesDeg(const std::string& text) {
  std::vector<double> out;
  std::size_t start = 0;
  int item = 1;
  while (start <= text.size()) {
    std::size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    std::string token = text.substr(start, end - start);
    const auto first = token.find_first_not_of(" \t");
    const auto last = token.find_last_not_of(" \t");
    token = first == std::string::npos ? "" : token.substr(first, last - first + 1);
    double value = 0.0;
    const char* begin = token.data();
    const char* stop = token.data() + token.size();
    auto [ptr, ec] = std::from_chars(begin, stop, value);
    if (token.empty() || ec != std::errc() || ptr != stop || !std::isfinite(value)) {
      throw std::invalid_argument("angle " + std::to_string(item) + " of \"" + text +
                                  "\" is not a number of degrees: \"" + token + "\"");
    }
    out.push_back(value);
    start = end + 1;
    ++item;
  }
  return out;
}

}  // namespace hapnet::modal
