// libFuzzer: the node's acceptance of arbitrary StateSamples (what a participant with valid
// credentials could send): validation, sequence tracking, the receive path, and the bilateral
// cycle on top. A garbage sample never moves a drive: every current stays finite and within the
// limit, and an invalid sample is never taken as the peer's state.
#include <cstdlib>
#include <cstring>

#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/link/peer_inbox.hpp"

using namespace hapnet;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr int kAxes = 5;
  const std::size_t per = sizeof(link::PeerSample) + 8;
  link::PeerInbox inbox(control::Side::kSlave, kAxes, link::Impairment{}, 1000.0, nullptr);
  control::CycleConfig k;
  k.side = control::Side::kSlave;
  k.axes = kAxes;
  k.control.period_s = 1e-3;
  k.watchdog.ramp_in_s = 0.01;
  k.watchdog.recouple_after_samples = 1;
  control::BilateralCycle cycle(k);
  const AxisVector home = AxisVector::Zero(kAxes);
  cycle.Reset(home);
  std::int64_t now = 1'000'000'000;
  double t = 0.0;
  for (std::size_t off = 0; off < size; off += per) {
    link::Arrival a;
    std::memcpy(&a.sample, data + off, std::min(sizeof(a.sample), size - off));
    if (off + sizeof(a.sample) + 8 <= size) {
      std::int64_t rx = 0;
      std::memcpy(&rx, data + off + sizeof(a.sample), 8);
      a.rx_monotonic_ns = now + (rx % 1'000'000);
    } else {
      a.rx_monotonic_ns = now;
    }
    a.rx_realtime_ns = a.rx_monotonic_ns;
    inbox.Offer(a);
    control::PeerView view = inbox.View(now, inbox.Update(now));
    // Coupled whenever fresh, whether or not a round trip is known: the most exposed path.
    view.age_known = true;
    if (view.state &&
        !(view.state->position_m.allFinite() && view.state->velocity_m_per_s.allFinite() &&
          view.state->force_N.allFinite() && view.state->force_impulse_N_s.allFinite())) {
      std::abort();  // an invalid sample was accepted as the peer's state
    }
    const control::CycleResult& r = cycle.Step(t, home, false, view);
    if (!r.current_A.allFinite() ||
        r.current_A.cwiseAbs().maxCoeff() > k.control.current_limit_A + 1e-9) {
      std::abort();
    }
    now += 1'000'000;
    t += 1e-3;
  }
  return 0;
}
