#include "hapnet/modal/indices.hpp"

#include <cmath>

namespace hapnet::modal {

double TotalHarmonicDistortion(const AxisVector& modes, double floor) noexcept {
  const int n = static_cast<int>(modes.size());
  if (!modes.allFinite() || n == 0) return kUndefined;
  const int fundamental = n < 3 ? n : 3;
  const double denominator = modes.head(fundamental).norm();
  if (!(denominator >= floor) || denominator == 0.0) return kUndefined;
  const double numerator = n > 3 ? modes.tail(n - 3).norm() : 0.0;
  return numerator / denominator;
}

void ContentRates(const AxisVector& modes, double floor, AxisVector& rates) noexcept {
  rates.resize(modes.size());
  const double total = modes.cwiseAbs().sum();
  if (!modes.allFinite() || !(total >= floor) || total == 0.0) {
    rates.setConstant(kUndefined);
    return;
  }
  rates = modes.cwiseAbs() / total;
}

void ModalAnalyzer::Analyze(const AxisVector& x_m, const AxisVector& f_N,
                            SideModes& out) const noexcept {
  transform_.Forward(x_m, out.position_modes_m);
  transform_.Forward(f_N, out.force_modes_N);
  out.thd_position = TotalHarmonicDistortion(out.position_modes_m, floors_.position_m);
  out.thd_force = TotalHarmonicDistortion(out.force_modes_N, floors_.force_N);
  ContentRates(out.position_modes_m, floors_.position_m, out.content_position);
  ContentRates(out.force_modes_N, floors_.force_N, out.content_force);
}

}  // namespace hapnet::modal
